"""A fixed-size ring of recorded rows in a file in shared memory (/dev/shm),
written by the step loop and read by the live server in another process.

Nothing blocks: the writer copies a row into its slot, then advances the
count; the reader takes the count, copies the slots it has not seen, and
keeps only those the writer cannot have overwritten meanwhile (the rows
newer than count_after - capacity). A reader that falls behind loses the
oldest rows of its own copy, never the run's: the recorder keeps every row.

Layout (float64 words): a header, `capacity` rows of `width` values (time
first), `steps` slots of per-step lateness (real-time runs)."""

import mmap
import os
import tempfile

import numpy as np

HEADER = 8
# header words
ROWS, STEPS, OVERRUNS, DONE, END = 0, 1, 2, 3, 4  # END: how the run ended (live_data.END_TEXT)
# a real-time run's clock: its origin on time.monotonic() (0 until it is known) and how long after its
# deadline the last step's work went on (s); the server does its work in between (live_data.idle_slot)
T0, WORK = 5, 6


def _shm_dir():
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


class Ring:
    def __init__(self, path, width, capacity, steps, create=False):
        self.path, self.width, self.capacity, self.steps = str(path), int(width), int(capacity), int(steps)
        words = HEADER + self.capacity * self.width + self.steps
        if create:
            with open(self.path, "wb") as f:
                f.truncate(words * 8)
        with open(self.path, "r+b" if create else "rb") as f:
            self._map = mmap.mmap(f.fileno(), words * 8, access=mmap.ACCESS_WRITE if create else mmap.ACCESS_READ)
        everything = np.frombuffer(self._map, dtype=np.float64)
        self.header = everything[:HEADER]
        self.rows = everything[HEADER:HEADER + self.capacity * self.width].reshape(self.capacity, self.width)
        self.lateness = everything[HEADER + self.capacity * self.width:]
        self.seen_rows = 0
        self.seen_steps = 0

    @classmethod
    def create(cls, width, capacity, steps):
        fd, path = tempfile.mkstemp(prefix="cosim-live-", suffix=".ring", dir=_shm_dir())
        os.close(fd)
        return cls(path, width, capacity, steps, create=True)

    def spec(self):
        return {"path": self.path, "width": self.width, "capacity": self.capacity, "steps": self.steps}

    # --- the reader's side (the server process)

    def _new(self, ring, count_word, seen):
        count = int(self.header[count_word])
        first = max(seen, count - len(ring))
        if first >= count:
            return np.empty((0,) + ring.shape[1:]), count
        idx = np.arange(first, count) % len(ring)
        got = ring[idx]  # a copy
        # the writer may be filling slot `after` (row after - len) while we copied
        drop = max(0, int(self.header[count_word]) - len(ring) + 1 - first)
        return got[drop:], count

    def new_rows(self):
        """Rows recorded since the last call (at most capacity), oldest first."""
        rows, self.seen_rows = self._new(self.rows, ROWS, self.seen_rows)
        return rows

    def new_lateness(self):
        lat, self.seen_steps = self._new(self.lateness, STEPS, self.seen_steps)
        return lat

    def counts(self):
        h = self.header
        return {"rows": int(h[ROWS]), "steps": int(h[STEPS]), "overruns": int(h[OVERRUNS]), "done": bool(h[DONE])}

    def close(self, unlink=False):
        self.header = self.rows = self.lateness = None
        try:
            self._map.close()
        except BufferError:  # a view still alive: the map goes with the process
            pass
        if unlink:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
