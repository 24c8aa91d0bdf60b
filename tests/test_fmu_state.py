"""Instances are independent; get/set and serialized FMU state reproduce a run
bit for bit; reset returns every variable to its start value."""
import pytest

from support.fmu_harness import OK, all_fmus

FMUS = all_fmus(test_models=True)
H = 0.012


def real_outputs(f):
    return [v.name for v in f.md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]


def drive(f, t0, n, outputs):
    """n steps from t0 with the inputs held; the outputs after each step."""
    rows, t = [], t0
    for k in range(n):
        assert f.do_step(t, H) == OK, f.messages()
        t = t0 + (k + 1) * H
        rows.append([f.value(o) for o in outputs])
    return rows


def start(f):
    for v in f.md.modelVariables:  # a small non-zero input, so that the state moves
        if v.causality == "input" and v.type in ("Real", "Float64"):
            f.set(v.name, 0.5)
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_state_snapshot_reproduces_the_run(open_fmu, path):
    f = open_fmu(path)
    outs = real_outputs(f)
    start(f)
    drive(f, 0.0, 20, outs)
    s, state = f.get_state()
    assert s == OK
    first = drive(f, 20 * H, 30, outs)
    assert f.set_state(state) == OK
    assert drive(f, 20 * H, 30, outs) == first
    s, data = f.serialize(state)
    assert s == OK
    other = open_fmu(path, instance_name="other")
    start(other)
    s, restored = other.deserialize(data)
    assert s == OK
    assert other.set_state(restored) == OK
    assert drive(other, 20 * H, 30, outs) == first


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_two_instances_are_independent(open_fmu, path):
    a, b = open_fmu(path, instance_name="a"), open_fmu(path, instance_name="b")
    outs = real_outputs(a)
    start(a)
    alone = drive(a, 0.0, 25, outs)
    a.reset()
    start(a)
    assert b.enter_init() == OK and b.exit_init() == OK  # b at its defaults, stepped in between
    together = []
    for k in range(25):
        together += drive(a, k * H, 1, outs)
        drive(b, k * H, 1, outs)
    assert together == alone


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_reset_returns_to_start_values(open_fmu, path):
    f = open_fmu(path)
    params = [v for v in f.md.modelVariables
              if v.causality in ("parameter", "input") and v.type in ("Real", "Float64")
              and v.variability != "constant"]
    for v in params:
        lo = float(v.min) if v.min is not None else None
        new = float(v.start) + 0.25
        if v.max is not None and new > float(v.max):
            new = float(v.start) - 0.25 if lo is None or float(v.start) - 0.25 >= lo else lo
        f.set(v.name, new)
    outs = real_outputs(f)
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
    for v in params:
        assert f.value(v.name) == float(v.start), v.name
    fresh = open_fmu(path, instance_name="fresh")
    assert fresh.enter_init() == OK and fresh.exit_init() == OK
    assert drive(f, 0.0, 10, outs) == drive(fresh, 0.0, 10, outs)
