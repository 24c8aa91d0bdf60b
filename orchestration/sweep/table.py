"""The results table of a sweep, one row per run, streamed as runs finish.

- sweep.csv: the journal. Each row is written and flushed when its run
  finishes (in finishing order); a killed sweep keeps every finished row. At
  the end it is rewritten in run order.
- parts/part-NNNNN.parquet: the finished rows in batches (at most every
  FLUSH_S seconds), each file complete on its own (written, then renamed),
  so a killed sweep keeps readable Parquet up to the last batch.
- sweep.parquet: every row in run order, written at the end.
- sweep.json: what the columns are (units, kinds), the sweep's digest, counts.
--resume reads sweep.csv back (a torn last line is dropped) and runs only the
runs that are missing (or were lost with a worker)."""

import csv
import io
import json
import math
import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import CosimError

CSV_NAME, PARQUET_NAME, INFO_NAME, PARTS = "sweep.csv", "sweep.parquet", "sweep.json", "parts"
RERUN = {"lost", "failed"}  # statuses that --resume runs again
FLUSH_S = 2.0
TAIL = ["status", "t_end", "run_time_s", "wall_time_s", "cpu_time_s", "started", "worker", "error"]
TAIL_TYPES = {"status": "string", "t_end": "float64", "run_time_s": "float64", "wall_time_s": "float64",
              "cpu_time_s": "float64", "started": "float64", "worker": "string", "error": "string"}
ARROW = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string()}


def value_kind(values):
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int64"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float64"
    return "string"


def _text(value, kind):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if kind == "bool":
        return "true" if value else "false"
    return repr(value) if kind == "float64" else str(value)


def _parse(text, kind):
    if kind == "string":
        return text
    if text == "":
        return None if kind != "float64" else math.nan
    if kind == "bool":
        return text == "true"
    return int(text) if kind == "int64" else float(text)


class Table:
    def __init__(self, out_dir, columns, info, resume=False):
        """columns: {name: kind} in order, starting with run and the parameters."""
        self.dir = Path(out_dir)
        self.columns = dict(columns)
        self.info = info
        self.rows = {}  # run id -> row
        self.pending = []
        self.last_flush = time.monotonic()
        self.csv_path = self.dir / CSV_NAME
        self.parts = self.dir / PARTS
        if resume:
            self._read_previous()
        else:
            self._check_empty()
        self.parts.mkdir(parents=True, exist_ok=True)
        for old in self.parts.glob("part-*.parquet"):
            old.unlink()
        self.n_parts = 0
        (self.dir / INFO_NAME).write_text(json.dumps(info, indent=1), encoding="utf-8")
        self._rewrite_csv()  # header and the resumed rows, replaced in one rename
        self._csv = open(self.csv_path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv)
        if self.rows:
            self.pending = list(self.rows.values())
            self._flush_parts()

    def _check_empty(self):
        if self.csv_path.exists() or (self.dir / INFO_NAME).exists():
            raise CosimError(f"--out {self.dir}", "this folder already holds a sweep's results",
                             "add --resume to run only the missing runs, or choose another --out")

    def _read_previous(self):
        info_path = self.dir / INFO_NAME
        if not info_path.is_file() or not self.csv_path.is_file():
            return  # nothing to resume: a fresh sweep
        try:
            old = json.loads(info_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise CosimError(str(info_path), f"cannot read the earlier sweep's description: {e}",
                             "remove the folder or choose another --out") from None
        if old.get("digest") != self.info["digest"]:
            raise CosimError(f"--resume {self.dir}",
                             "the results there are of another sweep (the config, the sweep file or the "
                             "values changed since)", "choose another --out, or run the same sweep again")
        text = self.csv_path.read_text(encoding="utf-8")
        complete = text if text.endswith("\n") else text[:text.rfind("\n") + 1]  # a torn last line
        reader = csv.reader(io.StringIO(complete))
        header = next(reader, None)
        if header != list(self.columns):
            raise CosimError(str(self.csv_path), "its columns differ from this sweep's",
                             "choose another --out")
        for fields in reader:
            if len(fields) != len(header):
                continue
            row = {name: _parse(text, kind) for (name, kind), text in zip(self.columns.items(), fields)}
            if row["status"] not in RERUN:
                self.rows[row["run"]] = row

    @property
    def done(self):
        return set(self.rows)

    def _write_csv(self, row):
        self._writer.writerow([_text(row.get(n), k) for n, k in self.columns.items()])

    def add(self, row):
        """A finished run: to the CSV now, to a Parquet part soon."""
        self.rows[row["run"]] = row
        self._write_csv(row)
        self._csv.flush()
        self.pending.append(row)
        if time.monotonic() - self.last_flush >= FLUSH_S:
            self._flush_parts()

    def arrow(self, rows):
        schema = pa.schema([pa.field(n, ARROW[k]) for n, k in self.columns.items()],
                           metadata={"cosim": json.dumps(self.info)})
        data = {n: [r.get(n) for r in rows] for n in self.columns}
        return pa.Table.from_pydict(data, schema=schema)

    def _flush_parts(self):
        if self.pending:
            path = self.parts / f"part-{self.n_parts:05d}.parquet"
            tmp = path.with_suffix(".tmp")
            pq.write_table(self.arrow(self.pending), tmp)
            os.replace(tmp, path)
            self.n_parts += 1
            self.pending = []
        self.last_flush = time.monotonic()

    def _rewrite_csv(self):
        rows = sorted(self.rows.values(), key=lambda r: r["run"])
        tmp = self.csv_path.with_suffix(".tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            for row in rows:
                w.writerow([_text(row.get(n), k) for n, k in self.columns.items()])
        os.replace(tmp, self.csv_path)
        return rows

    def close(self, info_update=None):
        """Write everything in run order; returns the pyarrow Table."""
        self._flush_parts()
        self._csv.close()
        rows = self._rewrite_csv()
        if info_update:
            self.info.update(info_update)
        table = self.arrow(rows)
        ptmp = self.dir / (PARQUET_NAME + ".tmp")
        pq.write_table(table, ptmp)
        os.replace(ptmp, self.dir / PARQUET_NAME)
        (self.dir / INFO_NAME).write_text(json.dumps(self.info, indent=1), encoding="utf-8")
        return table
