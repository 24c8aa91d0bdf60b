"""Metadata an importer acts on: the DefaultExperiment, the step capability flags and
the FMI 3 buildDescription. `fmpy simulate` with nothing but each FMU's own defaults
must run to the stop time, and each flag must say what the binary really does."""
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description, simulate_fmu

from support.compat.record import record
from support.fmu_harness import OK, Fmu, all_fmus

FMUS = all_fmus()
# The FMUs that take only whole multiples of their 12 ms sample time.
FIXED_STEP = {"AVSAPlant", "PIDScheduler", "DualLoopController"}


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_fmpy_simulate_with_the_fmus_own_defaults_reaches_the_stop_time(path):
    md = read_model_description(str(path))
    exp = md.defaultExperiment
    assert exp is not None and float(exp.stepSize) == 0.012
    stop = float(exp.stopTime)
    steps = stop / 0.012
    assert abs(steps - round(steps)) < 1e-9 and round(steps) <= 1000, \
        "stop must be a whole number of 12 ms steps, at most 1000 (fmpy doubles the step beyond)"
    result = simulate_fmu(str(path))
    assert result["time"][-1] == pytest.approx(stop, abs=1e-9)
    assert len(result) == round(steps) + 1
    record("fmpy simulate (defaults)", md.modelName, md.fmiVersion, True,
           f"runs to its DefaultExperiment stop {stop:g} s in {round(steps)} steps of 12 ms")


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_step_flags_say_what_the_binary_does(path):
    md = read_model_description(str(path))
    cs = md.coSimulation
    fixed = md.modelName in FIXED_STEP
    assert cs.canHandleVariableCommunicationStepSize is (not fixed)
    if md.fmiVersion.startswith("3"):
        assert (cs.fixedInternalStepSize is not None) is fixed
        if fixed:
            assert float(cs.fixedInternalStepSize) == 0.012
    # A step of 5 ms: refused by the fixed-step FMUs (so they must say false),
    # taken by the others (so they may say true).
    f = Fmu(path)
    try:
        assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
        status = f.do_step(0.0, 0.005)
        assert (status == OK) is (not fixed), f.messages()
        if fixed:
            assert any("whole multiple" in m for m in f.messages()), f.messages()
    finally:
        f.free()


@pytest.mark.parametrize("path", [p for _, p in FMUS if "fmi3" in str(p.parent)],
                         ids=[i for i, p in FMUS if "fmi3" in str(p.parent)])
def test_fmi3_build_description_names_libm(path):
    with zipfile.ZipFile(path) as z:
        bd = ET.fromstring(z.read("sources/buildDescription.xml"))
    libs = [(e.get("name"), e.get("external")) for e in bd.iter("Library")]
    assert libs == [("m", "true")]
