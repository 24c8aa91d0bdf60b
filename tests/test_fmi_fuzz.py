"""Random FMI call sequences with random values on every FMU (FMI 2 and 3).

An independent model of the co-simulation state machine, written from the
standard, says which calls are allowed in which phase. For every call: no
crash; a refused or failed call returns Error (or Discard for a step) with a
log message; an allowed call never leaves a NaN in an output it returns OK.
`make fuzz` runs far more sequences (VSA_FUZZ_SEQUENCES); the sanitizer test
runs this file again against ASan/UBSan builds."""
import math
import os
import random

import pytest

from support.fmu_harness import DISCARD, ERROR, OK, WARNING, Fmu, all_fmus

SEQUENCES = int(os.environ.get("VSA_FUZZ_SEQUENCES", "150"))
CALLS = 30
INST, INIT, STEP, FAILED, TERM, ERR = "instantiated", "init", "step", "failed", "terminated", "error"
ALIVE = {INST, INIT, STEP, FAILED, TERM, ERR}
ALLOWED = {
    "enter_init": {INST},
    "exit_init": {INIT},
    "do_step": {STEP},
    "terminate": {STEP, FAILED, ERR},
    "reset": ALIVE,
    "get": {INIT, STEP, FAILED, TERM, ERR},
    "get_state": ALIVE,
    "set_state": ALIVE,
}
FMUS = all_fmus(test_models=True)


def settable_phases(v):
    if v.variability == "constant" or v.causality not in ("parameter", "input"):
        return set()
    if v.causality == "input" or v.variability == "tunable":
        return {INST, INIT, STEP}
    return {INST, INIT}


GUIDED = {INST: ["set", "set", "enter_init"], INIT: ["set", "get", "exit_init"],
          STEP: ["do_step", "do_step", "do_step", "get_all", "set", "get_state", "terminate"],
          FAILED: ["set_state", "get_all", "terminate", "reset"], TERM: ["get", "reset"],
          ERR: ["get", "reset"]}


def random_value(rng, v):
    t = v.type
    if rng.random() < 0.6 and v.start is not None:  # mostly a valid value
        if t == "Boolean":
            return v.start in (True, "true")
        if t == "String":
            return v.start
        return float(v.start) if t in ("Real", "Float64") else int(v.start)
    if t in ("Real", "Float64"):
        lo = float(v.min) if v.min is not None else -100.0
        hi = float(v.max) if v.max is not None else 100.0
        start = float(v.start) if v.start is not None else 0.0
        return rng.choice([start, start, rng.uniform(lo, hi), rng.uniform(-1e3, 1e3), 0.0,
                           math.nan, math.inf, -1e300, lo - 1.0, hi + 1.0])
    if t in ("Integer", "Int32"):
        return rng.choice([int(v.start or 0), rng.randint(-5, 20), -(2**31), 2**31 - 1])
    if t == "Enumeration":
        return rng.choice([int(v.start or 1), 1, 2, 0, 99, -3])  # an output may have no start
    if t == "Boolean":
        return rng.choice([True, False])
    return rng.choice([v.start or "", "", "0 1; 2 3", "garbage", "x" * 2000, "1 2; 0 5"])


def random_step(rng, time):
    h = rng.choice([0.012] * 6 + [0.024, 0.001, 0.0, -0.012, math.nan, 0.0123])
    t = time if rng.random() < 0.9 else rng.choice([time + 1.0, -1.0, math.nan])
    return t, h


def run_sequence(f, rng, seen):
    phase, time, snapshots = INST, 0.0, []
    settable = [v for v in f.md.modelVariables if v.name != "time"]
    reals = [v.valueReference for v in f.md.modelVariables
             if v.type in ("Real", "Float64") and v.causality == "output"]
    for _ in range(CALLS):
        action = rng.choice(["set", "set", "get", "get_all", "enter_init", "exit_init",
                             "do_step", "terminate", "reset", "get_state", "set_state"])
        if rng.random() < 0.75:  # mostly follow the standard, to reach deep phases
            action = rng.choice(GUIDED[phase])
        logged = len(f.log)
        if action == "set":
            v = rng.choice(settable)
            status = f.set(v.name, random_value(rng, v))
            allowed = phase in settable_phases(v)
        elif action in ("get", "get_all"):
            if action == "get":
                status, value = f.get(rng.choice(settable).name)
                values = [value] if isinstance(value, float) else []
            else:
                fn = "getReal" if f.version == 2 else "getFloat64"
                status, values = f.call(fn, reals)
                values = list(values or [])
            allowed = phase in ALLOWED["get"]
            if status <= WARNING:
                assert all(math.isfinite(x) for x in values), f"non-finite output: {values}"
        elif action == "do_step":
            t, h = random_step(rng, time)
            status = f.do_step(t, h)
            allowed = phase in ALLOWED["do_step"]
            seen.add(("step", status))
            if status <= WARNING:
                time = t + h
        elif action == "get_state":
            status, state = f.get_state()
            allowed = True
            if status == OK:
                snapshots.append((state, phase, time))
        elif action == "set_state":
            if not snapshots:
                continue
            state, snap_phase, snap_time = rng.choice(snapshots)
            status = f.set_state(state)
            allowed = True
            if status == OK:
                phase, time = snap_phase, snap_time
                continue
        else:
            status = {"enter_init": f.enter_init, "exit_init": f.exit_init,
                      "terminate": f.terminate, "reset": f.reset}[action]()
            allowed = phase in ALLOWED[action]
        seen.add((action, phase, allowed))
        if not allowed:
            assert status == ERROR, f"{action} in {phase} returned {status}"
        if status >= DISCARD:
            assert len(f.log) > logged, f"{action} returned {status} without a log message"
        # the standard's transitions
        if status == ERROR:
            phase = ERR
        elif status == DISCARD:
            assert action == "do_step"
            # FMI 2 enters stepFailed; an FMI 3 Discard leaves the FMU as it was before the call,
            # still in Step Mode (it may step again from lastSuccessfulTime)
            phase = FAILED if f.version == 2 else STEP
        elif action == "enter_init":
            phase, time = INIT, 0.0
        elif action == "exit_init":
            phase = STEP
        elif action == "terminate":
            phase = TERM
        elif action == "reset":
            phase = INST
    for state, _, _ in snapshots:
        f.call("freeFMUstate" if f.version == 2 else "freeFMUState", state)


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_random_call_sequences(path):
    rng = random.Random(f"{path.parent.name}/{path.name}")
    f = Fmu(path)
    seen = set()
    try:
        for _ in range(SEQUENCES):
            run_sequence(f, rng, seen)
            assert f.reset() == OK, f.messages()[-3:]  # only a fatal state could refuse it
            f.log.clear()
    finally:
        f.free()
    # the sequences reached stepping, and were refused in the wrong phases
    assert ("step", OK) in seen
    assert ("do_step", INST, False) in seen
    assert any(a == "exit_init" and not ok for a, *rest in seen if len(rest) == 2 for ok in rest[1:])
