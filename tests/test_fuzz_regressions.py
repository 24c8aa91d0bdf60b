"""The call sequences random fuzzing found before the fix, replayed exactly.

Each was found by tests/test_fmi_fuzz.py (the Python fuzzer: random.Random
seeded with the string below, the sequence at that index, CALLS = 30), where
FlexibleJoint returned OK with inf in its outputs: start values such as
theta0 = -1e300 are finite, but the deformation q0 - theta0 made the stiffness
polynomial K(phi) overflow. Initialization now refuses them with a message
naming the start value and the range that works, and a get never returns a
non-finite value with OK (the glue checks every Real it hands out)."""
import math

import pytest

from support.fmu_harness import ERROR, OK, WARNING, Fmu, fmu_path

# (seed string, sequence index, version, calls as (method, args)); each replay must end in the
# refusal that names theta0 (test_found_sequence_is_refused_cleanly)
FOUND = [
    ('fmus/FlexibleJoint.fmu', 16293, 2, [
        ('set', ['tau_e', 0.0]),
        ('reset', []),
        ('set', ['M', -1.0]),
        ('reset', []),
        ('set', ['phi', 0.0]),
        ('get', ['max_substeps']),
        ('get', ['q0']),
        ('get', ['tau_e']),
        ('enter_init', []),
        ('reset', []),
        ('set', ['B', -1e+300]),
        ('get', ['K_c0']),
        ('reset', []),
        ('set', ['theta0', -1e+300]),
        ('enter_init', []),
        ('set', ['tau_e0', 0.0]),
        ('exit_init', []),
        ('get_state', []),
        ('get_state', []),
        ('call', ['getReal', [10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26]]),
        ('get', ['substeps']),
        ('get', ['rtol']),
        ('get', ['B1']),
        ('get', ['K1_c0']),
        ('get', ['d_link']),
        ('get', ['M']),
        ('get', ['thetad2']),
        ('call', ['getReal', [10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26]]),
    ]),
    ('fmi3/FlexibleJoint.fmu', 8371, 3, [
        ('do_step', [0.0, 0.0123]),
        ('reset', []),
        ('enter_init', []),
        ('exit_init', []),
        ('get', ['tau_e2']),
        ('terminate', []),
        ('get', ['tau_e1']),
        ('reset', []),
        ('set', ['tau', -101.0]),
        ('exit_init', []),
        ('get', ['thetad1']),
        ('reset', []),
        ('enter_init', []),
        ('get', ['K2_c0']),
        ('do_step', [0.0, 0.012]),
        ('reset', []),
        ('set', ['tau_e2_0', 0.0]),
        ('set', ['theta1_0', 0.1]),
        ('set', ['substeps', 2147483647]),
        ('get', ['theta2_0']),
        ('get', ['tau_e']),
        ('reset', []),
        ('enter_init', []),
        ('get', ['theta']),
        ('set', ['K_c0', 30.0]),
        ('set', ['theta0', -1e+300]),
        ('get', ['q']),
        ('get', ['K']),
    ]),
]


def _replay(f, calls):
    """Run the calls; every value returned with OK or Warning must be finite."""
    statuses = []
    for method, args in calls:
        if method == "call":
            fn = "getReal" if f.version == 2 else "getFloat64"
            status, values = f.call(fn, args[1])
            values = list(values or [])
        elif method == "get":
            status, value = f.get(args[0])
            values = [value] if isinstance(value, float) else []
        elif method == "get_state":
            status, _ = f.get_state()
            values = []
        else:
            status = getattr(f, method)(*args)
            values = []
        if status <= WARNING:
            assert all(math.isfinite(x) for x in values), (method, args, values)
        statuses.append(status)
    return statuses


@pytest.mark.parametrize("seed,index,version,calls", FOUND,
                         ids=[f"{s}#{i}" for s, i, _, _ in FOUND])
def test_found_sequence_is_refused_cleanly(seed, index, version, calls):
    f = Fmu(fmu_path("FlexibleJoint", version))
    try:
        _replay(f, calls)
        overflow = [m for m in f.messages() if "theta0" in m and "must be below" in m]
        assert overflow, f.messages()[-5:]
    finally:
        f.free()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,value", [("theta0", -1e300), ("q0", 1e300), ("qd0", 1e200),
                                        ("tau_e0", 1e300), ("K_c3", 1e300)])
def test_overflowing_start_values_are_refused_at_initialization(version, name, value):
    f = Fmu(fmu_path("FlexibleJoint", version))
    try:
        assert f.set(name, value) == OK
        assert f.enter_init() == OK
        assert f.exit_init() == ERROR
        msg = f.messages()[-1]
        assert name in msg or name.startswith("K_") and "coefficients" in msg, msg
        assert "below" in msg, msg
        # nothing non-finite comes out afterwards, in the error phase
        fn = "getReal" if version == 2 else "getFloat64"
        reals = [v.valueReference for v in f.md.modelVariables
                 if v.causality == "output" and v.type in ("Real", "Float64")]
        status, values = f.call(fn, reals)
        assert status == ERROR or all(math.isfinite(x) for x in values), values
    finally:
        f.free()


@pytest.mark.parametrize("version", [2, 3])
def test_a_value_left_non_finite_is_never_returned(version):
    """The original failure: after a failed read, the stale inf came back with OK."""
    f = Fmu(fmu_path("FlexibleJoint", version))
    try:
        f.set("K_c2", 1e300)  # finite and in range, but K(phi) overflows at phi = 1e100
        f.set("theta0", 1e100)
        f.enter_init()
        fn = "getReal" if version == 2 else "getFloat64"
        for _ in range(2):
            status, values = f.call(fn, [f.vr("K"), f.vr("phi")])
            assert status == ERROR or all(math.isfinite(x) for x in values), (status, values)
    finally:
        f.free()
