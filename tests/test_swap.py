"""--swap COMP=FMU and a config's [swap]: the identity swap repeats the plain run bit for
bit; a different controller keeps the loop's connections and drops, with one warning,
exactly what the scenario gave the old controller and the new one lacks."""
import numpy as np
import pytest

import orchestration as co
from orchestration.errors import CosimError
from support.cosim_helpers import ROOT, cosim, write_config
from support.own_fmu import built_template_folder

SCENARIO = "@configs/paper_5_1_gaham.toml"


def test_the_identity_swap_repeats_the_plain_run_bit_for_bit():
    plain = co.run(SCENARIO, out=False)
    cfg = co.load_config(SCENARIO)
    swap = cfg.swap("pid", ROOT / "fmus" / "PIDScheduler.fmu", where="--swap pid=fmus/PIDScheduler.fmu")
    assert swap.warning() is None
    swapped = co.run(cfg, out=False)
    assert swapped.names == plain.names and len(plain.names) == 16 and len(plain.time) == 3334 + 1
    for name in plain.names:
        assert np.array_equal(swapped[name], plain[name]), name
    assert swapped.metrics["rmse"] == plain.metrics["rmse"]


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    return built_template_folder(tmp_path_factory)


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
    checked = cosim("check", SCENARIO, "--swap", f"pid={own / 'fmus' / 'MyPD.fmu'}", cwd=own)
    warnings = [line for line in checked.stderr.splitlines() if line.strip()]
    assert checked.returncode == 0 and len(warnings) == 1 and warnings[0].startswith("cosim: warning: component 'pid'")
    assert all(name in warnings[0] for _, name in DROPPED)


def _swapping_config(folder, name, pid_parameter):
    """Scenario 5.1 with the template in pid's place, and one pid parameter of its own."""
    return write_config(folder, f"""
        include = "@configs/paper_5_1_gaham.toml"
        [swap]
        pid = "fmus/MyPD.fmu"
        [components.pid.parameters]
        {pid_parameter}
        """, name=name)


def test_a_config_swaps_over_its_include_and_keeps_its_own_values(own):
    path = _swapping_config(own, "mine.toml", 'Kp = { value = -1.0, unit = "V/deg" }')
    cfg = co.load_config(path)
    assert [(kind, name) for kind, name, _ in cfg.swaps[0].dropped] == DROPPED
    settings = {v.name: x for v, x in co.check(cfg).components["pid"].settings}
    assert settings["Kp"] == pytest.approx(-1.0 * 180 / 3.141592653589793)
    assert co.run(cfg, out=False, stop=0.12).status == "completed"


def test_a_value_the_swapping_file_gives_is_not_dropped_but_refused_with_its_line(own):
    path = _swapping_config(own, "typo.toml", 'scheduling = "switching"')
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
