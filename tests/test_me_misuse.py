"""The Model Exchange side of the glue, call by call through ctypes (FMI 2 and 3):
the state machine an importer drives, and every wrong call refused with the
error status and a logged message naming the call."""
import math

import pytest

from support.fmi_ctypes import RawFmu
from support.fmu_harness import ERROR, OK, fmu_path, refused

FMI = [2, 3]
NX = {"FlexibleJoint": 8, "AVSAPlant": 11}
NZ = {"FlexibleJoint": 0, "AVSAPlant": 8}


@pytest.fixture
def me():
    made = []

    def make(name, fmi, **kw):
        f = RawFmu(fmu_path(name, fmi), model_exchange=True, **kw)
        assert f.c, f.log
        made.append(f)
        return f

    yield make
    for f in made:
        f.free()


def in_continuous_time(f):
    assert f.initialize() == OK, f.log
    assert f.update_discrete_states()[0] == OK, f.log
    assert f.enter_continuous_time_mode() == OK, f.log
    return f


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("name", sorted(NX))
def test_an_importer_sequence_is_accepted(me, name, fmi):
    f = in_continuous_time(me(name, fmi))
    s, x = f.get_states(NX[name])
    assert s == OK and all(math.isfinite(v) for v in x)
    assert f.get_derivatives(NX[name])[0] == OK
    assert f.get_event_indicators(NZ[name])[0] == OK
    assert f.set_time(0.001) == OK
    assert f.set_states(x) == OK
    assert f.completed_integrator_step() == (OK, [False, False])
    assert f.enter_event_mode() == OK
    assert f.update_discrete_states()[0] == OK
    assert f.enter_continuous_time_mode() == OK
    assert f.fn("Terminate")(f.c) == OK


@pytest.mark.parametrize("fmi", FMI)
def test_the_hammerstein_model_asks_for_its_sample_times(me, fmi):
    f = me("AVSAPlant", fmi)
    assert f.set_int("model", f.item("model", "hammerstein")) == OK
    assert f.initialize() == OK
    assert f.update_discrete_states() == (OK, pytest.approx(0.012, abs=1e-15))


@pytest.mark.parametrize("fmi", FMI)
def test_states_set_in_event_mode(me, fmi):
    f = me("FlexibleJoint", fmi)
    assert f.initialize() == OK
    refused(f, f.set_states([0.0] * 8), "SetContinuousStates", "not allowed in event mode")


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("call", ["get_states", "get_derivatives", "get_event_indicators"])
def test_a_vector_of_the_wrong_size(me, fmi, call):
    f = in_continuous_time(me("AVSAPlant", fmi))
    n = {"get_event_indicators": NZ["AVSAPlant"]}.get(call, NX["AVSAPlant"])
    refused(f, getattr(f, call)(n - 1)[0], f"{n - 1} values asked for, but the FMU has {n}")


@pytest.mark.parametrize("fmi", FMI)
def test_a_null_array(me, fmi):
    f = in_continuous_time(me("FlexibleJoint", fmi))
    refused(f, f.get_derivatives(8, null=True)[0], "NULL array for 8 values")


@pytest.mark.parametrize("fmi", FMI)
def test_states_that_are_not_finite(me, fmi):
    f = in_continuous_time(me("FlexibleJoint", fmi))
    refused(f, f.set_states([0.0, math.nan] + [0.0] * 6), "state 1 is nan", "must be finite")


@pytest.mark.parametrize("fmi", FMI)
def test_a_time_that_is_not_finite(me, fmi):
    f = in_continuous_time(me("FlexibleJoint", fmi))
    refused(f, f.set_time(math.inf), "SetTime", "must be finite")


@pytest.mark.parametrize("fmi", FMI)
def test_model_exchange_calls_on_a_co_simulation_instance(fmi):
    f = RawFmu(fmu_path("FlexibleJoint", fmi))
    try:
        assert f.initialize() == OK
        refused(f, f.get_derivatives(8)[0], "Model Exchange call on a co-simulation instance")
    finally:
        f.free()


@pytest.mark.parametrize("fmi", FMI)
def test_do_step_on_a_model_exchange_instance(me, fmi):
    f = me("FlexibleJoint", fmi)
    assert f.initialize() == OK
    refused(f, f.do_step(0.0, 0.012)[0], "doStep", "not allowed in event mode")


@pytest.mark.parametrize("fmi", FMI)
def test_mode_changes_out_of_order(me, fmi):
    f = in_continuous_time(me("FlexibleJoint", fmi))
    refused(f, f.enter_continuous_time_mode(), "EnterContinuousTimeMode",
            "not allowed in continuous-time mode")
    g = in_continuous_time(me("FlexibleJoint", fmi))
    refused(g, g.update_discrete_states()[0], "not allowed in continuous-time mode")
    h = me("FlexibleJoint", fmi)
    assert h.initialize() == OK
    refused(h, h.enter_event_mode(), "EnterEventMode", "not allowed in event mode")
    k = me("FlexibleJoint", fmi)
    refused(k, k.completed_integrator_step()[0], "CompletedIntegratorStep",
            "not allowed in instantiated")


@pytest.mark.parametrize("fmi", FMI)
def test_a_tunable_parameter_in_continuous_time_mode(me, fmi):
    f = in_continuous_time(me("FlexibleJoint", fmi))
    refused(f, f.set_real("rtol", 1e-6), "'rtol'", "event mode only")
    g = me("FlexibleJoint", fmi)
    assert g.initialize() == OK  # event mode: allowed
    assert g.set_real("rtol", 1e-6) == OK


@pytest.mark.parametrize("fmi", FMI)
def test_model_exchange_of_a_co_simulation_only_fmu_is_refused(fmi):
    f = RawFmu(fmu_path("PIDScheduler", fmi), model_exchange=True)
    assert not f.c
    assert f.log and f.log[-1][0] == ERROR and "co-simulation only" in f.log[-1][2]
