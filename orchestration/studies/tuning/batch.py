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


class BatchSpec(ctypes.Structure):
    _fields_ = [("model", ctypes.c_int), ("corrected", ctypes.c_int), ("anti_windup", ctypes.c_int),
                ("ref_order", ctypes.c_int), ("n_steps", ctypes.c_int), ("reversal", ctypes.c_int),
                ("A_r", ctypes.c_double),
                ("ref_tau", ctypes.c_double), ("v_max", ctypes.c_double), ("Ts", ctypes.c_double),
                ("limit_deg", ctypes.c_double), ("settle_time", ctypes.c_double),
                ("coeffs", ctypes.POINTER(ctypes.c_double)),
                ("latency_mode", ctypes.c_int), ("latency", ctypes.c_double),
                ("plant_model", ctypes.c_int), ("plant_w", ctypes.c_double), ("plant_before", ctypes.c_int)]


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
        _loaded[key] = dll
    return _loaded[key]


def make_spec(model, A_r, *, corrected=False, anti_windup="none", ref_order=2, ref_tau=0.25,
              duration=10.0, reversal=False, v_max=12.0, Ts=0.012, limit_deg=90.0, settle_time=1.0,
              latency="none", delay=0.0, plant_model=-1, plant_w=0.0, plant_before=-1, coeffs=None):
    """model: 0..4 (dV = 1..5 V); A_r in deg; duration in s per step (834 samples
    for 10 s); reversal: a second step to -A_r after the first duration;
    latency: none | jacobi | delay (delay samples, fractional ok); plant_model,
    plant_w: the plant's Table 1 column and blend weight (-1: the controller's);
    plant_before: the plant's column over the first half of each plateau (-1: no switch);
    coeffs: None for Table 1, or 30 values a1 a2 a3 r1 r2 r3 for dV = 1..5 (identified models)."""
    n = int(np.ceil(duration / Ts - 1e-9)) + 1
    spec = BatchSpec(int(model), int(bool(corrected)), AW[anti_windup], int(ref_order),
                     2 * n if reversal else n, int(bool(reversal)), float(A_r), float(ref_tau),
                     float(v_max), float(Ts), float(limit_deg), float(settle_time), None, LATENCY[latency],
                     float(delay), int(plant_model), float(plant_w), int(plant_before))
    if coeffs is not None:  # 5 x (a1 a2 a3 r1 r2 r3) instead of Table 1; kept alive with the spec
        spec._coeffs = np.ascontiguousarray(coeffs, dtype=float).reshape(30)
        spec.coeffs = _ptr(spec._coeffs)
    return spec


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
