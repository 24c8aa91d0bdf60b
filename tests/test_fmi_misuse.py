"""Wrong calls, bad values and invalid states: each returns the FMI error status
with a log line, and never crashes. GlueProbe has every kind of variable; the
generic cases run on every FMU the project ships."""
import math

import pytest

from support.fmu_harness import DISCARD, ERROR, OK, Fmu, all_fmus, fmu_path, refused

VERSIONS = [2, 3]


@pytest.fixture(params=VERSIONS, ids=["fmi2", "fmi3"])
def probe(request, open_fmu):
    return open_fmu(fmu_path("GlueProbe", request.param, test_model=True))


def test_do_step_before_initialization(probe):
    refused(probe, probe.do_step(0.0, 0.01), "doStep", "not allowed in instantiated")


def test_get_before_initialization(probe):
    refused(probe, probe.get("y")[0], "not allowed in instantiated")


def test_set_an_output(probe):
    probe.initialize()
    refused(probe, probe.set("y", 1.0), "'y'", "is an output")


def test_set_a_constant(probe):
    refused(probe, probe.set("c", 4.0), "'c'", "is a constant")


def test_constant_keeps_its_value(probe):
    probe.initialize()
    assert probe.value("c") == 3.0


def test_set_the_independent_variable(probe):
    refused(probe, probe.set(0, 1.0, kind="Real"), "independent variable")


@pytest.mark.parametrize("op", ["get", "set"])
def test_unknown_value_reference(probe, op):
    probe.initialize()
    s = probe.get(9999, kind="Real")[0] if op == "get" else probe.set(9999, 1.0, kind="Real")
    refused(probe, s, "unknown value reference 9999")


@pytest.mark.parametrize("name,kind", [("y", "Integer"), ("n", "Real"), ("flag", "Real"),
                                       ("label", "Real"), ("k", "Boolean"), ("mode", "String")])
def test_wrong_type(probe, name, kind):
    probe.initialize()
    refused(probe, probe.get(name, kind=kind)[0], f"'{name}'", "is of type")


def test_enumeration_through_its_own_type_only(probe):
    probe.initialize()
    assert probe.get("mode")[1] == 1
    if probe.version == 3:  # FMI 3 reads enumerations as Int64, never as Int32
        refused(probe, probe.get("mode", kind="Int32")[0], "is of type Enumeration")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_parameter(probe, value):
    refused(probe, probe.set("k", value), "'k'", "must be finite")


def test_non_finite_input(probe):
    probe.initialize()
    refused(probe, probe.set("u", math.nan), "'u'", "must be finite")


@pytest.mark.parametrize("value", [-1, 11])
def test_integer_outside_its_range(probe, value):
    refused(probe, probe.set("n", value), "'n'", "outside its range")


@pytest.mark.parametrize("value", [0, 3])
def test_enumeration_outside_its_items(probe, value):
    refused(probe, probe.set("mode", value), "'mode'", "outside its range")


def test_string_too_long(probe):
    refused(probe, probe.set("label", "x" * 5000), "'label'", "shorter than 1024")


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan])
def test_step_size_not_positive(probe, h):
    probe.initialize()
    refused(probe, probe.do_step(0.0, h), "step size")


def test_communication_point_does_not_match(probe):
    probe.initialize()
    assert probe.do_step(0.0, 0.01) == OK
    refused(probe, probe.do_step(0.5, 0.01), "does not match the FMU's time")


def test_step_past_stop_time(probe):
    probe.initialize(stop=0.015)
    assert probe.do_step(0.0, 0.01) == OK
    refused(probe, probe.do_step(0.01, 0.01), "past the stop time")


@pytest.mark.parametrize("call", ["do_step", "set_input", "exit_init", "enter_init"])
def test_calls_after_terminate(probe, call):
    probe.initialize()
    assert probe.terminate() == OK
    s = {"do_step": lambda: probe.do_step(0.0, 0.01), "set_input": lambda: probe.set("u", 1.0),
         "exit_init": probe.exit_init, "enter_init": probe.enter_init}[call]()
    refused(probe, s, "not allowed in terminated")


def test_fixed_parameter_after_initialization(probe):
    probe.initialize()
    refused(probe, probe.set("n", 2), "'n'", "fixed parameter")


def test_tunable_parameter_refused_by_the_model_keeps_old_value(probe):
    probe.initialize()
    refused(probe, probe.set("k", 5000.0), "'k' = 5000", "<= 1000")
    assert probe.value("k") == 2.0


def test_error_state_allows_only_get_reset_free(probe):
    probe.initialize()
    probe.set("y", 1.0)
    refused(probe, probe.do_step(0.0, 0.01), "not allowed in error")
    assert probe.get("y")[0] == OK
    assert probe.reset() == OK
    probe.initialize()
    assert probe.do_step(0.0, 0.01) == OK


def test_discard_then_roll_back(probe):
    probe.initialize(u=1.0, discard_after=0.025)
    assert probe.do_step(0.0, 0.01) == OK
    s, state = probe.get_state()
    assert s == OK
    assert probe.do_step(0.01, 0.01) == OK
    assert probe.do_step(0.02, 0.01) == DISCARD
    assert "passes discard_after" in probe.messages()[-1]
    if probe.version == 2:  # stepFailed; FMI 3 stays in Step Mode (test_fmi_conformance.py)
        refused(probe, probe.do_step(0.02, 0.01), "not allowed in step failed")
    assert probe.set_state(state) == OK
    assert probe.value("x") == pytest.approx(0.01)
    assert probe.do_step(0.01, 0.005) == OK


def test_wrong_token_is_refused(tmp_path):
    import shutil
    from support.fmu_harness import copy_fmu_dir
    for version in VERSIONS:
        d = copy_fmu_dir(fmu_path("GlueProbe", version, test_model=True))
        md = f"{d}/modelDescription.xml"
        text = open(md).read()
        attr = "guid" if version == 2 else "instantiationToken"
        start = text.index(f'{attr}="') + len(attr) + 2
        text = text[:start] + "{00000000-0000-0000-0000-000000000000}" + text[start + 38:]
        open(md, "w").write(text)
        with pytest.raises(Exception, match="instantiate"):
            Fmu(fmu_path("GlueProbe", version, test_model=True), unzip_dir=d)
        shutil.rmtree(d)


def test_unknown_log_category(probe):
    s, _ = probe.call("setDebugLogging", True, ["logNothing"])
    refused(probe, s, "unknown log category 'logNothing'")


# ---- the same misuse on every FMU the project ships ---------------------------

SHIPPED = all_fmus()


def first(f, pred):
    return next(v for v in f.md.modelVariables if pred(v))


@pytest.mark.parametrize("path", [p for _, p in SHIPPED], ids=[i for i, _ in SHIPPED])
def test_generic_misuse_on_every_fmu(open_fmu, path):
    f = open_fmu(path)
    out = first(f, lambda v: v.causality == "output" and v.type in ("Real", "Float64"))
    par = first(f, lambda v: v.causality == "parameter" and v.type in ("Real", "Float64"))
    refused(f, f.do_step(0.0, 0.012), "not allowed in instantiated")
    assert f.reset() == OK
    refused(f, f.set(par.name, math.nan), "must be finite")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
    refused(f, f.set(out.name, 1.0), "is an output")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK
    refused(f, f.get(987654, kind="Real")[0], "unknown value reference")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK
    refused(f, f.get(out.name, kind="Boolean")[0], "is of type Real")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK
    refused(f, f.do_step(0.0, -0.012), "step size")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK
    refused(f, f.do_step(1.0, 0.012), "does not match")
    assert f.reset() == OK
    assert f.enter_init() == OK and f.exit_init() == OK
    assert f.terminate() == OK
    refused(f, f.do_step(0.0, 0.012), "not allowed in terminated")
