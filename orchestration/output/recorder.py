"""Records chosen variables while a run goes: rows land in preallocated
blocks, and are appended to the CSV file at least every FLUSH_SECONDS of wall
time, so a killed run leaves a readable file up to the last flush."""

import time

import numpy as np

FLUSH_SECONDS = 0.5
BLOCK_ROWS = 2048
# 17 significant digits: reads back as the same float64, bit for bit (as fast
# as the former %.15g; shortest repr (%r) costs 30 % more per row). Whole
# numbers held as float64 (Integer, Boolean, ...) print without a decimal point.
CSV_FORMAT = "%.17g"
WHOLE_FORMAT = "%d"  # 64-bit integers, from their exact values
VIEWS = {"i": np.int64, "u": np.uint64}


def csv_text(value, kind):
    """A String quoted as CSV does ("" for "), a Binary as hex digits."""
    if kind == "Binary":
        return value.hex()
    return '"' + value.replace('"', '""') + '"'


class Recorder:
    """columns: [(name, unit, output pool index, gain, offset, kind)], kind
    'r' real, 'n' whole number held as float64, 'i'/'u' int64/uint64 bits
    (64-bit integers are kept as their bits in the float64 rows and written
    exactly, never through float64).

    A connected input is recorded as the value its connection gives it at the
    communication point: the source output with the connection's gain and
    offset (applied when rows are written, with the same operations the master
    uses, so the values are identical)."""

    def __init__(self, columns, csv_path=None, text_columns=()):
        self.names = ["time"] + [c[0] for c in columns]
        self.units = ["s"] + [c[1] for c in columns]
        # String/Binary columns after the numeric ones: (name, unit, "String" | "Binary", reader)
        self.text_names = [c[0] for c in text_columns]
        self.text_kinds = [c[2] for c in text_columns]
        self.text_readers = tuple(c[3] for c in text_columns)
        self.text_rows = []
        self.index = np.array([c[2] for c in columns], dtype=np.intp)
        self.scaled = [(n + 1, c[3], c[4]) for n, c in enumerate(columns) if (c[3], c[4]) != (1.0, 0.0)]
        self.width = len(self.names)
        self.blocks = []
        self.rows = 0  # rows in the last block
        self.written = 0  # rows already in the CSV file
        self.total = 0
        self._new_block()
        self.csv = None
        self.kinds = ["r"] + [c[5] if len(c) > 5 else "r" for c in columns]
        self.all_real = all(k not in VIEWS for k in self.kinds)  # one fast formatting path
        self._row_format = ",".join(WHOLE_FORMAT if k in VIEWS else CSV_FORMAT for k in self.kinds) + "\n"
        if csv_path is not None:
            # unbuffered: each flush is one write of whole rows, so a killed run
            # never leaves half a row behind
            self.csv = open(csv_path, "wb", buffering=0)
            units = self.units + [c[1] for c in text_columns]
            self._write((",".join(self.names + self.text_names) + "\n" + ",".join(units) + "\n").encode())
        self.last_flush = time.monotonic()

    def _new_block(self):
        block = np.empty((BLOCK_ROWS, self.width))
        self.blocks.append(block)
        self.rows = 0
        self._times = block[:, 0]
        self._row_values = None  # made at the block's second record(): the compiled loop never needs them

    def _row_view(self, i):
        """Row i's values: views made once per block when Python records it row by
        row (iterating in C: half the time of indexing each row), else one view."""
        if self._row_values is None:
            if i == 0:
                return self.blocks[-1][0, 1:]
            self._row_values = list(self.blocks[-1][:, 1:])
        return self._row_values[i]

    def record(self, t, out_pool):
        if self.rows == BLOCK_ROWS:
            self._new_block()
        i = self.rows
        self._times[i] = t
        if self.width > 1:
            out_pool.take(self.index, None, self._row_view(i), "clip")
        self.rows = i + 1
        self.total += 1
        if self.text_readers:
            self.text_rows.append([read() for read in self.text_readers])

    def _finished(self, rows, owned=False):
        if not owned:  # a view into a block: the blocks keep the unscaled values
            rows = rows.copy()
        for col, gain, offset in self.scaled:
            np.multiply(rows[:, col], gain, out=rows[:, col])
            np.add(rows[:, col], offset, out=rows[:, col])
        return rows

    def _rows(self, start):
        """Rows from number `start` on, as one array."""
        parts = []
        for n, block in enumerate(self.blocks):
            lo, hi = n * BLOCK_ROWS, n * BLOCK_ROWS + (BLOCK_ROWS if n < len(self.blocks) - 1 else self.rows)
            if hi > start:
                parts.append(block[max(start - lo, 0):hi - lo])
        if not parts:
            return np.empty((0, self.width))
        return self._finished(np.concatenate(parts), owned=True) if len(parts) > 1 else self._finished(parts[0])

    def tick(self):
        """Called once per macro step: flush when the wall-clock period is over."""
        if time.monotonic() - self.last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self):
        self.last_flush = time.monotonic()
        if self.csv is None or self.written == self.total:
            return
        rows = self._rows(self.written)
        if self.all_real and not self.text_readers:
            from ..execution.c_loop import csv_text as c_text  # here: c_loop imports the observers

            data = c_text(rows)  # the same text, written in C (twice as fast)
            if data is not None:
                self._write(data)
                self.written = self.total
                return
            values = tuple(rows.ravel().tolist())
            text = (self._row_format * len(rows)) % values
        else:
            cols = [self._exact(rows[:, j], k) for j, k in enumerate(self.kinds)]
            fmt = self._row_format[:-1]
            lines = []
            for n, row in enumerate(zip(*cols)):
                line = fmt % row
                if self.text_readers:
                    line += "," + ",".join(map(csv_text, self.text_rows[self.written + n], self.text_kinds))
                lines.append(line + "\n")
            text = "".join(lines)
        self._write(text.encode("utf-8"))
        self.written = self.total

    @staticmethod
    def _exact(column, kind):
        """A column as Python values: floats, or exact ints."""
        if kind in VIEWS:
            return np.ascontiguousarray(column).view(VIEWS[kind]).tolist()
        return column.tolist()

    def exact_columns(self):
        """{column number: exact numpy int array} of the 64-bit integer columns."""
        wide = [(j, k) for j, k in enumerate(self.kinds) if k in VIEWS]
        if not wide:
            return {}
        rows = self._rows(0)
        return {j: np.ascontiguousarray(rows[:, j]).view(VIEWS[k]) for j, k in wide}

    def _write(self, data):
        view = memoryview(data)
        while view:
            view = view[self.csv.write(view):]

    def close(self):
        self.flush()
        if self.csv is not None:
            self.csv.close()
            self.csv = None

    def texts(self):
        """{name: [values]} of the String/Binary columns (str / bytes)."""
        return {name: [row[j] for row in self.text_rows] for j, name in enumerate(self.text_names)}

    def data(self):
        """All recorded rows (time first, then the columns in order); 64-bit
        integer columns as float64 values (exactly: exact_columns())."""
        rows = self._rows(0)
        for j, exact in self.exact_columns().items():
            rows[:, j] = exact
        return rows
