"""One browser tab of the page: its websocket, fed by its own data provider
(page.py names what a provider offers).

Every message to the page is binary: a little-endian uint32 with the length
of a JSON header, the header, zeros up to a multiple of 8 bytes, then
header["n"] float64 values of each column in header["cols"] (NaN stays NaN,
which JSON could not carry). The header says what the message is:
    {"meta": ...}                   the first one: figures, names, units, live or not
    {"rows": k, "cols", "n"}        live: n new rows (all columns); k numbers the update
    {"window": g, "cols", "n"}      the rows of plot group g for the span shown
    {"texts": {...}}                (beside any of them) the state line, tables
    {"run_span": [t0, t1]}          view: the run's whole time span, once its rows are read

The page answers {"ack": k} once it has drawn update k (after the next
animation frame), and {"span": [x0, x1]} after a zoom or pan settles.
Live, the next update goes when the answer to the last comes (or after
ACK_TIMEOUT_S without one), at most every UPDATE_S: a browser that draws
slowly gets fewer updates, each with every row since the last, and never
works through a queue of old ones."""

import json
import struct
import time

import numpy as np
from tornado.ioloop import IOLoop, PeriodicCallback
from tornado.websocket import WebSocketClosedError, WebSocketHandler

from .page import figures, group_columns, texts

UPDATE_S = 1 / 15  # at most 15 updates a second (the goal is 10; fewer wake-ups of the browser) ...
ACK_TIMEOUT_S = 5.0  # ... each once the page has drawn the one before (or after this long)
TABLE_S = 0.2  # the tables 5 times a second, as fast as anyone reads numbers


def encode(header, columns=()):
    """header (JSON) and equal-length float64 columns -> one binary message."""
    head = json.dumps(header, separators=(",", ":")).encode()
    pad = -(4 + len(head)) % 8
    body = b"".join(np.ascontiguousarray(c, dtype="<f8").tobytes() for c in columns)
    return struct.pack("<I", len(head)) + head + b"\0" * pad + body


class Tab(WebSocketHandler):
    def initialize(self, make_provider, live):
        self.make_provider, self.live = make_provider, live
        self.provider = None
        self.timer = None

    def open(self):
        self.provider = p = self.make_provider()
        self.groups = group_columns(p.meta)
        meta = {k: p.meta.get(k) for k in ("title", "names", "units", "span", "follow_s", "window")}
        self.send({"meta": {**meta, "live": self.live, "figures": figures(p.meta)}})
        if self.live:
            self.sent, self.acked, self.at, self.tables, self.ended = 0, 0, 0.0, 0.0, False
            first = p.window(None, None, range(len(p.meta["names"]) + 1))
            self.send_rows([first[j] for j in sorted(first)], p.status())
            self.timer = PeriodicCallback(self.overdue, 1e3)  # a page that never answers still gets updates
            self.timer.start()
        else:
            loop = IOLoop.current()
            p.when_ready(lambda: loop.add_callback(self.fill))  # the rows may be read in another thread

    def send(self, header, columns=()):
        try:
            self.write_message(encode(header, columns), binary=True)
            return True
        except WebSocketClosedError:
            return False

    def send_rows(self, columns, state=None, tables=True):
        self.sent += 1
        self.at = time.monotonic()
        header = {"rows": self.sent, "cols": list(range(len(columns))), "n": len(columns[0]) if columns else 0}
        if state is not None:
            header["texts"] = texts(self.provider.meta, state, tables)
        self.send(header, columns)

    def overdue(self):
        if self.acked < self.sent and time.monotonic() - self.at >= ACK_TIMEOUT_S:
            self.update()

    def update(self):
        now = time.monotonic()
        if self.ended or self.ws_connection is None:
            return
        rows = self.provider.poll()
        tables = now - self.tables >= TABLE_S
        state = self.provider.status(tables)
        running = state["text"].startswith("running")
        if not running and not tables:  # the last figures, whatever the table's pace
            state, tables = self.provider.status(True), True
        self.ended = not running and rows is None  # every row sent
        if tables:
            self.tables = now
        columns = [] if rows is None else [rows[:, j] for j in range(rows.shape[1])]
        self.send_rows(columns, state, tables)

    def fill(self, span=None):
        """View: each plot group's rows of the span (None: all), decimated."""
        p = self.provider
        if span is None:
            self.send({"texts": texts(p.meta, p.status()), "run_span": p.meta["span"]})
        for g, cols in enumerate(self.groups):
            got = p.window(*(span or (None, None)), cols)
            self.send({"window": g, "cols": cols, "n": len(got[0]), "span": span}, [got[j] for j in cols])

    def on_message(self, message):
        try:  # anything else than the page's two answers is ignored
            m = json.loads(message)
            ack = int(m["ack"]) if self.live and "ack" in m else None
            span = tuple(float(v) for v in m["span"]) if not self.live and "span" in m else None
        except (TypeError, ValueError, KeyError):
            return
        if ack is not None and ack == self.sent > self.acked:  # drawn: the next one, UPDATE_S after the last,
            self.acked = self.sent  # at a moment the run's loop sleeps
            now = time.monotonic()
            at = max(now, self.at + UPDATE_S)
            # call_later, not call_at: tornado's IOLoop.time() is time.time(), the ring's clock is monotonic
            IOLoop.current().call_later((self.provider.idle_slot(at) or at) - now, self.update)
        elif span is not None and len(span) == 2 and span[0] <= span[1]:
            self.fill(span)

    def on_close(self):
        if self.timer is not None:
            self.timer.stop()
        if self.live and hasattr(self.provider, "close"):
            self.provider.close()
