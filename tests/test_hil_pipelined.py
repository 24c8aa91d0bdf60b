"""Pipelined HIL exchange (proxy parameter `pipelined`): the command applied over
step k is the target's answer to the measurement of step k-1. Its deterministic
in-process twin is the same loop whose controller -> plant connections carry
`delay = 1` in the master; the two runs are identical to the last bit."""
import textwrap

import numpy as np
import pytest

import orchestration as co
from test_hil_support import HIL_FMUS, ROOT, build_hil, targets  # noqa: F401

LATENCY_CONFIG = ROOT / "orchestration" / "configs" / "paper_5_1_gaham_latency.toml"


def pipelined_config(tmp_path, target, stop):
    text = textwrap.dedent(f"""\
        include = "{ROOT / 'orchestration' / 'configs' / 'paper_5_1_gaham.toml'}"
        [simulation]
        stop = {stop}
        [components.pid]
        fmu = "{HIL_FMUS / 'PIDSchedulerProxy.fmu'}"
        [components.pid.parameters]
        port = {target.port}
        deadline = 1.0
        pipelined = true
        """)
    path = tmp_path / "hil_5_1_pipelined.toml"
    path.write_text(text)
    return path


def test_pipelined_hil_equals_the_delayed_connection_run(tmp_path, targets):
    stop = 10.008  # two position steps and two stiffness steps
    paths = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)
    reference = co.run(LATENCY_CONFIG, out=False, stop=stop)
    plain = co.run(ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml", out=False, stop=stop)
    target = targets(paths["target"], udp=True)
    hil = co.run(pipelined_config(tmp_path, target, stop), out=False)
    assert hil.status == reference.status == "completed"
    for name in ("plant.theta", "plant.stiffness", "signals.theta_ref"):
        a, b = np.asarray(reference[name]), np.asarray(hil[name])
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), f"{name}: max diff {np.max(np.abs(a - b))}"
    # the proxy presents at t_k what the in-process controller computed at t_k-1,
    # i.e. exactly what the delayed connection feeds the plant
    for name in ("V1", "V2"):
        a, b = np.asarray(reference[f"plant.{name}"]), np.asarray(hil[f"pid.{name}"])
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    # and the latency is real: the loop differs from the one without it
    assert not np.array_equal(np.asarray(plain["plant.theta"]), np.asarray(hil["plant.theta"]))


def test_connection_delay_shifts_the_plant_input_by_one_step():
    res = co.run(LATENCY_CONFIG, out=False, stop=2.004)
    v1_pid, v1_plant = np.asarray(res["pid.V1"]), np.asarray(res["plant.V1"])
    assert v1_plant[0] == v1_pid[0]  # starts on the source's value at the start point
    assert np.array_equal(v1_plant[1:], v1_pid[:-1])
    assert np.ptp(v1_pid) > 1.0


def test_connection_delay_must_be_0_or_1(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f'include = "{ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"}"\n'
                   'connections = [{ connect = "pid.V1 -> plant.V1", delay = 2 }]\n')
    with pytest.raises(co.CosimError, match="delay = 2: must be 0 or 1"):
        co.load_config(cfg)
