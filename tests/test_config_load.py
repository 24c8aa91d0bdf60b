"""Config files: line numbers of keys, include and override, --set values."""

import tomllib

import pytest

import orchestration as co
from support.cosim_helpers import built_fmu, write_config
from orchestration.config.schema import parse_value_text
from orchestration.config.tomllines import key_lines

TEXT = '''\
include = "base.toml"  # a comment
connections = [
  "a.y -> b.u",   # one per line
  { connect = "b.y -> c.u", gain = 2.0 },

  { connect = 'c.y -> d.u' }]
[simulation]
step = 0.012
"stop" = 1.0
[components.sig]
fmu = "x.fmu"
parameters.k = 3
parameters.s = """two
lines"""
[ components . "sig" . start ]
u = { value = 1, unit = "deg" }
[[plot]]
file = "a.png"
[[plot]]
file = "b.png"
variables = [
  "x.y",
  "z.w"]
'''


def test_key_lines_locates_keys_array_items_and_tables():
    tomllib.loads(TEXT)  # the scanner only ever sees valid TOML
    lines = key_lines(TEXT)
    expected = {
        ("include",): 1, ("connections", 0): 3, ("connections", 1): 4, ("connections", 1, "gain"): 4,
        ("connections", 2): 6, ("simulation",): 7, ("simulation", "step"): 8, ("simulation", "stop"): 9,
        ("components", "sig"): 10, ("components", "sig", "fmu"): 11,
        ("components", "sig", "parameters", "k"): 12, ("components", "sig", "parameters", "s"): 13,
        ("components", "sig", "start"): 15, ("components", "sig", "start", "u", "unit"): 16,
        ("plot", 0): 17, ("plot", 0, "file"): 18, ("plot", 1): 19, ("plot", 1, "variables", 1): 23,
    }
    assert {k: lines.get(k) for k in expected} == expected


@pytest.fixture
def scenario(tmp_path):
    """base.toml in a sub-folder (FMU paths relative to it) and a short
    scenario file that includes and overrides it."""
    (tmp_path / "base").mkdir()
    (tmp_path / "fmus").mkdir()
    for name in ("Gain", "Filter"):
        (tmp_path / "fmus" / f"{name}.fmu").write_bytes(built_fmu(name).read_bytes())
    write_config(tmp_path / "base", """
        connections = ["f.y -> g.u", "g.y -> f.u"]
        [simulation]
        step = 0.1
        stop = 1.0
        [components.f]
        fmu = "../fmus/Filter.fmu"
        parameters = { T = 0.5, x0 = 1.0 }
        [components.g]
        fmu = "../fmus/Gain.fmu"
        parameters = { k = -0.5 }
        [record]
        variables = ["f.y", "g.y"]
        """, name="base.toml")
    return write_config(tmp_path, """
        include = "base/base.toml"
        connections = [{ connect = "g.y -> f.u", gain = 2.0 }]
        [simulation]
        stop = 2.0
        algorithm = "jacobi"
        [components.g.parameters]
        k = 0.25
        [record]
        variables = ["f.y"]
        """, name="scenario.toml")


def test_include_then_override_merges_tables_and_replaces_the_rest(scenario, tmp_path):
    cfg = co.load_config(scenario)
    sim = cfg.simulation
    assert (sim.step, sim.stop, sim.algorithm) == (0.1, 2.0, "jacobi")
    assert cfg.components["f"].fmu.resolve() == (tmp_path / "fmus" / "Filter.fmu").resolve()
    assert {k: s.value for k, s in cfg.components["f"].parameters.items()} == {"T": 0.5, "x0": 1.0}
    assert cfg.components["g"].parameters["k"].value == 0.25
    assert cfg.record.variables == ["f.y"]
    # the connection into f.u is replaced, the one into g.u kept
    conns = {c.dst_name: (c.src_name, c.gain) for c in cfg.connections}
    assert conns == {"g.u": ("f.y", 1.0), "f.u": ("g.y", 2.0)}
    # each value remembers the file and line it came from
    assert str(cfg.components["g"].parameters["k"].loc).endswith("scenario.toml:7")
    assert str(cfg.components["f"].parameters["T"].loc).endswith("base.toml:7")
    assert str(sim.locs["step"]).endswith("base.toml:3")
    assert str(sim.locs["stop"]).endswith("scenario.toml:4")


def test_an_included_and_overridden_config_runs(scenario):
    res = co.run(scenario, out=False)
    assert res.names == ["time", "f.y"] and res.time[-1] == pytest.approx(2.0)


def test_later_includes_override_earlier_ones(tmp_path):
    write_config(tmp_path, "[simulation]\nstop = 1.0\nstep = 0.5\n", name="a.toml")
    write_config(tmp_path, "[simulation]\nstop = 3.0\n", name="b.toml")
    path = write_config(tmp_path, """
        include = ["a.toml", "b.toml"]
        [components.g]
        fmu = "{GAIN}"
        """, name="c.toml", GAIN=built_fmu("Gain"))
    cfg = co.load_config(path)
    assert (cfg.simulation.stop, cfg.simulation.step) == (3.0, 0.5)


def test_overrides_from_the_api_and_the_command_line(scenario):
    cfg = co.load_config(scenario)
    cfg.set("g.k", "0.75")
    cfg.set("simulation.stop", "0.5")
    cfg.set("f.u", 0.2)
    assert cfg.simulation.stop == 0.5
    plan = co.check(cfg)
    values = {v.name: x for v, x in plan.components["g"].settings}
    assert values["k"] == 0.75
    assert {v.name: x for v, x in plan.components["f"].settings}["u"] == 0.2
    with pytest.raises(co.CosimError, match="simulation key 'stpo'"):
        cfg.set("simulation.stpo", 1.0)


@pytest.mark.parametrize("text, value", [("2.5", 2.5), ("3", 3), ("true", True), ("square", "square"),
                                         ('"quoted"', "quoted"), ("0 0; 1 1", "0 0; 1 1")])
def test_set_values_are_read_as_toml_when_they_are_toml(text, value):
    assert parse_value_text(text) == value and type(parse_value_text(text)) is type(value)
