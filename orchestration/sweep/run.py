"""A sweep: spec + config -> checked runs -> Dask -> one table (and plots)."""

import dataclasses
import difflib
import hashlib
import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..config.schema import SIM_KEYS, Config, load_config
from ..errors import CosimError
from ..output.metrics import default_metrics
from ..output.results import displays_for
from ..system.plan import build_plan
from .cluster import CONNECT_TIMEOUT_S, open_client
from .held_ctrl_c import held_ctrl_c
from .points import digest, overrides, runs
from .spec import SweepSpec, load_spec
from .table import TAIL, TAIL_TYPES, Table, value_kind


@dataclass
class SweepResult:
    table: object  # pyarrow.Table, one row per run, in run order
    out_dir: Path
    counts: dict  # status -> number of runs
    computed: int  # runs computed by this call (the rest came from --resume)

    @property
    def rows(self):
        return self.table.to_pylist()


def _fail(loc, what, hint):
    return CosimError(str(loc), what, hint)


def check_targets(spec, plan):
    """Every varied or fixed value names a simulation key or a parameter / input of a component."""
    items = [(a.target, a.unit, a.loc) for a in spec.axes]
    items += [(t, v.get("unit") if isinstance(v, dict) else None, loc) for t, v, loc in spec.fixed]
    for target, unit, loc in items:
        comp, _, var = target.partition(".")
        if comp == "simulation":
            if var not in SIM_KEYS:
                raise _fail(loc, f"unknown simulation key '{var}'", f"known keys: {', '.join(SIM_KEYS)}")
            if unit is not None:
                raise _fail(loc, f"'{target}' takes no unit (times are in s)", "remove the unit")
            continue
        if comp not in plan.components:
            raise _fail(loc, f"unknown parameter '{target}': no component '{comp}' in the config",
                        f"components are: {', '.join(plan.components)}")
        variables = plan.components[comp].info.variables
        if var not in variables:
            close = difflib.get_close_matches(var, list(variables), n=3)
            raise _fail(loc, f"unknown parameter '{target}': {comp} has no variable '{var}'",
                        (f"did you mean {', '.join(close)}? " if close else "") + f"see `cosim info` of its FMU")
        v = variables[var]
        if v.causality not in ("parameter", "input") and getattr(v, "initial", None) not in ("exact", "approx"):
            raise _fail(loc, f"'{target}' is an {v.causality}: a sweep can set only parameters and "
                             "start values of inputs", "choose a parameter (see `cosim info`)")


def metric_catalog(plan):
    """{metric name: unit} that a run of this plan reports ("rmse.position", "max_abs.V1")."""
    def unit(name):
        comp, _, var = name.partition(".")
        return plan.components[comp].var(var).unit or ""

    m = plan.config.metrics
    if m.given:
        rmse = {k: act for k, (_, act, _) in m.rmse.items()}
        peaks = {k: v for k, (v, _) in m.max_abs.items()}
    else:
        pairs, peaks = default_metrics([f"{c}.{v.name}" for c, v in plan.record])
        rmse = {k: act for k, (_, act) in pairs.items()}
    out = {f"rmse.{k}": unit(a) for k, a in rmse.items()}
    out.update({f"max_abs.{k}": unit(v) for k, v in peaks.items()})
    if "V1" in peaks and "V2" in peaks:
        out["max_abs.V"] = "V"
    return out


def metric_displays(plan):
    """{metric: [display unit, factor]} for RMSEs whose variable has a display unit
    (the table stays in SI; plots show e.g. deg)."""
    displays = displays_for(plan)
    m = plan.config.metrics
    acts = {k: act for k, (_, act, _) in m.rmse.items()} if m.given else \
        {k: act for k, (_, act) in default_metrics(list(displays))[0].items()}
    out = {}
    for k, act in acts.items():
        d = displays.get(act)
        if d and d[0] != plan.components[act.partition(".")[0]].var(act.partition(".")[2]).unit:
            out[f"rmse.{k}"] = [d[0], d[1]]
    return out


def _config_digest(cfg):
    h = hashlib.sha256(pickle.dumps((cfg.simulation.start, cfg.simulation.stop, cfg.simulation.step,
                                     cfg.simulation.algorithm)))
    h.update(repr(sorted((c, v, repr(s.value), s.unit) for c, v, s in cfg.overrides)).encode())
    for name, comp in sorted(cfg.components.items()):
        h.update(name.encode())
        h.update(repr(sorted((k, repr(s.value), s.unit) for k, s in comp.parameters.items())).encode())
        h.update(repr(sorted((k, repr(s.value), s.unit) for k, s in comp.start.items())).encode())
        h.update(Path(comp.fmu).read_bytes())
    h.update(repr([(c.src_name, c.dst_name, c.gain, c.offset, c.delay) for c in cfg.connections]).encode())
    return h.hexdigest()


def prepare(config, spec):
    """Load and check everything before any run: (spec, Config with [set],
    plan, names of the metrics kept, {metric: unit} of all the config reports)."""
    spec = spec if isinstance(spec, SweepSpec) else load_spec(spec)
    if config is None:
        if spec.config is None:
            raise CosimError(str(spec.path), "no config given", 'give CONFIG, or config = "my.toml" in the sweep file')
        config = spec.config
        if not config.is_file():  # name the sweep file's line, not only a path the user never typed
            raise CosimError(str(spec.loc("config")), f"the config {config} is not a file",
                             "config = ... is relative to the sweep file's folder")
    cfg = config.copy() if isinstance(config, Config) else load_config(config)
    plan = build_plan(cfg)
    check_targets(spec, plan)
    for target, value, loc in spec.fixed:
        cfg.set(target, value, where=str(loc))
    plan = build_plan(cfg)
    catalog = metric_catalog(plan)
    metric_names = list(catalog) if spec.metrics is None else spec.metrics
    for m in metric_names:
        if m not in catalog:
            close = difflib.get_close_matches(m, list(catalog), n=3)
            raise _fail(spec.metrics_loc, f"unknown metric '{m}'",
                        (f"did you mean {', '.join(close)}? " if close else "")
                        + f"this config reports: {', '.join(catalog) or 'none'}")
    return spec, cfg, plan, metric_names, catalog


def lean_config(cfg, keep_csv):
    """The config the workers run: when the runs' recorded values are not kept (a
    row holds metrics only) and the config names its metrics, it records only
    the variables those metrics read, and no per-run plots; the same samples,
    so the same metrics, at less cost per step."""
    m = cfg.metrics
    if keep_csv or not m.given:
        return cfg
    needed = [name for ref, act, _ in m.rmse.values() for name in (ref, act)]
    needed = list(dict.fromkeys(needed + [v for v, _ in m.max_abs.values()]))
    lean = cfg.copy()
    lean.record = dataclasses.replace(cfg.record, variables=needed, variable_locs=[cfg.record.loc] * len(needed))
    lean.plots = []
    return lean


def _progress(total, initial, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", disable=None if enabled is None else not enabled,
                file=sys.stderr, dynamic_ncols=True, mininterval=0.5, smoothing=0.1)


def _lost_row(run_id, status, error, metric_names):
    row = {"run": run_id, "status": status, "error": error, "t_end": float("nan"), "run_time_s": float("nan"),
           "wall_time_s": float("nan"), "cpu_time_s": float("nan"), "started": float("nan"), "worker": ""}
    row.update({m: float("nan") for m in metric_names})
    return row


def sweep(config, spec, out=None, workers=None, scheduler=None, resume=False, progress=None,
          timeout=CONNECT_TIMEOUT_S, plots=True, chunk=None, reuse=True):
    """Run a sweep. config: a path, a Config, or None (the sweep file's config);
    spec: a SWEEP.toml path or a SweepSpec. out: folder (default
    results/sweeps/<sweep file name>/). workers: LocalCluster size (default:
    the cores); scheduler: "tcp://HOST:PORT" of an existing Dask cluster.
    resume: run only the runs missing from out. chunk: runs per Dask task
    (default: chunk_size()). reuse: each worker process keeps the FMU
    instances and resets them between runs (execution/instances.py; the same
    results bit for bit); False: new instances per run. Returns a SweepResult."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError

    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise CosimError("--chunk", f"the runs per task must be a whole number >= 1, not {chunk!r}",
                         "leave it out for the automatic size, or give e.g. --chunk 8")
    spec, cfg, plan, metric_names, catalog = prepare(config, spec)
    points = runs(spec)
    name = f"cosim-sweep-{digest(spec, _config_digest(cfg), points)}"
    out_dir = Path(out) if out is not None else Path.cwd() / "results" / "sweeps" / spec.path.stem
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CosimError(f"--out {out_dir}", f"cannot create the folder: {e.strerror or e}",
                         "choose a folder you can write") from None
    columns = {"run": "int64"}
    for a in spec.axes:
        columns[a.target] = "float64" if a.distribution else value_kind(a.values)
    columns.update({m: "float64" for m in metric_names})
    columns.update({t: TAIL_TYPES[t] for t in TAIL})
    info = {"digest": name, "sweep": str(spec.path.resolve()), "config": str(Path(cfg.path).resolve()),
            "runs": len(points), "seed": spec.seed, "samples": spec.samples if spec.random else None,
            "parameters": [{"name": a.target, "unit": a.unit, "kind": "random" if a.distribution else "grid",
                            **({"distribution": a.distribution, **a.args} if a.distribution else
                               {"values": a.values})} for a in spec.axes],
            "fixed": {t: v for t, v, _ in spec.fixed}, "metrics": {m: catalog[m] for m in metric_names},
            "metric_display_units": {m: d for m, d in metric_displays(plan).items() if m in metric_names},
            "keep_csv": spec.keep_csv}
    table = Table(out_dir, columns, info, resume=resume)
    todo = [i for i in range(len(points)) if i not in table.done]
    counts = {}
    for r in table.rows.values():
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    bar = _progress(len(points), len(points) - len(todo), progress)
    t0 = time.perf_counter()
    interrupted = False
    try:
        if todo:
            with open_client(workers, scheduler, timeout) as (client, remote):
                _run_all(client, remote, name, cfg, spec, points, todo, metric_names, table, counts, bar,
                         out_dir, as_completed, FutureCancelledError, chunk, reuse)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    result = table.close({"counts": counts, "wall_time_s": wall, "computed": len(table.rows) - (len(points) - len(todo)),
                          "interrupted": interrupted})
    if plots and not interrupted:
        from .plots import write_plots

        write_plots(out_dir, spec, result.to_pylist(), info)
    if interrupted:
        raise KeyboardInterrupt
    return SweepResult(result, out_dir, counts, len(table.rows) - (len(points) - len(todo)))


MAX_CHUNK = 64  # runs per Dask task at most: ~0.7 s of 40 s scenario 5.1 runs (a task costs the client
# and the scheduler ~40 ms of CPU on 2 cores: 1,000 runs took 11.0 s in chunks of 16, 8.5 s in chunks of 64)
TASKS_PER_WORKER = 4  # at least this many tasks per worker, so a slow or lost worker delays little


def chunk_size(n_runs, n_workers, chunk=None):
    """Runs per Dask task: `chunk` when given, else as many as keep
    TASKS_PER_WORKER tasks per worker, at most MAX_CHUNK."""
    if chunk is not None:
        return chunk
    return max(1, min(MAX_CHUNK, -(-n_runs // (TASKS_PER_WORKER * max(1, n_workers)))))


def _run_all(client, remote, name, cfg, spec, points, todo, metric_names, table, counts, bar, out_dir,
             as_completed, cancelled_error, chunk=None, reuse=True):
    from distributed import KilledWorker

    from .worker import SweepBundle, run_chunk

    client.register_plugin(SweepBundle(name, lean_config(cfg, spec.keep_csv), upload=remote), name=name)
    size = chunk_size(len(todo), sum(client.nthreads().values()), chunk)
    chunks = [todo[k:k + size] for k in range(0, len(todo), size)]
    futures = [client.submit(run_chunk, name, ids, [overrides(spec, points[i]) for i in ids], metric_names,
                             spec.keep_csv, reuse, key=f"{name}-runs-{ids[0]}-{ids[-1]}", pure=False) for ids in chunks]
    runs_of = {f.key: ids for f, ids in zip(futures, chunks)}
    try:
        for fut in as_completed(futures, loop=client.loop):
            ids = runs_of[fut.key]
            try:
                results = fut.result()
            except KilledWorker as e:
                results = [(_lost_row(i, "lost", f"the worker running it died repeatedly: {e}", metric_names), None)
                           for i in ids]
            except cancelled_error:
                continue
            except Exception as e:
                results = [(_lost_row(i, "failed", f"{type(e).__name__}: {e}", metric_names), None) for i in ids]
            for run_id, (row, csv_bytes) in zip(ids, results):
                row.update(points[run_id])
                table.add(row)
                if csv_bytes is not None:
                    runs_dir = out_dir / "runs"
                    runs_dir.mkdir(exist_ok=True)
                    (runs_dir / f"run-{run_id:06d}.csv").write_bytes(csv_bytes)
                counts[row["status"]] = counts.get(row["status"], 0) + 1
            fut.release()
            bar.update(len(ids))
            bar.set_postfix(done=counts.get("completed", 0), failed=sum(counts.values()) - counts.get("completed", 0),
                            refresh=False)
    finally:
        with held_ctrl_c():
            for f in futures:
                if not f.done():
                    f.cancel()
            client.unregister_worker_plugin(name)
