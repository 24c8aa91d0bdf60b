"""--swap COMP=FMU and a config's [swap]: the identity swap repeats the plain run bit for
bit; a different controller keeps the loop's connections and drops, with one warning,
exactly what the scenario gave the old controller and the new one lacks."""
import pytest

import orchestration as co
from orchestration.errors import CosimError
from support.cosim_helpers import cosim, write_config
from support.own_fmu import build_template

SCENARIO = "@configs/paper_5_1_gaham.toml"


def test_the_identity_swap_repeats_the_plain_run_bit_for_bit(tmp_path):
    plain = cosim("run", SCENARIO, "--out", tmp_path / "plain", "--no-progress")
    swapped = cosim("run", SCENARIO, "--swap", "pid=fmus/PIDScheduler.fmu", "--out", tmp_path / "swapped",
                    "--no-progress")
    assert plain.returncode == 0 and swapped.returncode == 0, plain.stderr + swapped.stderr
    assert "warning" not in swapped.stderr
    a, b = ((tmp_path / d / "results.csv").read_bytes() for d in ("plain", "swapped"))
    assert a == b and a.count(b"\n") == 3334 + 3  # header, units, t = 0 .. 40.008 s


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    folder = tmp_path_factory.mktemp("own")
    _, built = build_template(folder)
    assert built.returncode == 0, built.stderr
    return folder


DROPPED = [("parameters", "pid.scheduling"), ("record", "pid.P"), ("record", "pid.I"), ("record", "pid.D"),
           ("record", "pid.N"), ("record", "pid.active_index"), ("plot", "gains.png")]


def test_swapping_the_controller_drops_what_it_lacks_and_says_so_once(own):
    cfg = co.load_config(SCENARIO)
    swap = cfg.swap("pid", own / "fmus" / "MyPD.fmu", where="--swap pid=MyPD.fmu")
    assert [(kind, name) for kind, name, _ in swap.dropped] == DROPPED
    assert [str(loc).rsplit("/", 1)[1] for *_, loc in swap.dropped][:2] == ["paper_5_1_gaham.toml:22",
                                                                           "paper_loop.toml:40"]
    plan = co.check(cfg)
    def links(p):
        return [(c.src_comp, c.src_var, c.dst_comp, c.dst_var) for c in p.connections]

    assert links(plan) == links(co.check(SCENARIO)) and len(links(plan)) == 6
    recorded = {f"{n}.{v.name}" for n, v in plan.record}
    assert {"pid.u", "pid.V1", "pid.dV"} <= recorded and "pid.P" not in recorded
    assert [p.file for p in cfg.plots] == ["position.png", "stiffness.png", "voltages.png"]
    ran = cosim("run", SCENARIO, "--swap", f"pid={own / 'fmus' / 'MyPD.fmu'}", "--out", own / "run", "--stop", "2.004",
                "--no-progress", cwd=own)
    warnings = [line for line in ran.stderr.splitlines() if line.strip()]
    assert ran.returncode == 0 and len(warnings) == 1 and warnings[0].startswith("cosim: warning: component 'pid'")
    assert all(name in warnings[0] for _, name in DROPPED)


def test_a_config_swaps_over_its_include_and_keeps_its_own_values(own):
    path = write_config(own, """
        include = "@configs/paper_5_1_gaham.toml"
        [swap]
        pid = "fmus/MyPD.fmu"
        [components.pid.parameters]
        Kp = { value = -1.0, unit = "V/deg" }
        """, name="mine.toml")
    cfg = co.load_config(path)
    assert [(kind, name) for kind, name, _ in cfg.swaps[0].dropped] == DROPPED
    settings = {v.name: x for v, x in co.check(cfg).components["pid"].settings}
    assert settings["Kp"] == pytest.approx(-1.0 * 180 / 3.141592653589793)
    assert co.run(cfg, out=False, stop=0.12).status == "completed"


def test_a_value_the_swapping_file_gives_is_not_dropped_but_refused_with_its_line(own):
    path = write_config(own, """
        include = "@configs/paper_5_1_gaham.toml"
        [swap]
        pid = "fmus/MyPD.fmu"
        [components.pid.parameters]
        scheduling = "switching"
        """, name="typo.toml")
    with pytest.raises(CosimError) as e:
        co.check(path)
    assert str(e.value.where) == f"{path}:5" and "scheduling" in e.value.what


@pytest.mark.parametrize("swap, what", [("ctl=fmus/PIDScheduler.fmu", "no component 'ctl' to swap"),
                                        ("pid=fmus/Nothing.fmu", "FMU file not found"),
                                        ("pid", "expected COMP=FMU")])
def test_a_bad_swap_is_one_line_naming_the_option(swap, what):
    done = cosim("check", SCENARIO, "--swap", swap)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"cosim: error: --swap {swap}: ") and what in done.stderr
