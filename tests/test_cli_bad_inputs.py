"""Bad input: each gives one short message naming the file and line (or the
component and variable) and what to do, a non-zero exit, no traceback."""

import re
import zipfile

import pytest

from support.cosim_helpers import built_fmu, cosim, project_fmu, write_config
from orchestration import cli

BASE = """\
connections = ["f.y -> g.u", "g.y -> f.u"]

[simulation]
step = 0.1
stop = 1.0
algorithm = "gauss-seidel"

[components.f]
fmu = "{FILTER}"
parameters = { T = 0.5 }

[components.g]
fmu = "{GAIN}"
parameters = { k = 2.0 }
"""


def paths():
    return {"FILTER": built_fmu("Filter"), "GAIN": built_fmu("Gain"), "GAIN3": built_fmu("Gain", 3),
            "SIGNALS": project_fmu("Signals")}


def config(tmp, old=None, new=None, text=None, name="system.toml"):
    body = text if text is not None else BASE
    if old is not None:
        assert old in body, old
        body = body.replace(old, new, 1)
    return write_config(tmp, body, name=name, **paths())


def edit(old, new, *extra, cmd="check"):
    return lambda tmp: [cmd, config(tmp, old, new), *extra]


def rebuilt_fmu(tmp, change):
    """A copy of the Gain FMU with change(name, data) -> data applied to its files."""
    src, dst = built_fmu("Gain"), tmp / "Gain.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = change(item.filename, zin.read(item.filename))
            if data is not None:
                zout.writestr(item, data)
    return dst


def with_fmu(make, more=""):
    def case(tmp):
        return ["check", config(tmp, 'fmu = "{GAIN}"', f'fmu = "{make(tmp)}"{more}')]
    return case


def model_exchange_only(tmp):
    def change(name, data):
        if name != "modelDescription.xml":
            return data
        xml = data.decode()
        xml = re.sub(r"<CoSimulation([^>]*)>.*?</CoSimulation>", r"<ModelExchange\1/>", xml, flags=re.S)
        return xml.replace("canHandleVariableCommunicationStepSize", "completedIntegratorStepNotNeeded").encode()
    return rebuilt_fmu(tmp, change)


def without_binary(tmp):
    return rebuilt_fmu(tmp, lambda name, data: None if name.startswith("binaries/") else data)


def not_a_zip(tmp):
    path = tmp / "Broken.fmu"
    path.write_text("this is not an FMU")
    return path


def include_cycle(tmp):
    write_config(tmp, 'include = "b.toml"\n', name="a.toml")
    write_config(tmp, 'include = "a.toml"\n', name="b.toml")
    return ["check", tmp / "a.toml"]


def included_error(tmp):
    config(tmp, "stop = 1.0", "stop = 1.0\nsteps = 3", name="base.toml")
    return ["check", write_config(tmp, 'include = "base.toml"\n[simulation]\nstop = 2.0\n', name="s.toml")]


def out_is_a_file(tmp):
    blocker = tmp / "blocker"
    blocker.write_text("x")
    return ["run", config(tmp), "--out", blocker / "sub"]


def algebraic_loop(tmp):
    text = BASE.replace('"f.y -> g.u", "g.y -> f.u"', '"g.y -> h.u", "h.y -> g.u"')
    return ["check", config(tmp, text=text + '\n[components.h]\nfmu = "{GAIN3}"\n')]


SIGNALS_COMP = '[components.g]\nfmu = "{GAIN}"\nparameters = { k = 2.0 }\n\n[components.s]\nfmu = "{SIGNALS}"\n'

# name -> (make argv, expected location, expected message part)
CASES = {
    "toml syntax": (edit("stop = 1.0", "stop = = 1.0"), "system.toml:5", "TOML syntax error"),
    "unknown top-level key": (edit("[simulation]", "colour = 3\n[simulation]"), "system.toml:3",
                              "unknown key 'colour'"),
    "unknown simulation key": (edit("step = 0.1", "stepp = 0.1"), "system.toml:4", "did you mean 'step'"),
    "step of wrong type": (edit("step = 0.1", 'step = "fast"'), "system.toml:4", "'step' must be a number"),
    "step zero": (edit("step = 0.1", "step = 0"), "system.toml:4", "must be > 0"),
    "step negative": (edit("step = 0.1", "step = -0.1"), "system.toml:4", "must be > 0"),
    "step not a divisor of stop": (edit("step = 0.1", "step = 0.3"), "system.toml:4", "does not divide"),
    "stop before start": (edit("stop = 1.0", "stop = 1.0\nstart = 2.0"), "system.toml:5", "is not after start"),
    "unknown algorithm": (edit('"gauss-seidel"', '"runge-kutta"'), "system.toml:6", "unknown algorithm"),
    "realtime not a boolean": (edit("stop = 1.0", 'stop = 1.0\nrealtime = "yes"'), "system.toml:6",
                               "must be true or false"),
    "no simulation table": (edit("[simulation]\nstep = 0.1\nstop = 1.0\nalgorithm = \"gauss-seidel\"\n", ""),
                            "system.toml", "missing [simulation]"),
    "no components": (lambda tmp: ["check", write_config(tmp, "[simulation]\nstop = 1.2\n")], "system.toml",
                      "has no components"),
    "component without fmu": (edit('fmu = "{FILTER}"\n', ""), "system.toml:8", "component 'f' has no 'fmu'"),
    "component name not an identifier": (edit("[components.f]", '[components."my f"]'), "system.toml:8",
                                         "not a plain identifier"),
    "missing FMU file": (edit('"{FILTER}"', '"no/such/Filter.fmu"'), "system.toml:9", "FMU file not found"),
    "FMU not a zip": (with_fmu(not_a_zip), "system.toml:13", "not an FMU (not a zip archive)"),
    "FMU not co-simulation": (with_fmu(model_exchange_only, '\ninterface = "cs"'), "system.toml:12",
                              "has no co-simulation interface (it has model exchange only)"),
    "FMU without binary for this platform": (with_fmu(without_binary), "system.toml:13",
                                             "no binary for this platform"),
    "unknown parameter": (edit("{ T = 0.5 }", "{ Tau = 0.5 }"), "system.toml:10", "has no variable 'Tau'"),
    "parameter of wrong type": (edit("{ T = 0.5 }", '{ T = "slow" }'), "system.toml:10", "needs a number"),
    "parameter below min": (edit("{ T = 0.5 }", "{ T = 0.0 }"), "system.toml:10", "outside its range"),
    "parameter above max": (edit("{ k = 2.0 }", "{ k = 5000.0 }"), "system.toml:14", "[-1000, 1000]"),
    "output set as parameter": (edit("{ T = 0.5 }", "{ y = 1.0 }"), "system.toml:10", "it is an output"),
    "input under parameters": (edit("{ T = 0.5 }", "{ u = 1.0 }"), "system.toml:10", "inputs go under start"),
    "setting of wrong kind": (edit("{ T = 0.5 }", "{ T = [1, 2] }"), "system.toml:10",
                              "must be a number, boolean or string"),
    "unit that does not fit": (edit("{ T = 0.5 }", '{ T = { value = 1, unit = "deg" } }'), "system.toml:10",
                               "unit 'deg' does not fit"),
    "boolean given a number": (edit("{ k = 2.0 }", "{ k = 2.0 }\nstart = { b_in = 1 }"), "system.toml:15",
                               "needs true or false"),
    "unknown enumeration item": (edit(SIGNALS_COMP.split("\n\n")[0], SIGNALS_COMP +
                                      'parameters = { position_waveform = "zigzag" }'),
                                 "system.toml:18", "'zigzag' is not an item"),
    "parameters the FMU refuses together": (
        edit(SIGNALS_COMP.split("\n\n")[0], SIGNALS_COMP + "parameters = { stiffness_min = 30.0, stiffness_max = 20.0 }",
             cmd="run"), "component 's' (Signals.fmu)", "stiffness_min"),
    "connection syntax": (edit('"f.y -> g.u"', '"f.y => g.u"'), "system.toml:1", "cannot read connection"),
    "connection to unknown component": (edit('"f.y -> g.u"', '"x.y -> g.u"'), "system.toml:1",
                                        "unknown component 'x'"),
    "connection to unknown variable": (edit('"f.y -> g.u"', '"f.yy -> g.u"'), "system.toml:1",
                                       "has no variable 'yy'"),
    "output to output": (edit('"f.y -> g.u"', '"f.y -> g.y"'), "system.toml:1", "a connection ends at an input"),
    "input as source": (edit('"f.y -> g.u"', '"g.u -> f.voltage"'), "system.toml:1",
                        "a connection starts at an output"),
    "type mismatch": (edit('"f.y -> g.u"', '"g.n_out -> f.voltage", "f.y -> g.u"'), "system.toml:1", "type mismatch"),
    "unit mismatch": (edit('"g.y -> f.u"', '"g.y -> f.u", "g.y -> f.voltage"'), "system.toml:1",
                      "unit mismatch: g.y is in rad, f.voltage in V"),
    "duplicate connection into one input": (edit('"g.y -> f.u"]', '"g.y -> f.u",\n  "f.y -> f.u"]'),
                                            "system.toml:2", "second connection into input 'f.u'"),
    "gain on an Integer connection": (
        edit('"g.y -> f.u"]', '"g.y -> f.u", { connect = "g.n_out -> g.n_in", gain = 2.0 }]'),
        "system.toml:1", "gain/offset given on an Integer connection"),
    "algebraic loop": (algebraic_loop, "system.toml:1", "algebraic loop: g.y -> h.u -> h.y -> g.u -> g.y"),
    "unknown record variable": (edit("{ k = 2.0 }", '{ k = 2.0 }\n[record]\nvariables = ["f.zz"]'),
                                "system.toml:16", "'f.zz' matches no variable"),
    "record interval not a multiple of step": (edit("{ k = 2.0 }", "{ k = 2.0 }\n[record]\ninterval = 0.15"),
                                               "system.toml:16", "not a whole multiple"),
    "connections inside a table": (lambda tmp: ["check", config(
        tmp, 'connections = ["f.y -> g.u", "g.y -> f.u"]\n', "", text=BASE + 'connections = ["f.y -> g.u"]\n')],
        "system.toml:13", "belongs at the top of the file"),
    "metric of an unrecorded variable": (
        edit("{ k = 2.0 }", '{ k = 2.0 }\n[record]\nvariables = ["f.y"]\n[metrics]\nmax_abs = { gy = "g.y" }'),
        "system.toml:18", "metric 'gy' uses 'g.y', which is not recorded"),
    "plot of an unknown component": (
        edit("{ k = 2.0 }", '{ k = 2.0 }\n[[plot]]\nfile = "p.png"\nvariables = ["x.y"]'),
        "system.toml:15", "[[plot]] uses unknown component 'x'"),
    "missing include": (edit("connections", 'include = "nope.toml"\nconnections'), "system.toml:1",
                        "included file not found"),
    "include cycle": (include_cycle, "a.toml", "include cycle"),
    "error in an included file": (included_error, "base.toml:6", "unknown key 'steps'"),
    "unwritable output folder": (out_is_a_file, "--out", "cannot write results into"),
    "--set without =": (lambda tmp: ["check", config(tmp), "--set", "f.T"], "--set f.T", "expected COMP.VAR=VALUE"),
    "--set unknown component": (lambda tmp: ["check", config(tmp), "--set", "x.T=1"], "--set x.T=1",
                                "no component 'x'"),
    "--set unknown variable": (lambda tmp: ["check", config(tmp), "--set", "f.TT=1"], "--set f.TT=1",
                               "has no variable 'TT'"),
    "--stop before start": (lambda tmp: ["run", config(tmp), "--stop", "-1"], "--stop", "is not after start"),
    "config file missing": (lambda tmp: ["check", tmp / "nope.toml"], "nope.toml", "config file not found"),
    "info on a missing FMU": (lambda tmp: ["info", tmp / "nope.fmu"], "nope.fmu", "FMU file not found"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_gives_a_located_message_and_no_traceback(tmp_path, capsys, name):
    make, where, what = CASES[name]
    argv = [str(a) for a in make(tmp_path)]
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert err.startswith("cosim: error: ") and "\n" not in err and len(err) < 500, err
    assert where in err and what in err, err
    assert err.endswith(")"), f"no advice given: {err}"  # every message ends with what to do
    assert "Traceback" not in err


def test_there_are_at_least_thirty_distinct_bad_inputs():
    assert len(CASES) >= 30


@pytest.mark.parametrize("name", ["unit mismatch", "FMU not co-simulation", "algebraic loop"])
def test_the_installed_command_exits_non_zero_without_traceback(tmp_path, name):
    make, where, what = CASES[name]
    r = cosim(*make(tmp_path))
    assert r.returncode == 2
    assert where in r.stderr and what in r.stderr and "Traceback" not in r.stderr


def test_a_good_config_passes_check(tmp_path, capsys):
    assert cli.main(["check", str(config(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "ok" in out and "step order: f, g" in out
