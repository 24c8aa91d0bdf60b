"""FMI 2.0 / 3.0 call sequences an importing tool makes, through ctypes, on
every shipped FMU in both versions: going on after a Discard (FMI 3), Event
Mode refused at instantiation, the FMI 2 status queries, the logging switches,
a Discard logged as a Discard, messages without printf escaping in FMI 3, the
resource URI's scheme in any case, and stepFinished (FMI 2)."""
import shutil
from pathlib import Path

import pytest

from support.fmi_ctypes import (FMI2_DO_STEP_STATUS, FMI2_LAST_SUCCESSFUL_TIME,
                                FMI2_PENDING_STATUS, FMI2_TERMINATED, RawFmu)
from support.fmu_harness import DISCARD, ERROR, OK, REPO, all_fmus

SHIPPED = all_fmus()
FMI2 = [(i, p) for i, p in SHIPPED if i.endswith("fmi2")]
FMI3 = [(i, p) for i, p in SHIPPED if i.endswith("fmi3")]


def each(fmus):
    return pytest.mark.parametrize("path", [p for _, p in fmus], ids=[i for i, _ in fmus])


@pytest.fixture
def raw():
    made = []

    def make(path, **kw):
        f = RawFmu(path, **kw)
        made.append(f)
        return f

    yield make
    for f in made:
        f.free()


# ---- 1 and 5: a step that cannot be completed -----------------------------------

# How each FMU that can return Discard is made to: (before initialization, after the first
# step), each a list of (setter, name, value). The substep limit is tunable in all three.
PROVOKE = {
    "FlexibleJoint": ([], [("int", "max_substeps", 1), ("real", "tau", 5.0)]),
    "AdaptiveController": ([], [("int", "max_substeps", 1), ("real", "yd", 0.5)]),
    "AVSAPlant": ([("item", "model", "physical")],
                  [("int", "max_substeps", 1), ("real", "V1", 10.0)]),
}
CAN_DISCARD = [(i, p) for i, p in SHIPPED if p.stem in PROVOKE]


def apply(f, settings):
    for kind, name, value in settings:
        if kind == "real":
            s = f.set_real(name, value)
        else:
            s = f.set_int(name, f.item(name, value) if kind == "item" else value)
        assert s == OK, f.log


def test_every_fmu_that_can_discard_is_provoked():
    models = {d.name for d in (REPO / "c_src" / "models").iterdir()
              if "FMU_DISCARD" in (d / "model.c").read_text()}
    assert models == set(PROVOKE), "add the FMU to PROVOKE: its model_step can return Discard"


def discarded(raw, path):
    """An instance whose second step was just discarded at t = h."""
    f = raw(path)
    before, after = PROVOKE[path.stem]
    apply(f, before)
    assert f.initialize() == OK, f.log
    assert f.do_step(0.0, f.step)[0] == OK, f.log
    apply(f, after)
    s, last = f.do_step(f.step, f.step)
    assert s == DISCARD, f.log[-3:]
    return f


@each([x for x in CAN_DISCARD if x[0].endswith("fmi3")])
def test_fmi3_goes_on_after_a_discard(raw, path):
    """FMI 3.0, fmi3DoStep: after Discard the FMU stays in Step Mode at
    lastSuccessfulTime; the importer may change inputs and step again."""
    f = discarded(raw, path)
    h = f.step
    status, category, message = f.log[-1]
    assert (status, category) == (DISCARD, "logStatusDiscard"), f.log[-1]
    assert "not completed" in message
    s, last = f.do_step(h, h / 4)  # a shorter retry: may discard again, never an error
    assert s in (OK, DISCARD) and last == h, f.log[-1]
    _, post = PROVOKE[path.stem]
    name = next(n for kind, n, _ in post if kind == "real")
    assert f.set_real(name, 0.0) == OK, f.log[-1]
    default = int(f.vars["max_substeps"].start)
    assert f.set_int("max_substeps", default) == OK, f.log[-1]
    s, last = f.do_step(h, h)
    assert s == OK and last == pytest.approx(2 * h, abs=0), f.log[-1]
    assert f.get_real("time")[0] == OK


@each([x for x in CAN_DISCARD if x[0].endswith("fmi2")])
def test_fmi2_discard_enters_step_failed(raw, path):
    """FMI 2.0, 4.2.3: after fmi2Discard the slave is in stepFailed: the status
    queries answer, outputs can be read, another doStep is refused."""
    f = discarded(raw, path)
    h = f.step
    assert f.log[-1][:2] == (DISCARD, "logStatusDiscard"), f.log[-1]
    assert f.status_query("Status", FMI2_DO_STEP_STATUS) == (OK, DISCARD)
    assert f.status_query("RealStatus", FMI2_LAST_SUCCESSFUL_TIME) == (OK, h)
    assert f.status_query("BooleanStatus", FMI2_TERMINATED) == (OK, 0)
    out = next(v.name for v in f.md.modelVariables if v.causality == "output" and v.type == "Real")
    assert f.get_real(out)[0] == OK, f.log[-1]
    assert f.do_step(h, h)[0] == ERROR and "step failed" in f.log[-1][2]


# ---- 2: Event Mode ----------------------------------------------------------------

@each(FMI3)
def test_event_mode_used_is_refused_at_instantiation(raw, path):
    f = raw(path, event_mode_used=True)
    assert not f.c, "hasEventMode is false: eventModeUsed = true must be refused"
    assert f.log and f.log[-1][0] == ERROR and "eventModeUsed" in f.log[-1][2]
    assert not f.md.coSimulation.hasEventMode
    g = raw(path, event_mode_used=False)
    assert g.c and g.initialize() == OK, g.log


# ---- 3: FMI 2 status queries ---------------------------------------------------------

@each(FMI2)
def test_fmi2_status_queries_answer_or_discard_and_the_instance_lives_on(raw, path):
    f = raw(path)
    assert f.initialize() == OK, f.log
    h = f.step
    assert f.do_step(0.0, h)[0] == OK, f.log
    for fn, kind in (("StringStatus", FMI2_PENDING_STATUS), ("IntegerStatus", FMI2_PENDING_STATUS),
                     ("IntegerStatus", FMI2_DO_STEP_STATUS), ("Status", FMI2_PENDING_STATUS),
                     ("RealStatus", FMI2_TERMINATED), ("BooleanStatus", FMI2_DO_STEP_STATUS)):
        n = len(f.log)
        assert f.status_query(fn, kind)[0] == DISCARD, (fn, kind, f.log[-1:])
        assert f.log[n:] and f.log[-1][0] == DISCARD, "a Discard comes with its reason"
    assert f.status_query("Status", FMI2_DO_STEP_STATUS) == (OK, OK)
    assert f.status_query("RealStatus", FMI2_LAST_SUCCESSFUL_TIME) == (OK, h)
    assert f.status_query("BooleanStatus", FMI2_TERMINATED) == (OK, 0)
    assert f.do_step(h, h)[0] == OK, f.log[-1]


# ---- 4: the logging switches -----------------------------------------------------------

def bad_set(f):
    """A set that must be refused, with an error message when errors are logged."""
    n = len(f.log)
    assert f.set_real(99999, 1.0) == ERROR
    return f.log[n:]


def events(f):
    return [m for m in f.log if m[1] == "logEvents"]


@each(SHIPPED)
def test_errors_are_logged_from_instantiation_on_until_switched_off(raw, path):
    f = raw(path, logging_on=False)
    assert [m[:2] for m in bad_set(f)] == [(ERROR, "logStatusError")]
    g = raw(path, logging_on=False)
    assert g.set_debug_logging(False) == OK
    assert bad_set(g) == [], "logging was switched off: no message may reach the importer"


@each(SHIPPED)
def test_set_debug_logging_changes_only_the_categories_it_names(raw, path):
    f = raw(path, logging_on=False)
    assert f.set_debug_logging(True, ["logEvents"]) == OK
    assert f.set_debug_logging(True, ["logStatusWarning"]) == OK
    assert f.initialize() == OK
    assert any("initialized at t" in m[2] for m in events(f)), "the events were lost"
    g = raw(path, logging_on=False)
    assert g.set_debug_logging(True, ["logEvents"]) == OK
    assert g.set_debug_logging(False, ["logStatusError"]) == OK
    assert g.initialize() == OK and events(g)
    assert bad_set(g) == []


@each(SHIPPED)
def test_log_all_off_switches_everything_off(raw, path):
    f = raw(path, logging_on=True)
    assert f.set_debug_logging(False, ["logAll"]) == OK
    n = len(f.log)
    assert f.initialize() == OK
    assert f.log[n:] == []
    assert bad_set(f) == []
    assert f.reset() == OK  # back to what instantiation asked: everything on
    assert f.initialize() == OK and events(f)


# ---- 6 and 7: the resource location in messages and as a URI ----------------------------

def resources_copy(f, tmp_path):
    """The FMU's resources in a folder whose name has a space and a '%'."""
    dst = tmp_path / "res 50%"
    src = Path(f.dir) / "resources"
    if src.is_dir():
        shutil.copytree(src, dst)
    else:
        dst.mkdir()
    return dst


@each(SHIPPED)
def test_messages_are_printf_formats_in_fmi2_and_plain_text_in_fmi3(raw, path, tmp_path):
    probe = raw(path)
    folder = resources_copy(probe, tmp_path)
    where = folder.as_uri() + "/" if probe.version == 2 else f"{folder}/"
    f = raw(path, resources=where, logging_on=True)
    first = events(f)[0][2]
    if f.version == 2:  # the logger's message is a printf format: '%' is written '%%'
        assert f"res 50%%'" in first, first
    else:
        assert f"at '{folder}'" in first and "%%" not in first, first
    assert f.initialize() == OK, f.log[-1:]


@each(FMI2)
@pytest.mark.parametrize("scheme", ["FILE://", "File://localhost", "file:"])
def test_the_resource_uri_scheme_is_case_insensitive(raw, path, tmp_path, scheme):
    probe = raw(path)
    folder = resources_copy(probe, tmp_path)
    uri = scheme + folder.as_uri()[len("file://"):] + "/"
    f = raw(path, resources=uri, logging_on=True)
    assert f.c, f.log
    first = events(f)[0][2].replace("%%", "%")
    assert f"resources at '{folder}'" in first, first
    assert f.initialize() == OK, f.log[-1:]  # PIDScheduler reads its gain table from there


# ---- 8: stepFinished --------------------------------------------------------------------

@each(FMI2)
def test_step_finished_is_called_after_each_completed_step(raw, path):
    """Decision: FMI 2.0 (4.2.1) says a provided stepFinished is called after a
    completed step. Steps are synchronous, so it is called before fmi2DoStep
    returns, with the status it returns; a refused step is not completed."""
    f = raw(path, step_finished=True)
    assert f.initialize() == OK
    h = f.step
    assert [f.do_step(k * h, h)[0] for k in range(3)] == [OK] * 3
    assert f.steps_finished == [OK] * 3
    assert f.do_step(10.0, h)[0] == ERROR  # not the FMU's time
    assert f.steps_finished == [OK] * 3
    g = raw(path, step_finished=False)  # without one (a null pointer) nothing is called
    assert g.initialize() == OK and g.do_step(0.0, h)[0] == OK


# ---- timing metadata ----------------------------------------------------------------------

HELD = {"AdaptiveController": {"tau", "tau_demand"},
        "PIDScheduler": {"V1", "V2", "u", "dV", "P", "I", "D", "N", "w"},
        "DualLoopController": {"drive1", "drive2", "stiffness_estimate", "theta_error"}}


@each(SHIPPED)
def test_sampled_and_held_outputs_are_discrete_and_the_description_says_what_outputs_mean(raw, path):
    f = raw(path)
    held = HELD.get(path.stem, set())
    for v in f.md.modelVariables:
        if v.causality == "output" and v.type in ("Real", "Float64"):
            assert (v.variability == "discrete") == (v.name in held), (v.name, v.variability)
    assert "communication point" in f.md.description, f.md.description


@each([x for x in SHIPPED if x[1].stem in ("AVSAPlant", "PIDScheduler", "DualLoopController")])
def test_fixed_step_fmus_say_which_step_to_use(raw, path):
    f = raw(path)
    assert not f.md.coSimulation.canHandleVariableCommunicationStepSize
    assert "output_interval=0.012" in f.md.description
    assert f.initialize() == OK
    assert f.do_step(0.0, 0.01)[0] == ERROR
    assert "whole multiple" in f.log[-1][2] and "output_interval=0.012" in f.log[-1][2], f.log[-1]
