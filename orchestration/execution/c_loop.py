"""The compiled step loop (c_src/steploop/): the batches a run prepared for
one macro step, executed by C, with Python at the observers' points only.

    loop = compile_loop(master)   # a CompiledLoop, or the reason for the Python loop
    loop.run(master, stop)        # instead of the Python loop of master.py

compile_loop translates every part of the algorithm's step (Algorithm.
step_parts: the Batches and the delayed connections' hold) into the C loop's
operation records: the pool operations (take, gain, offset, casts to and from
native buffers) and the FMI calls with the very arguments the Python loop
passes (the same ctypes buffers, the FMUs' own function pointers). What it
cannot translate (an FMI call hook, a component that is not a plain
co-simulation Slave, an operation it does not know) leaves the run to the
Python loop, with the reason in the run's metrics (`step_loop`).
COSIM_LOOP_PROFILE=1 times the C loop itself (the FMUs' calls and the copies
between them, what a C importer of the same calls takes), in the metrics as
c_loop_time_s: `make bench` sets the master's own time beside it.

The C loop returns to Python at the end of a chunk of steps (the next record
block, progress report, or every step for an observer that needs each one),
after WALL_LIMIT of wall time (so Ctrl-C and the recorder's flush are seen),
and at an event: a status above Warning (handled by the same fail() the
Python loop calls), an FMI 3 terminate request, or an operation only Python
does (a range-checked integer conversion, a cast of a value out of its
type's range). Python handles it and the loop resumes at the next operation,
so results, messages and recorded rows are those of the Python loop."""

import ctypes
import functools
import hashlib
import os
import time
from pathlib import Path

import numpy as np

from .algorithms import Algorithm, Sequential
from .fmi import WARNING
from .observers import ProgressObserver, RecorderObserver
from .slave import Conversion, Slave
from .time_grid import time_grid
from ..output.recorder import BLOCK_ROWS

ABI = 3  # SL_ABI of steploop.c
LIBRARY = Path(__file__).resolve().parents[2] / "build" / "steploop" / "libsteploop.so"
WALL_LIMIT = 0.05  # s: the longest the C loop runs without looking back
EXACT = 2.0 ** 53

TAKE, MUL, ADD, CAST, HOLD, IO2, IO3, BIN3, STEP2, STEP3, PYTHON, CONVERT = range(1, 13)
REPS = {"f": 0, "i": 1, "u": 2}
INT64 = (-2 ** 63, 2 ** 63 - 1)
EV_DONE, EV_WALL, EV_STATUS, EV_TERMINATE, EV_PYTHON = range(5)
TYPES = {np.dtype(np.float64): 0, np.dtype(np.float32): 1, np.dtype(np.int8): 2, np.dtype(np.uint8): 3,
         np.dtype(np.int16): 4, np.dtype(np.uint16): 5, np.dtype(np.int32): 6, np.dtype(np.uint32): 7,
         np.dtype(np.bool_): 8}


class Op(ctypes.Structure):
    _fields_ = [("code", ctypes.c_int64), ("n", ctypes.c_int64), ("m", ctypes.c_int64), ("m2", ctypes.c_int64),
                ("fn", ctypes.c_void_p), ("p", ctypes.c_void_p * 8)]


class Loop(ctypes.Structure):
    _fields_ = [("k_end", ctypes.c_int64), ("grid", ctypes.c_int64),
                ("start", ctypes.c_double), ("step", ctypes.c_double), ("a", ctypes.c_double),
                ("b", ctypes.c_double), ("den", ctypes.c_double), ("exact_h", ctypes.c_int64),
                ("time_c", ctypes.c_void_p), ("h_c", ctypes.c_void_p), ("wall_limit", ctypes.c_double),
                ("block", ctypes.c_void_p), ("rows", ctypes.c_int64), ("cap", ctypes.c_int64),
                ("width", ctypes.c_int64), ("every", ctypes.c_int64), ("rec_idx", ctypes.c_void_p),
                ("pool", ctypes.c_void_p), ("profile", ctypes.c_int64),
                ("k", ctypes.c_int64), ("op", ctypes.c_int64), ("fmi_ns", ctypes.c_int64),
                ("event", ctypes.c_int64), ("status", ctypes.c_int64), ("event_op", ctypes.c_int64)]


class NotCompiled(Exception):
    """Why a run takes the Python loop."""


# -- the library --------------------------------------------------------------

def library_path():
    return Path(os.environ.get("COSIM_STEP_LOOP_LIB") or LIBRARY)


@functools.lru_cache(maxsize=None)
def _load(path):
    """(ctypes library, None) or (None, why it is not used)."""
    if not path.is_file():
        return None, f"{path} is not built (make steploop builds it)"
    digest = path.with_name(path.name + ".sha256")
    try:
        expected = digest.read_text().split()[0]
    except (OSError, IndexError):
        return None, f"{digest} is missing: the library cannot be checked (rebuild with make steploop)"
    if hashlib.sha256(path.read_bytes()).hexdigest() != expected:
        return None, f"{path} does not match its checksum ({digest.name}): it is damaged (rebuild with make steploop)"
    try:
        lib = ctypes.CDLL(str(path))
        for name in ("sl_abi", "sl_op_size", "sl_loop_size", "sl_run", "sl_csv", "sl_csv_max"):
            getattr(lib, name).restype = ctypes.c_int64
        abi, op, loop = lib.sl_abi(), lib.sl_op_size(), lib.sl_loop_size()
    except (OSError, AttributeError) as e:
        return None, f"{path} cannot be loaded by this Python: {e} (rebuild with make steploop)"
    if (abi, op, loop) != (ABI, ctypes.sizeof(Op), ctypes.sizeof(Loop)):
        return None, (f"{path} was built for another version of the loop (ABI {abi}, records of {op} and {loop} "
                      f"bytes; this Python expects ABI {ABI}, {ctypes.sizeof(Op)} and {ctypes.sizeof(Loop)}): "
                      f"rebuild with make steploop")
    lib.sl_run.argtypes = (ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p)
    lib.sl_csv.argtypes = (ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64)
    return lib, None


def csv_text(rows):
    """The CSV text of float64 rows as the recorder writes them ("%.17g", see
    steploop.c's sl_csv), in C: bytes, or None without the library."""
    lib, _ = library()
    if lib is None or os.environ.get("COSIM_LOOP") == "python":
        return None
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    cap = rows.size * lib.sl_csv_max() + 1
    out = ctypes.create_string_buffer(cap)
    n = lib.sl_csv(_data(rows), rows.shape[0], rows.shape[1], out, cap)
    return out.raw[:n] if n >= 0 else None


def library():
    """(library, None) or (None, reason)."""
    return _load(library_path())


def describe():
    """Which loop runs: for `cosim --version`."""
    if os.environ.get("COSIM_LOOP") == "python":
        return "python (COSIM_LOOP=python)"
    lib, reason = library()
    return f"compiled ({library_path()})" if lib is not None else f"python: {reason}"


# -- translation ----------------------------------------------------------------

def _address(x):
    """The address a ctypes argument passes."""
    if isinstance(x, ctypes.c_void_p):
        return x.value or 0
    if isinstance(x, (ctypes.Array, ctypes.c_double, ctypes.c_bool)):
        return ctypes.addressof(x)
    obj = getattr(x, "_obj", None)  # ctypes.byref(obj)
    if obj is not None and type(x).__name__ == "CArgObject":
        return ctypes.addressof(obj)
    raise NotCompiled(f"an FMI call argument of type {type(x).__name__}")


def _number(x):
    if isinstance(x, (ctypes.c_size_t, ctypes.c_int, ctypes.c_bool)):
        return int(x.value)
    raise NotCompiled(f"an FMI call argument of type {type(x).__name__}")


def _data(a, dtype=None):
    if not isinstance(a, np.ndarray) or not a.flags.c_contiguous or (dtype is not None and a.dtype != dtype):
        raise NotCompiled("a pool operation on an array the C loop does not take")
    return a.__array_interface__["data"][0]


class Program:
    """The operation records of one macro step and, per record, what Python
    needs at its events: (fail, function name, 0 | 1: the time a failure
    names is t_k | t_k+1, on_terminate, python op)."""

    def __init__(self, execution):
        self.ex = execution
        self.ops, self.info = [], []
        self.keep = []  # arrays the records point into

    def add(self, code, at_next=0, n=0, m=0, m2=0, fn=None, p=(), fail=None, name="", on_terminate=None,
            python=None):
        self.ops.append((code, n, m, m2, fn, p))
        self.info.append((fail, name, at_next, on_terminate, python))

    def conversion(self, op, at_next):
        """A Conversion's items as SL_CONVERT records; in Python when one is
        unchecked between different representations (a numpy scalar cast)."""
        items = []
        for src, src_rep, dst, rep, lo, hi, _ in op.items:
            if lo is None and src_rep != rep:
                return self.add(PYTHON, at_next, python=op)
            checked = lo is not None
            items += [src, REPS[src_rep], dst, REPS[rep], int(checked),
                      max(lo, INT64[0]) if checked else 0, min(hi, INT64[1]) if checked else 0]
        table = np.array(items, dtype=np.int64)
        self.keep.append(table)
        return self.add(CONVERT, at_next, n=len(op.items), python=op,
                        p=(_data(op.out["f"], np.float64), _data(op.into["f"], np.float64), _data(table)))

    def pool_op(self, op, at_next):
        if isinstance(op, Conversion):
            return self.conversion(op, at_next)
        if not isinstance(op, functools.partial):
            raise NotCompiled(f"an operation {op!r} of a batch")
        f, args, kw = op.func, op.args, op.keywords
        if getattr(f, "__name__", "") == "take" and isinstance(getattr(f, "__self__", None), np.ndarray) \
                and len(args) == 4 and args[1] is None and args[3] == "clip" and not kw:
            src, dst = args[0], args[2]
            return self.add(TAKE, at_next, n=len(src), p=(_data(dst, np.float64), _data(f.__self__, np.float64),
                                                          _data(src, np.intp)))
        if f in (np.multiply, np.add) and len(args) == 2 and set(kw) == {"out"} and kw["out"] is args[0] \
                and len(args[0]) == len(args[1]):
            return self.add(MUL if f is np.multiply else ADD, at_next, n=len(args[0]),
                            p=(_data(args[0], np.float64), _data(args[1], np.float64)))
        if f is np.copyto and len(args) == 2 and kw == {"casting": "unsafe"}:
            dst, src = args
            if dst.dtype not in TYPES or src.dtype not in TYPES or len(dst) != len(src) or \
                    np.float64 not in (dst.dtype, src.dtype):
                raise NotCompiled(f"a copy from {src.dtype} to {dst.dtype}")
            return self.add(CAST, at_next, n=len(dst), m=TYPES[dst.dtype], m2=TYPES[src.dtype],
                            p=(_data(dst), _data(src)), python=op)
        raise NotCompiled(f"an operation {getattr(f, '__name__', f)!r} of a batch")

    def fmi_call(self, call, name, fail, at_next):
        on_terminate = None
        compiled = getattr(call, "compiled", None)  # FMI 3 doStep: (call, terminateSimulation, on_terminate)
        if compiled is not None:
            call, _, on_terminate = compiled
        if not isinstance(call, functools.partial) or not isinstance(call.func, ctypes._CFuncPtr) or call.keywords:
            raise NotCompiled(f"{name} is not a plain FMI call (an FMI call hook sees every call)")
        fn, a = ctypes.cast(call.func, ctypes.c_void_p).value, call.args
        if name.endswith("DoStep"):
            if a[1] is not self.ex.time or a[2] is not self.ex.h:
                raise NotCompiled(f"{name} does not read the run's time")
            if name.startswith("fmi2") and len(a) == 4:
                return self.add(STEP2, at_next, n=_number(a[3]), fn=fn, p=(_address(a[0]),), fail=fail, name=name)
            if len(a) == 8 and on_terminate is not None:
                return self.add(STEP3, at_next, n=_number(a[3]), fn=fn, p=[_address(x) for x in (a[0],) + a[4:]],
                                fail=fail, name=name, on_terminate=on_terminate)
        elif name.endswith("Binary") and len(a) == 6:
            return self.add(BIN3, at_next, n=_number(a[2]), m=_number(a[5]), fn=fn,
                            p=[_address(a[i]) for i in (0, 1, 3, 4)], fail=fail, name=name)
        elif name.startswith("fmi2") and len(a) == 4:
            return self.add(IO2, at_next, n=_number(a[2]), fn=fn, p=[_address(a[i]) for i in (0, 1, 3)],
                            fail=fail, name=name)
        elif name.startswith("fmi3") and len(a) == 5:
            return self.add(IO3, at_next, n=_number(a[2]), m=_number(a[4]), fn=fn,
                            p=[_address(a[i]) for i in (0, 1, 3)], fail=fail, name=name)
        raise NotCompiled(f"{name} with {len(a)} arguments")

    def batch(self, batch, at_next):
        for op in batch.before:
            self.pool_op(op, at_next)
        for call, name, fail, after in batch.calls:
            self.fmi_call(call, name, fail, at_next)
            if after is not None:
                self.pool_op(after, at_next)

    def hold(self):
        ex = self.ex
        self.add(HOLD, n=len(ex.hold_src), p=(_data(ex.out_pool, np.float64), _data(ex.hold_src, np.intp),
                                              _data(ex.hold_dst, np.intp)))

    def records(self):
        ops = (Op * len(self.ops))()
        for rec, (code, n, m, m2, fn, p) in zip(ops, self.ops):
            rec.code, rec.n, rec.m, rec.m2, rec.fn = code, n, m, m2, fn
            for i, x in enumerate(p):
                rec.p[i] = x
        return ops


def compile_loop(master):
    """A CompiledLoop for this master's run, or the reason (str) it takes the
    Python loop. Called after initialization (the batches are bound)."""
    if os.environ.get("COSIM_LOOP") == "python":
        return "asked for (COSIM_LOOP=python)"
    lib, reason = library()
    if lib is None:
        return reason
    ex = master.execution
    if ex.hook is not None:
        return "an FMI call hook is set (--trace-fmi or fmi_hook): every call goes through Python"
    step = type(master.algorithm).step
    if step not in (Algorithm.step, Sequential.step):  # the parts it runs are step_parts() only for these
        return f"the algorithm {type(master.algorithm).__name__} has a step the compiled loop does not know"
    for name, slave in ex.slaves.items():
        if type(slave) is not Slave:  # e.g. a Model Exchange component: its step is Python's
            return f"component '{name}' is a {type(slave).__name__}, not a co-simulation FMU the C loop steps"
    try:
        return CompiledLoop(lib, master, profile=os.environ.get("COSIM_LOOP_PROFILE") == "1")
    except NotCompiled as e:
        return str(e)


class CompiledLoop:
    def __init__(self, lib, master, profile=False):
        self.lib, ex, sim = lib, master.execution, master.sim
        prog = Program(ex)
        for part, at_next in master.algorithm.step_parts():
            if part == "hold":
                prog.hold()
            else:
                prog.batch(part, at_next)
        self.info, self.keep = prog.info, prog.keep
        self.ops = prog.records()
        self.n_ops = len(prog.ops)
        L = self.L = Loop()
        if sim.time_points == "decimal":
            grid = time_grid(sim.start, sim.step, "decimal")
            a, b, den = grid.exact  # (a + k b) / den
            if max(abs(a), abs(a + sim.n_steps * b), den) >= EXACT:
                raise NotCompiled(f"the decimal time grid of step {sim.step!r} needs integers beyond 2^53")
            L.grid, L.a, L.b, L.den, L.exact_h = 1, a, b, den, 1
        else:
            L.grid, L.start, L.step = 0, sim.start, sim.step
        L.time_c, L.h_c = ctypes.addressof(ex.time), ctypes.addressof(ex.h)
        L.wall_limit, L.profile = WALL_LIMIT, int(profile)
        L.pool = _data(ex.out_pool, np.float64)

    def run(self, master, stop, n, t):
        """Steps 0 .. n of the time grid t (k -> t_k) as Master._loop does."""
        state, L = master.state, self.L
        recorder, every, per_step, limits, at_end = None, master.plan.record_every, False, [], []
        for o in master.observers:
            if type(o) is RecorderObserver and not o.recorder.text_readers:
                recorder = o.recorder  # rows written by C, into its blocks
                at_end.append(lambda k, t_k, tick=recorder.tick: tick())
                continue
            if not hasattr(o, "after_step"):
                continue
            if type(o) is RecorderObserver:  # String/Binary columns: Python records at each record point
                limits.append(lambda k: (k // every + 1) * every)
            elif type(o) is ProgressObserver:
                limits.append(lambda k, o=o: o.next_report if o.next_report > k else k + 1)
            else:
                per_step = True
            at_end.append(o.after_step)
        if recorder is not None:
            L.every, L.width, L.cap = every, recorder.width, BLOCK_ROWS
            L.rec_idx = _data(recorder.index, np.intp)
        run, ops, ref = self.lib.sl_run, ctypes.addressof(self.ops), ctypes.byref(L)
        L.k, L.op = 0, 0
        wall0 = time.perf_counter()
        for o in master.observers:  # duck-typed observers may lack the hook
            getattr(o, "loop_started", lambda w: None)(wall0)
        try:
            while L.k < n:
                k = L.k
                k_end = k + 1 if per_step or stop.signal is not None else min([n] + [f(k) for f in limits])
                if recorder is not None:
                    if recorder.rows == BLOCK_ROWS:
                        recorder._new_block()
                    free = BLOCK_ROWS - recorder.rows
                    k_end = min(k_end, (k // every + free) * every)
                    L.block, L.rows = _data(recorder.blocks[-1]), recorder.rows
                L.k_end = k_end
                event = run(ops, self.n_ops, ref)
                if recorder is not None:
                    recorder.total += L.rows - recorder.rows
                    recorder.rows = L.rows
                if event >= EV_STATUS:
                    self._event(event, t)
                    continue
                if L.op:
                    continue
                t_next = t(L.k)
                for observe in at_end:
                    observe(L.k, t_next)
                if master._stopping(stop, L.k, t_next):
                    break
        finally:
            state.wall = time.perf_counter() - wall0
            state.steps = L.k
            state.t_end = t(L.k)
            if L.profile:
                state.c_loop_time = L.fmi_ns * 1e-9

    def _event(self, event, t):
        L = self.L
        fail, name, at_next, on_terminate, python = self.info[L.event_op]
        if event == EV_PYTHON:
            python()
            return
        if event == EV_TERMINATE:
            on_terminate()
            if L.status <= WARNING:
                return
        error = fail(name, int(L.status), t(L.k + at_next))
        if error is not None:
            raise error
