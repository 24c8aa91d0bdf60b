"""`cosim view RESULTS_DIR [--port N]`: the live view's page for a finished
run (its results.csv, with zoom and pan; decimated for display, every row
again once zoomed in) or for a sweep folder (its table and plots).

Display units and plot groups come from the run's config (metrics.json names
it) when it still loads; otherwise the values show in the recorded units and
the default figures."""

import argparse
import base64
import html
import io
import json
import sys
import threading
from pathlib import Path

import numpy as np

from ..errors import CosimError
from .meta import decimate, make_meta
from .server import bind, missing_library, serve

DEFAULT_PORT = 5006
BUCKETS = 2000  # min/max slices per plot width: 4000 points, more than a screen has pixels
MAX_TABLE_ROWS = 10000
SNIFF_BYTES = 65536  # the first rows, for the numeric columns' names before the whole file is read
CACHE, CACHE_KEY = ".results.view.npy", ".results.view.json"  # the binary copy of results.csv (cached_columns)


def _header(path):
    """results.csv's names and units (its first two lines)."""
    with open(path, encoding="utf-8") as f:
        names = f.readline().rstrip("\r\n").split(",")
        units = f.readline().rstrip("\r\n").split(",")
    if not names or names[0] != "time":
        raise CosimError(str(path), "is not a cosim results.csv: its first line does not start with 'time'",
                         "give the folder a run wrote")
    return names, units


def _is_number(col):
    import pyarrow as pa

    return pa.types.is_floating(col.type) or pa.types.is_integer(col.type) or pa.types.is_boolean(col.type)


def numeric_names(path, names):
    """The numeric columns, from the types pyarrow gives the first rows (64 KB)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    with open(path, "rb") as f:
        head = f.read(SNIFF_BYTES)
    if len(head) == SNIFF_BYTES:
        head = head[:head.rfind(b"\n") + 1]
    table = pcsv.read_csv(pa.BufferReader(head), read_options=pcsv.ReadOptions(skip_rows_after_names=1))
    return [n for n in names if _is_number(table.column(n))]


def read_results(path):
    """results.csv -> (names, units, {name: float64 array}) of its numeric
    columns (time first), with pyarrow's multithreaded reader."""
    import pyarrow.csv as pcsv

    names, units = _header(path)
    table = pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows_after_names=1))
    cols = {}
    for name, unit in zip(names, units):
        col = table.column(name)
        if _is_number(col):
            cols[name] = (col.to_numpy(zero_copy_only=False).astype(np.float64, copy=False), unit)
    return [n for n in cols if n != "time"], {n: u for n, (_, u) in cols.items()}, {n: v for n, (v, _) in cols.items()}


def cached_columns(path, names):
    """{name: array} of results.csv from the binary copy `cosim view` keeps
    beside it (CACHE), if that copy is of this very file; else None."""
    folder, stat = path.parent, path.stat()
    try:
        key = json.loads((folder / CACHE_KEY).read_text(encoding="utf-8"))
        if key != {"size": stat.st_size, "mtime_ns": stat.st_mtime_ns, "names": names}:
            return None
        data = np.load(folder / CACHE, mmap_mode="r")
    except (OSError, ValueError):
        return None
    return dict(zip(names, data)) if data.shape[0] == len(names) else None


def write_cache(path, stat, names, cols):
    """The columns as one .npy beside results.csv (a read-only folder: none)."""
    folder = path.parent
    try:
        np.save(folder / CACHE, np.stack([cols[n] for n in names]))
        (folder / CACHE_KEY).write_text(json.dumps({"size": stat.st_size, "mtime_ns": stat.st_mtime_ns,
                                                    "names": names}), encoding="utf-8")
    except OSError:
        pass


def _run_config(folder, metrics):
    """(displays, [[plot]] configs, note) from the run's config, if it loads."""
    path = metrics.get("config")
    if not path:
        return {}, [], "no config named in metrics.json: values in the recorded units"
    try:
        from ..config.schema import load_config
        from ..output.results import displays_for
        from ..system.plan import build_plan

        cfg = load_config(path)
        return displays_for(build_plan(cfg)), cfg.plots, ""
    except (CosimError, OSError, ValueError) as e:
        return {}, [], f"the run's config {path} does not load ({e}): values in the recorded units"


class FileData:
    """A finished run's page data: every row in memory, shown decimated. The
    rows are read in a thread, while the browser loads the page (which then
    gets them, when_ready); a second view of the same results.csv maps the
    binary copy the first one wrote (CACHE) instead of parsing the text again."""

    def __init__(self, folder, wait=False):
        folder = Path(folder)
        self.path = folder / "results.csv"
        all_names, all_units = _header(self.path)
        numeric = numeric_names(self.path, all_names)
        unit = dict(zip(all_names, all_units))
        names = [n for n in numeric if n != "time"]
        try:
            self.metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            self.metrics = {}
        displays, plots, self.note = _run_config(folder, self.metrics)
        self.meta = make_meta(f"{folder.name} (finished run)", names, [unit[n] for n in names], displays, plots)
        self.meta["span"] = (0.0, 1.0)
        self.columns = [np.empty(0) for _ in range(len(names) + 1)]
        self.error, self._ready, self._waiters, self._lock = None, False, [], threading.Lock()
        self._thread = threading.Thread(target=self._read, args=(["time"] + names,), daemon=True)
        self._thread.start()
        if wait:
            self.wait()

    def _read(self, names):
        try:
            cols = cached_columns(self.path, names)
            if cols is None:
                stat = self.path.stat()
                _, _, got = read_results(self.path)
                n = len(got["time"])
                cols = {name: got.get(name, np.full(n, np.nan)) for name in names}  # a column gone text: a gap
                write = True
            else:
                write = False
            t = np.asarray(cols["time"])
            self.columns = [t] + [np.asarray(cols[n]) * a + b for n, a, b in zip(names[1:], self.meta["a"],
                                                                                   self.meta["b"])]
            self.meta["span"] = (float(t[0]), float(t[-1])) if len(t) > 1 else (0.0, 1.0)
        except Exception as e:  # shown on the page and by wait()
            self.error, write = e, False
        with self._lock:
            self._ready = True
            waiters, self._waiters = self._waiters, []
        for fn in waiters:
            try:
                fn()
            except Exception:  # noqa: BLE001 - a tab closed meanwhile: the others still get their rows
                pass
        if write:  # after the page has its rows
            write_cache(self.path, stat, names, cols)

    def when_ready(self, fn):
        """fn() once the rows are read (now, if they are)."""
        with self._lock:
            if not self._ready:
                self._waiters.append(fn)
                return
        fn()

    def wait(self):
        self._thread.join()
        if self.error is not None:
            raise self.error

    def window(self, x0, x1, cols):
        t = self.columns[0]
        i0 = 0 if x0 is None else max(0, int(np.searchsorted(t, x0)) - 1)
        i1 = len(t) if x1 is None else min(len(t), int(np.searchsorted(t, x1, side="right")) + 1)
        rows = decimate(t, [self.columns[j] for j in cols[1:]], i0, i1, BUCKETS)
        return {j: self.columns[j][rows] for j in cols}

    def status(self):
        m, n = self.metrics, len(self.columns[0])
        latest = np.array([c[-1] for c in self.columns]) if n else None
        if not self._ready or self.error is not None:
            text = f"reading {self.path.name} ..." if self.error is None else f"{self.path} : {self.error}"
        else:
            text = f"{m.get('status', 'finished')}: {n:,} rows to t = {self.meta['span'][1]:.6g} s"
        text = (text
                + (f"; {m['message']}" if m.get("message") else "") + (f"; {self.note}" if self.note else ""))
        rt = m.get("realtime")
        info = None
        if rt:
            info = {"step_ms": rt.get("step_s", 0.0) * 1e3, "steps": rt.get("steps", 0),
                    "overruns": rt.get("overruns", 0), "missed": {}}
            if "lateness_s" in rt:
                info["lateness_ms"] = {"n": rt.get("steps", 0), "p99": rt["lateness_s"]["p99"] * 1e3,
                                       "max": rt["lateness_s"]["max"] * 1e3}
            if latest is not None:
                col = {name: j + 1 for j, name in enumerate(self.meta["names"])}
                info["missed"] = {name: float(latest[col[name]]) for name in self.meta["missed"]}
        return {"text": text, "latest": latest, "realtime": info}


SWEEP_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body {{ font: 13px sans-serif; margin: 8px }} table {{ border-collapse: collapse; font: 12px monospace }}
td, th {{ border: 1px solid #ccc; padding: 1px 6px; text-align: right }} th {{ position: sticky; top: 0;
background: #eee }} #table {{ max-height: 420px; overflow: auto; display: inline-block }}</style></head>
<body><h2>{title}</h2><div id="status">{status}</div><div id="table">{table}</div><div>{images}</div></body></html>
"""


def sweep_page(folder):
    """A sweep folder's page: the table (sweep.csv, the first MAX_TABLE_ROWS
    rows) and the sweep's figures, as one HTML document."""
    import pyarrow.csv as pcsv

    table = pcsv.read_csv(folder / "sweep.csv")
    shown = table.slice(0, MAX_TABLE_ROWS)
    out = io.StringIO()
    out.write('<table id="sweep-table"><tr>' + "".join(f"<th>{html.escape(n)}</th>" for n in shown.column_names)
              + "</tr>")
    for row in zip(*(shown.column(n).to_pylist() for n in shown.column_names)):
        out.write('<tr class="run">' + "".join(f"<td>{html.escape('' if v is None else str(v))}</td>" for v in row)
                  + "</tr>")
    out.write("</table>")
    images = []
    for png in sorted(folder.glob("*.png")):
        b64 = base64.b64encode(png.read_bytes()).decode()
        images.append(f'<figure style="display:inline-block;margin:6px"><img src="data:image/png;base64,{b64}" '
                      f'style="max-width:640px" alt="{html.escape(png.name)}"><figcaption>{html.escape(png.name)}'
                      "</figcaption></figure>")
    note = f" (the first {MAX_TABLE_ROWS:,} shown)" if table.num_rows > MAX_TABLE_ROWS else ""
    return SWEEP_PAGE.format(title=html.escape(f"{folder.name} (sweep)"), status=f"{table.num_rows} runs{note}",
                             table=out.getvalue(), images="".join(images) or "no figures in this folder")


def open_folder(folder):
    """-> ('run', FileData) or ('sweep', its page's HTML); one-line CosimError otherwise."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CosimError(str(folder), "is not a folder", "give the folder of a run (results.csv) or of a sweep")
    if (folder / "results.csv").is_file():
        return "run", FileData(folder)
    if (folder / "sweep.csv").is_file():
        return "sweep", sweep_page(folder)
    raise CosimError(str(folder), "has no results.csv (nor sweep.csv): nothing to show",
                     "give the folder a run or a sweep wrote its results into")


def main(argv=None):
    p = argparse.ArgumentParser(prog="cosim view", description=__doc__.split("\n\n")[0])
    p.add_argument("folder", help="a run's results folder (results.csv) or a sweep's (sweep.csv)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port on 127.0.0.1 (default {DEFAULT_PORT}; "
                   "0: any free port)")
    args = p.parse_args(argv)
    try:
        sockets, port = bind(args.port)
    except OSError as e:
        print(f"cosim: error: --port: {e.strerror} (choose another with --port, or --port 0)", file=sys.stderr)
        return 2
    try:
        kind, what = open_folder(args.folder)
    except CosimError as e:
        print(f"cosim: error: {e.text()}", file=sys.stderr)
        return 2
    from tornado.ioloop import IOLoop

    if kind == "run":
        if (why := missing_library()) is not None:
            print(f"cosim: error: {why}", file=sys.stderr)
            return 2
        serve(sockets, lambda: what, False)
    else:
        serve(sockets, None, False, page=what)
    print(f"viewing {args.folder} at http://127.0.0.1:{port}/ (Ctrl-C to stop)", flush=True)
    try:
        IOLoop.current().start()
    except KeyboardInterrupt:
        pass
    return 0

