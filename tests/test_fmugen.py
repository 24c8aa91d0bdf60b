"""The one variable definition: what fmugen.py makes of it, and how it refuses a bad one."""
import subprocess
import sys
import textwrap

import pytest
from fmpy import read_model_description

from support.fmu_harness import REPO, fmu_path

FMUGEN = REPO / "c_src" / "tools" / "fmugen.py"


@pytest.mark.parametrize("version", [2, 3])
def test_model_structure_lists_direct_feedthrough_only(version):
    md = read_model_description(str(fmu_path("GlueProbe", version, test_model=True)))
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == {"y": ["u"], "x": [], "flag_out": ["flag"], "steps": []}
    init = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(init) == {"y", "x", "flag_out", "steps"}
    assert "u" in init["y"] and "u" not in init["x"] and "k" in init["x"]


@pytest.mark.parametrize("version", [2, 3])
def test_units_and_display_units(version):
    md = read_model_description(str(fmu_path("Signals", version)))
    units = {u.name: u for u in md.unitDefinitions}
    deg = next(d for d in units["rad"].displayUnits if d.name == "deg")
    assert deg.factor == pytest.approx(57.29577951308232, rel=1e-15)
    theta = next(v for v in md.modelVariables if v.name == "theta_ref")
    assert theta.unit == "rad" and theta.displayUnit == "deg"


BASE = """
[model]
name = "Bad"
sources = []
"""


ME_STATE = '[[var]]\nname = "x"\nvr = 1\ntype = "Real"\ncausality = "output"\n'
ME_DER = ('[[var]]\nname = "dx"\nvr = 2\ntype = "Real"\ncausality = "local"\n'
          'variability = "continuous"\nderivative = "x"\n')


@pytest.mark.parametrize("body,words", [
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "input"\n', "needs a start value"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Float"\ncausality = "input"\nstart = 0.0\n',
     "type 'Float' not one of"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nunit = "furlong"\n',
     "unit 'furlong' unknown"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\ndepends = ["b"]\n',
     "depends on 'b', which is not an input"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "parameter"\nstart = 5.0\nmax = 1.0\n',
     "start 5.0 outside"),
    ('[[var]]\nname = "a"\nvr = 0\ntype = "Real"\ncausality = "output"\n', "vr must be an integer >= 1"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\n'
     '[[var]]\nname = "b"\nvr = 1\ntype = "Real"\ncausality = "output"\n', "value reference 1 is used twice"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\ncolour = "red"\n',
     "unknown key(s) ['colour']"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nvariability = "constant"\nstart = 1.0\n',
     "a constant must have causality 'local'"),
    (ME_STATE + '[[var]]\nname = "dx"\nvr = 2\ntype = "Real"\ncausality = "local"\n'
     'variability = "continuous"\nderivative = "y"\n', "derivative = 'y' must name a continuous"),
    (ME_STATE + '[[var]]\nname = "dx"\nvr = 2\ntype = "Real"\ncausality = "output"\n'
     'derivative = "x"\n', "a derivative must be a continuous Real local"),
    (ME_STATE + ME_DER, "derivative variables need a [model_exchange] table"),
    ('[model_exchange]\nstates = ["x"]\n' + ME_STATE + ME_DER, "[model_exchange] takes event_indicators"),
    ('[model_exchange]\nevent_indicators = ["x"]\n' + ME_STATE + ME_DER,
     "event indicator 'x' must be a continuous Real local"),
    ('[model_exchange]\nevent_indicators = []\n' + ME_STATE,
     "no variable has a 'derivative' key"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Integer"\ncausality = "output"\nquantum = 0.5\n',
     "only Real inputs and outputs have a 'quantum'"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nquantum = 0.0\n',
     "variable 'a': quantum must be > 0"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nquantum = "pi/ppr"\n',
     "quantum 'pi/ppr' must be a number > 0 or"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nquantum = "2*pi/ppr"\n'
     '[[var]]\nname = "ppr"\nvr = 2\ntype = "Integer"\ncausality = "parameter"\n'
     'variability = "tunable"\nstart = 1024\n',
     "'ppr' must name a fixed Integer or Real parameter"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "input"\nstart = 0.0\n'
     'wire_relation = "a"\n', "only Real outputs have a 'wire_relation'"),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nwire_relation = "q + yd"\n',
     "wire_relation 'q + yd' must be \"<input>\" or \"<input> - <input>\""),
    ('[[var]]\nname = "a"\nvr = 1\ntype = "Real"\ncausality = "output"\nwire_relation = "q - a"\n'
     '[[var]]\nname = "q"\nvr = 2\ntype = "Real"\ncausality = "input"\nstart = 0.0\n',
     "wire_relation 'q - a': 'a' must name a Real input"),
])
def test_bad_definitions_are_refused_with_the_file_and_variable(tmp_path, body, words):
    (tmp_path / "model.toml").write_text(BASE + body)
    r = subprocess.run([sys.executable, str(FMUGEN), str(tmp_path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert str(tmp_path / "model.toml") in r.stderr
    assert words in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
