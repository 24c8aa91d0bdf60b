"""ctypes access to the batch evaluator (c_src/batch/pid_batch.c): the same C
PID, scheduler and Hammerstein code the FMUs run, compiled into
build/batch/libpidbatch.so (built here, the one build rule of this library,
when it is missing or older than its sources)."""

import ctypes
import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
SOURCES = [ROOT / "c_src/batch/pid_batch.c"] + [
    ROOT / "c_src/common" / f"{n}.c"
    for n in ("pid_sched", "pid23", "gain_table", "avsa_map", "avsa_schedule", "hammerstein", "ref_filter",
              "vsa_math")]
HEADERS = list((ROOT / "c_src/common").glob("*.h")) + [ROOT / "c_src/batch/pid_batch.h"]
LIB = ROOT / "build/batch/libpidbatch.so"
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra", "-Wpedantic",
          "-Werror"]

PB_LITERAL, PB_RMSE, PB_DU_RMS, PB_SS_ERR, PB_OVERSHOOT, PB_SAT_FRAC, PB_NMETRICS = range(7)
METRIC_NAMES = ("literal", "rmse", "du_rms", "ss_err", "overshoot", "sat_frac")
AW = {"none": 1, "clamping": 2}
LATENCY = {"none": 0, "jacobi": 1, "delay": 2}  # pid_batch.h BATCH_LAT_*
PRESET = {"off": 1, "holding": 2, "continuous": 3, "shift": 4}  # pid_sched.h SCHED_PRESET_*


class BatchSpec(ctypes.Structure):
    _fields_ = [("model", ctypes.c_int), ("corrected", ctypes.c_int), ("anti_windup", ctypes.c_int),
                ("ref_order", ctypes.c_int), ("n_steps", ctypes.c_int), ("reversal", ctypes.c_int),
                ("A_r", ctypes.c_double),
                ("ref_tau", ctypes.c_double), ("v_max", ctypes.c_double), ("Ts", ctypes.c_double),
                ("limit_deg", ctypes.c_double), ("settle_time", ctypes.c_double),
                ("coeffs", ctypes.POINTER(ctypes.c_double)),
                ("latency_mode", ctypes.c_int), ("latency", ctypes.c_double),
                ("plant_model", ctypes.c_int), ("plant_w", ctypes.c_double), ("plant_before", ctypes.c_int),
                ("scen_r", ctypes.POINTER(ctypes.c_double)), ("scen_S", ctypes.POINTER(ctypes.c_double)),
                ("scen_tau", ctypes.POINTER(ctypes.c_double)), ("theta0", ctypes.c_double),
                ("amp_tau", ctypes.c_double), ("preset", ctypes.c_int), ("preset_jump", ctypes.c_double),
                ("inverse", ctypes.c_int)]


def build(lib=LIB):
    """Compile the library if it is missing or older than a source; returns its path."""
    lib = Path(lib)
    newest = max(p.stat().st_mtime for p in SOURCES + HEADERS)
    if lib.is_file() and lib.stat().st_mtime >= newest:
        return lib
    lib.parent.mkdir(parents=True, exist_ok=True)
    tmp = lib.with_name(f"{lib.name}.{os.getpid()}.tmp")
    cmd = [os.environ.get("CC", "cc"), *CFLAGS, f"-I{ROOT / 'c_src/common'}", f"-I{ROOT / 'c_src/batch'}",
           *map(str, SOURCES), "-o", str(tmp), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"building {lib} failed:\n{' '.join(cmd)}\n{r.stderr}")
    tmp.replace(lib)
    return lib


_loaded = {}


def library(lib=LIB):
    key = str(lib)
    if key not in _loaded:
        dll = ctypes.CDLL(str(build(lib)))
        dbl = ctypes.POINTER(ctypes.c_double)
        dll.pid_batch_eval.argtypes = [ctypes.POINTER(BatchSpec), ctypes.c_int, dbl, dbl]
        dll.pid_batch_eval.restype = ctypes.c_int
        dll.pid_batch_trace.argtypes = [ctypes.POINTER(BatchSpec), dbl, dbl, dbl, dbl]
        dll.pid_batch_trace.restype = ctypes.c_int
        dll.pid_batch_eval_tables.argtypes = [ctypes.POINTER(BatchSpec), ctypes.c_int, dbl, dbl]
        dll.pid_batch_eval_tables.restype = ctypes.c_int
        dll.pid_batch_trace_table.argtypes = [ctypes.POINTER(BatchSpec), dbl, dbl, dbl, dbl]
        dll.pid_batch_trace_table.restype = ctypes.c_int
        dll.avsa_stiffness_from_dv.argtypes = [ctypes.c_int, ctypes.c_double]
        dll.avsa_stiffness_from_dv.restype = ctypes.c_double
        _loaded[key] = dll
    return _loaded[key]


def make_spec(model, A_r, *, corrected=False, anti_windup="none", ref_order=2, ref_tau=0.25,
              duration=10.0, reversal=False, v_max=12.0, Ts=0.012, limit_deg=90.0, settle_time=1.0,
              latency="none", delay=0.0, plant_model=-1, plant_w=0.0, plant_before=-1, coeffs=None,
              preset="off", preset_jump=0.5, inverse=False):
    """model: 0..4 (dV = 1..5 V); A_r in deg; duration in s per step (834 samples
    for 10 s); reversal: a second step to -A_r after the first duration;
    latency: none | jacobi | delay (delay samples, fractional ok); plant_model,
    plant_w: the plant's Table 1 column and blend weight (-1: the controller's);
    plant_before: the plant's column over the first half of each plateau (-1: no switch);
    preset: off | holding | continuous | shift, the integrator preset at a dV jump of >= preset_jump V;
    inverse: the controller's static inverse (its gains act on eq. 10's static output);
    coeffs: None for Table 1, or 30 values a1 a2 a3 r1 r2 r3 for dV = 1..5 (identified models)."""
    n = int(np.ceil(duration / Ts - 1e-9)) + 1
    spec = BatchSpec(int(model), int(bool(corrected)), AW[anti_windup], int(ref_order),
                     2 * n if reversal else n, int(bool(reversal)), float(A_r), float(ref_tau),
                     float(v_max), float(Ts), float(limit_deg), float(settle_time), None, LATENCY[latency],
                     float(delay), int(plant_model), float(plant_w), int(plant_before))
    spec.preset, spec.preset_jump = PRESET[preset], float(preset_jump)
    spec.inverse = int(bool(inverse))
    if coeffs is not None:  # 5 x (a1 a2 a3 r1 r2 r3) instead of Table 1; kept alive with the spec
        spec._coeffs = np.ascontiguousarray(coeffs, dtype=float).reshape(30)
        spec.coeffs = _ptr(spec._coeffs)
    return spec


def make_scenario_spec(r_deg, S, tau=None, *, theta0=None, anti_windup="clamping", latency="none", delay=0.0,
                       corrected=False, coeffs=None, v_max=12.0, Ts=0.012, limit_deg=90.0, amp_tau=0.0,
                       preset="off", preset_jump=0.5, inverse=False):
    """A scenario's loop (pid_batch.h, scen_r): r_deg the filtered position reference
    (deg), S the stiffness reference (N.m/rad), tau the external torque r_lever F_dist
    (N.m), one value a sample; theta0 the link's start (default r_deg[0])."""
    spec = make_spec(0, 0.0, corrected=corrected, anti_windup=anti_windup, v_max=v_max, Ts=Ts,
                     limit_deg=limit_deg, latency=latency, delay=delay, coeffs=coeffs)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (r_deg, S, np.zeros(len(r_deg)) if tau is None
                                                               else tau)]
    if len({len(a) for a in arrays}) != 1 or len(arrays[0]) < 1:
        raise ValueError(f"scenario arrays must have one equal, non-zero length: {[len(a) for a in arrays]}")
    spec._scen = arrays  # kept alive with the spec
    spec.scen_r, spec.scen_S, spec.scen_tau = map(_ptr, arrays)
    spec.n_steps = len(arrays[0])
    spec.theta0 = float(arrays[0][0] if theta0 is None else theta0)
    spec.amp_tau = float(amp_tau)
    spec.preset, spec.preset_jump = PRESET[preset], float(preset_jump)
    spec.inverse = int(bool(inverse))
    return spec


def stiffness_for_dv(theta_ref_deg, dV):
    """The stiffness reference (N.m/rad) whose eq. 4 voltage difference is dV on the
    branch the controller picks for each theta_ref (CW when > 0): avsa_map.c."""
    f = library().avsa_stiffness_from_dv
    return np.array([f(0 if r > 0.0 else 1, float(dV)) for r in np.atleast_1d(theta_ref_deg)])


def evaluate_tables(spec, tables):
    """tables: (n, 5, 9, 4) GAHAM tables (dV, A_r, P I D N). Returns (n, 6) metrics."""
    t = np.ascontiguousarray(np.reshape(tables, (-1, 5 * 9 * 4)), dtype=float)
    out = np.empty((t.shape[0], PB_NMETRICS))
    if library().pid_batch_eval_tables(ctypes.byref(spec), t.shape[0], _ptr(t), _ptr(out)) != 0:
        raise ValueError(f"pid_batch_eval_tables refused the spec {spec_dict(spec)}")
    return out


def trace_table(spec, table):
    """(t, r, theta, u) of one evaluation with a (5, 9, 4) table."""
    tb = np.ascontiguousarray(table, dtype=float).reshape(180)
    n = spec.n_steps
    r, th, u = np.empty(n), np.empty(n), np.empty(n)
    if library().pid_batch_trace_table(ctypes.byref(spec), _ptr(tb), _ptr(r), _ptr(th), _ptr(u)) != 0:
        raise ValueError(f"pid_batch_trace_table refused the spec {spec_dict(spec)}")
    return np.arange(n) * spec.Ts, r, th, u


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def evaluate(spec, gains):
    """gains: (n, 4) array of P, I, D, N (paper units). Returns (n, 6) metrics."""
    g = np.ascontiguousarray(np.atleast_2d(gains), dtype=float)
    out = np.empty((g.shape[0], PB_NMETRICS))
    if library().pid_batch_eval(ctypes.byref(spec), g.shape[0], _ptr(g), _ptr(out)) != 0:
        raise ValueError(f"pid_batch_eval refused the spec {spec_dict(spec)}")
    return out


def trace(spec, gains):
    """(t, r, theta, u) of one evaluation: s, deg, deg, V."""
    g = np.ascontiguousarray(gains, dtype=float)
    n = spec.n_steps
    r, th, u = np.empty(n), np.empty(n), np.empty(n)
    if library().pid_batch_trace(ctypes.byref(spec), _ptr(g), _ptr(r), _ptr(th), _ptr(u)) != 0:
        raise ValueError(f"pid_batch_trace refused the spec {spec_dict(spec)}")
    return np.arange(n) * spec.Ts, r, th, u


def spec_dict(spec):
    return {name: getattr(spec, name) for name, _ in spec._fields_}
