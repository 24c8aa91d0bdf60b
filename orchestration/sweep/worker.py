"""What runs in a Dask worker process: the sweep's config and FMUs (set up once
per worker by a WorkerPlugin), the FMU extraction cache, and one run -> one row.

How FMUs and the config reach the workers:
- LocalCluster (same machine): the plugin carries the checked Config; the
  workers read the FMU files where the config names them (a shared path).
- --scheduler (any machines): the plugin also carries every FMU's bytes. Dask
  sends a registered plugin to each worker once, also to workers that join
  later; setup() writes the FMUs into the worker's local directory and points
  the Config at them. Nothing else must be shared but this Python package
  (the workers run the same project environment).
FMUs are extracted once per worker process: the master unzips each FMU per
run through fmpy.extract, which install_extract_cache() wraps with a cache
keyed by file, size and modification time (the unzipped FMU is only read).
FMU instances are kept per worker process too (execution/instances.py): a
run resets the instances the previous run of the same FMU and component left
(fmiXReset) instead of loading and instantiating the FMUs again; a run that
fails frees them. install_fmpy_signature_cache() removes fmpy's largest
per-load cost, for the instances that are still made."""

import atexit
import copy
import hashlib
import os
import pickle
import tempfile
import threading
import time
import traceback
from pathlib import Path

import fmpy

try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # the sweep needs distributed; importing this module does not
    WorkerPlugin = object

_BUNDLES = {}  # plugin name -> Config, in this worker process
_CACHE = {"dirs": {}, "extractions": 0, "hits": 0, "root": None, "original": None}
_LOCK = threading.Lock()
_INSTANCES = {}  # "pool": this process's InstancePool, made on first use


def install_extract_cache(root=None):
    """Make fmpy.extract return one extraction per FMU file in this process.
    Also puts this process's temporary folders (the master makes one per run)
    on a RAM disk when there is one: removing a folder on the shared disk here
    took ~6 ms, a twentieth of a 40 s scenario's run."""
    with _LOCK:
        if _CACHE["original"] is not None:
            return
        if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK):
            tempfile.tempdir = "/dev/shm"
        _CACHE["root"] = Path(root or tempfile.mkdtemp(prefix="cosim-fmus-"))
        _CACHE["root"].mkdir(parents=True, exist_ok=True)
        _CACHE["original"] = fmpy.extract
        fmpy.extract = _cached_extract
        install_fmpy_signature_cache()


def install_fmpy_signature_cache():
    """fmpy reads the signature of each of its ~50 FMI methods with
    inspect.signature whenever it loads an FMU, every run: about 10 ms of a
    run's set-up (a tenth of a 40 s scenario). A bound method's signature
    depends only on its function, so this process keeps them per function, for
    fmpy's methods only; every other call goes to inspect unchanged."""
    import inspect

    if getattr(inspect.signature, "_cosim_cached", False):
        return
    original, cache = inspect.signature, {}

    def signature(obj, *args, **kwargs):
        func = getattr(obj, "__func__", None)
        if func is None or args or kwargs or not getattr(func, "__module__", "").startswith("fmpy."):
            return original(obj, *args, **kwargs)
        sig = cache.get(func)
        if sig is None:
            sig = cache[func] = original(obj)
        return sig

    signature._cosim_cached = True
    inspect.signature = signature


def _cached_extract(filename, unzipdir=None, include=None):
    original = _CACHE["original"]
    if include is not None or not os.path.isfile(filename):
        return original(filename, unzipdir=unzipdir, include=include)
    st = os.stat(filename)
    key = (os.path.abspath(filename), st.st_size, st.st_mtime_ns)  # the master passes resolved paths
    with _LOCK:
        hit = _CACHE["dirs"].get(key)
        if hit is not None:
            _CACHE["hits"] += 1
            return hit
        target = _CACHE["root"] / f"fmu{len(_CACHE['dirs'])}"
        path = str(original(filename, unzipdir=str(target)))
        _CACHE["dirs"][key] = path
        _CACHE["extractions"] += 1
        return path


def instance_pool():
    """The FMU instances this process keeps between runs (freed at exit)."""
    with _LOCK:
        pool = _INSTANCES.get("pool")
        if pool is None:
            from ..execution.instances import InstancePool

            pool = _INSTANCES["pool"] = InstancePool()
            atexit.register(pool.close)
        return pool


def cache_stats():
    """For tests and the bench: {file: unzip dir}, extractions, hits in this
    process, and its instance pool's counts (instantiated, reused, freed, ...)."""
    pool = _INSTANCES.get("pool")
    return {"dirs": {k[0]: v for k, v in _CACHE["dirs"].items()}, "extractions": _CACHE["extractions"],
            "hits": _CACHE["hits"], "pid": os.getpid(), "instances": dict(pool.stats) if pool else None}


def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def source_digest():
    """A digest of this package's Python sources: a worker whose package
    differs from the client's would run other code on the same config."""
    if "source" not in _CACHE:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _CACHE["source"] = h.hexdigest()
    return _CACHE["source"]


class SweepBundle(WorkerPlugin):
    """The config of one sweep (pickled) and, for remote workers, its FMUs."""

    def __init__(self, name, config, upload):
        self.name = name
        self.source = source_digest()
        self.config_bytes = pickle.dumps(config)
        self.fmus = {}  # component -> (file name, bytes, sha256)
        if upload:
            for comp_name, comp in config.components.items():
                data = Path(comp.fmu).read_bytes()
                self.fmus[comp_name] = (Path(comp.fmu).name, data, hashlib.sha256(data).hexdigest())

    def setup(self, worker=None):
        if source_digest() != self.source:
            _BUNDLES[self.name] = ("this worker runs another version of the orchestration package than the "
                                   "client; start the workers from the same project checkout and environment")
            return
        cfg = pickle.loads(self.config_bytes)
        local = Path(worker.local_directory if worker is not None else tempfile.mkdtemp(prefix="cosim-"))
        install_extract_cache(local / "cosim-unzipped")
        by_digest = {}
        for comp_name, (file_name, data, sha) in self.fmus.items():
            if sha not in by_digest:  # by content: later sweeps with the same FMU reuse file and unzip
                path = local / "cosim-uploaded" / sha[:16] / file_name
                if not (path.is_file() and file_digest(path) == sha):
                    path.parent.mkdir(parents=True, exist_ok=True)
                    tmp = path.with_name(path.name + ".part")
                    tmp.write_bytes(data)
                    tmp.replace(path)
                by_digest[sha] = path
            cfg.components[comp_name].fmu = by_digest[sha]
        _BUNDLES[self.name] = cfg

    def teardown(self, worker=None):
        _BUNDLES.pop(self.name, None)


def bundle_config(name):
    """The Config of a sweep in this worker (set up by its plugin)."""
    cfg = _BUNDLES.get(name)
    if cfg is None:
        raise RuntimeError(f"sweep {name} is not set up on this worker (its plugin did not run)")
    if isinstance(cfg, str):
        raise RuntimeError(cfg)
    return cfg


def run_copy(base):
    """A Config for one run that shares with the worker's base Config everything
    a run's overrides and the master leave alone (components, connections,
    record, metrics, plots: read only) and owns what they change: the
    simulation settings, the outputs switches and the list of overrides. A
    deep copy per run cost ~3 ms, 7 % of a 40 s scenario's run."""
    cfg = copy.copy(base)
    sim = cfg.simulation = copy.copy(base.simulation)
    sim.locs, sim.given = dict(sim.locs), set(sim.given)
    cfg.outputs = copy.copy(base.outputs)
    cfg.overrides = list(base.overrides)
    return cfg


def run_chunk(bundle, run_ids, overrides_list, metric_names, keep_csv, reuse=True):
    """Several runs in one Dask task, one after the other: [(row, csv), ...] in
    the order of run_ids. Each run is its own row, a failing run does not stop
    the others. A Dask task costs the sweep ~15 ms end to end (scheduler round
    trip, results back to the client), a third of a 40 s scenario's run; a
    chunk pays it once for all its runs. reuse: the runs reset the FMU
    instances this process keeps (instance_pool()) instead of making new ones."""
    return [run_point(bundle, i, o, metric_names, keep_csv, reuse) for i, o in zip(run_ids, overrides_list)]


def _metric_values(metrics, names):
    out = {}
    for name in names:
        group, _, key = name.partition(".")
        entry = metrics.get(group, {}).get(key)
        out[name] = float(entry["value"]) if entry is not None else float("nan")
    return out


def run_point(bundle, run_id, overrides, metric_names, keep_csv, reuse=True):
    """One whole co-simulation in this worker process -> one row (a dict):
    status completed | error (the FMU failed: Error, Discard, ...) |
    invalid (a value the config check refused) | interrupted | failed (other)."""
    from ..errors import CosimError, StepError
    from ..run import run_config

    t0, cpu0 = time.perf_counter(), time.thread_time()
    row = {"run": run_id, "status": "completed", "error": "", "started": time.time(), "t_end": float("nan"),
           "run_time_s": float("nan"), **{m: float("nan") for m in metric_names}}
    csv_text = None
    try:
        cfg = run_copy(bundle_config(bundle))
        for target, value in overrides:
            cfg.set(target, value, where=f"sweep run {run_id}, {target}")
        out = False
        tmp = None
        if keep_csv:
            tmp = tempfile.TemporaryDirectory(prefix="cosim-run-")
            out = tmp.name
            cfg.outputs.mat = cfg.outputs.plots = False
            cfg.outputs.csv = True
        try:
            res = run_config(cfg, out=out, instances=instance_pool() if reuse else None)
            row["status"] = res.status
            if res.status != "completed":
                row["error"] = res.message
            row.update(_metric_values(res.metrics, metric_names))
            row["t_end"] = float(res.t_end)
            row["run_time_s"] = float(res.metrics.get("run_time_s") or 0.0)
        finally:
            if tmp is not None:
                csv = Path(tmp.name) / "results.csv"
                csv_text = csv.read_bytes() if csv.is_file() else None
                tmp.cleanup()
    except StepError as e:
        row["status"], row["error"] = "error", e.text()
    except CosimError as e:
        row["status"], row["error"] = "invalid", e.text()
    except Exception as e:  # a row with the reason, never a lost sweep
        row["status"] = "failed"
        row["error"] = f"{type(e).__name__}: {e} | " + traceback.format_exc(limit=3).replace("\n", " ")
    row["wall_time_s"] = time.perf_counter() - t0
    row["cpu_time_s"] = time.thread_time() - cpu0  # this worker thread's CPU: wall minus waiting for a core
    row["worker"] = f"{os.uname().nodename}:{os.getpid()}"
    return row, csv_text
