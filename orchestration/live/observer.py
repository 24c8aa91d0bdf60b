"""`cosim run --live [PORT]`: the run's side of the live view.

    live = LiveServer.start(port)      # before the run: binds the port or raises CosimError
    print(live.url)
    run_config(cfg, ..., observers=[live.observer()])
    live.close()

The observer is one more after_step hook beside the recorder's: at each
record point it copies the point's values from the output pool into the
shared ring (ring.py) as the recorder does into its blocks, and after each
step the previous step's lateness from the real-time pacer. That is a few
numpy stores; it never waits, whatever the server or a browser does, and the
recorder keeps every row as without it."""

import contextlib
import json
import math
import os
import subprocess
import sys
import threading
import time
import warnings

from ..errors import CosimError
from ..execution.observers import Observer, PacerObserver
from ..output.results import displays_for
from .meta import make_meta
from .ring import DONE, END, OVERRUNS, ROWS, STEPS, T0, WORK, Ring

WINDOW_ROWS = 8192  # the ring: 98 s of 12 ms points, far more than the server takes in between two reads
SHOWN_S = float(os.environ.get("VSA_LIVE_SHOWN_S", "30"))  # the plots show the last 30 s (fewer points:
# a browser on a busy machine keeps up); the tests shorten it to see the window wrap
LATENESS_SLOTS = 8192
START_TIMEOUT = 60.0  # s for the server process to import tornado and bind (a loaded machine)
END_CODES = {"completed": 1, "interrupted": 2, "terminated": 3, "error": 4}


def other_cpus():
    """The CPUs this process may not run on, when it was confined to some (taskset, a
    cpuset) and others are online: the live server goes there, off the loop's cores."""
    if not hasattr(os, "sched_getaffinity"):
        return set()
    try:
        online = os.sched_getaffinity(1)  # init's: the machine's, whatever confines this process
    except OSError:
        online = set(range(os.cpu_count() or 1))
    return online - os.sched_getaffinity(0)


def scheduling_note(realtime, priority):
    """The line `cosim run --realtime --live` prints when the loop runs at the default scheduling,
    where a browser drawing its page on this machine makes steps late (README.md, "Cost to the
    loop"; confining the run to a CPU of its own did not prevent it on the 2-CPU VMs measured);
    None at real-time priority or without real time."""
    if not realtime or priority:
        return None
    return ("cosim: note: a browser drawing this page on this machine can make steps late by up to a scheduler "
            "tick; give it the smaller CPU share (for each browser process: echo 19 > /proc/PID/autogroup) or "
            "run with --rt-priority N: see orchestration/live/README.md, \"Cost to the loop\"")


class LiveServer:
    def __init__(self, process, port):
        self.process, self.port = process, port
        self.ring_paths = []
        self.url = f"http://127.0.0.1:{port}/"

    @classmethod
    def start(cls, port, where="--live"):
        if not 0 <= port <= 65535:
            raise CosimError(where, f"port {port} is not a TCP port", "give 1..65535, or 0 for any free port")
        others = other_cpus()
        cpus = ["--cpus", ",".join(map(str, sorted(others)))] if others else []
        proc = subprocess.Popen([sys.executable, "-m", "orchestration.live.server", "--port", str(port), *cpus],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                start_new_session=True)  # Ctrl-C stops the run, which then stops it
        first = []
        reader = threading.Thread(target=lambda: first.append(proc.stdout.readline()), daemon=True)
        reader.start()
        reader.join(START_TIMEOUT)
        line = first[0].strip() if first else ""
        if line.startswith("PORT "):
            return cls(proc, int(line.split()[1]))
        proc.kill()
        proc.wait()
        if line.startswith("ERROR ") and "plotting library" in line:
            raise CosimError(where, line[6:], "then run again; nothing was run")
        if line.startswith("ERROR "):
            raise CosimError(where, line[6:], "choose another port, or --live 0 for any free port; nothing was run")
        raise CosimError(where, f"the live view's server did not start within {START_TIMEOUT:g} s"
                         + (f" (it said: {line})" if line else ""), "run without --live, or see the error above")

    def observer(self, window=WINDOW_ROWS):
        return LiveObserver(self, window)

    def send(self, order):
        """The ring and the columns, once the run knows them; False if the server is gone."""
        try:
            self.process.stdin.write(json.dumps(order) + "\n")
            self.process.stdin.flush()
            return True
        except (BrokenPipeError, OSError, ValueError):
            return False

    def close(self, grace=2.0):
        try:
            self.process.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            self.process.wait(grace)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        for path in self.ring_paths:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)


class ThreadServer(LiveServer):
    """The same server in a thread of the run's process: the design that was
    measured and not taken (README.md); `make bench` measures it again
    (VSA_LIVE_IN_PROCESS=1)."""

    def __init__(self, port):
        from .server import bind, missing_library

        if (why := missing_library()) is not None:
            raise OSError(0, why)
        self.sockets, port = bind(port)
        super().__init__(None, port)
        self.loop = None

    def send(self, order):
        ready = threading.Event()

        def serve():
            import asyncio

            from tornado.ioloop import IOLoop

            from .server import serve_ring

            asyncio.set_event_loop(asyncio.new_event_loop())
            self.loop = IOLoop.current()
            serve_ring(self.sockets, order["ring"], order["meta"])
            ready.set()
            self.loop.start()

        self.thread = threading.Thread(target=serve, daemon=True)
        self.thread.start()
        ready.wait(START_TIMEOUT)
        return True

    def close(self, grace=2.0):
        if self.loop is not None:
            self.loop.add_callback(self.loop.stop)
            self.thread.join(grace)
        for path in self.ring_paths:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)


class LiveObserver(Observer):
    def __init__(self, server, window=WINDOW_ROWS):
        self.server, self.window = server, window
        self.ring = None

    def prepare(self, master):  # after the recorder's: its columns exist
        rec = master.recorder
        sim = master.sim
        realtime = {"step": sim.step, "n_steps": sim.n_steps} if sim.realtime else None
        meta = make_meta(master.plan.config.name, rec.names[1:], rec.units[1:], displays_for(master.plan),
                         master.plan.config.plots, rec.scaled, rec.kinds, realtime)
        meta["window"] = min(self.window, int(math.ceil(SHOWN_S / (sim.step * master.plan.record_every))) + 1)
        meta["follow_s"] = SHOWN_S
        self.ring = Ring.create(rec.width, self.window, LATENESS_SLOTS)
        if not self.server.send({"ring": self.ring.spec(), "meta": meta}):
            warnings.warn("the live view's server has stopped; the run goes on without it", stacklevel=1)

    def start(self, master):
        ex, ring = master.execution, self.ring
        pool, index, every = ex.out_pool, master.recorder.index, master.plan.record_every
        header, rows, lat_ring = ring.header, ring.rows, ring.lateness
        tails = [r[1:] for r in rows]  # row views made once, as the recorder does
        cap, slots = len(rows), len(lat_ring)
        pacer = next((o.pacer for o in master.observers if isinstance(o, PacerObserver)), None)
        lateness = pacer.lateness if pacer is not None else None
        work = pacer.work if pacer is not None else None
        to_monotonic = time.monotonic() - pacer.clock() if pacer is not None else 0.0  # the server's clock
        count = [0]

        def put(t):
            n = count[0]
            i = n % cap
            rows[i, 0] = t
            pool.take(index, None, tails[i], "clip")
            count[0] = n + 1
            header[ROWS] = n + 1  # after the values: the reader never sees a half row as new

        put(master.sim.start)

        def after_step(k, t):
            if k % every == 0:
                put(t)
            if lateness:  # the pacer runs after this hook: step k - 1's lateness is the last
                n = len(lateness)
                lat_ring[(n - 1) % slots] = lateness[n - 1]
                header[OVERRUNS] = pacer.overruns
                header[STEPS] = n
                header[T0] = pacer.t0 + to_monotonic
                header[WORK] = work[n - 1]

        self.after_step = after_step
        self.pacer = pacer

    def finish(self, master):
        if self.ring is None:
            return
        header, pacer = self.ring.header, getattr(self, "pacer", None)
        if pacer is not None and len(pacer.lateness):  # the last step's
            n = len(pacer.lateness)
            self.ring.lateness[(n - 1) % len(self.ring.lateness)] = pacer.lateness[n - 1]
            header[OVERRUNS], header[STEPS] = pacer.overruns, n
        header[END] = END_CODES.get(master.state.status, 4)
        header[DONE] = 1.0
        self.server.ring_paths.append(self.ring.path)  # removed once the server has stopped
        self.ring.close()


def start_live(port):
    """For `cosim run --live PORT` (None: no live view) -> (server or None, observers)."""
    if port is None:
        return None, []
    if os.environ.get("VSA_LIVE_IN_PROCESS"):
        try:
            live = ThreadServer(port)
        except OSError as e:
            raise CosimError("--live", e.strerror, "choose another port, or --live 0 for any free port") from None
    else:
        live = LiveServer.start(port)
    print(f"live view: {live.url}", flush=True)
    return live, [live.observer()]
