"""Swap equivalence: the controller FMU in-process and its proxy plus
hil-target, in lockstep, give trajectories identical to the last bit, over
UDP loopback and over a pseudo-terminal pair (termios, COBS)."""
import math
import re
import textwrap

import numpy as np
import pytest

import orchestration as co
from support.fmu_harness import OK
from support.qemu_firmware import proxy_config
from test_hil_support import HIL_FMUS, ROOT, H, build_hil, connect, glueprobe, targets  # noqa: F401

LINKS = ["udp", "pty"]


def inputs(k):
    return 0.3 * math.sin(0.05 * k) + 0.1 * ((k // 17) % 3), k % 5 == 0


def run(f, n=400, k0=2.0):
    f.set("k", k0)
    f.set("x0", 0.125)
    rows = []
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
    for k in range(n):
        u, flag = inputs(k)
        f.set("u", u)
        f.set("flag", flag)
        rows.append([f.value("y"), f.value("x"), f.value("flag_out"), f.value("steps")])
        assert f.do_step(k * H, H) == OK, f.messages()
        rows.append([f.value("y"), f.value("x"), f.value("flag_out"), f.value("steps")])
        if k == n // 2:  # a tunable parameter changed mid-run goes to the target too
            assert f.set("k", -1.5) == OK, f.messages()
    return rows


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("link", LINKS)
def test_glueprobe_swap_is_bit_identical(open_fmu, targets, version, link):
    paths = glueprobe()
    expected = run(open_fmu(paths[f"ref{version}"], instance_name="inproc"))
    target = targets(paths["target"], udp=link == "udp")
    proxy = open_fmu(paths[version], instance_name="proxy")
    connect(proxy, target, deadline=1.0)  # no miss on a loaded host: lockstep is exact
    got = run(proxy)
    assert got == expected  # floats compared exactly
    assert proxy.value("link_ok") is True or proxy.value("link_ok") == 1
    for counter in ("missed_total", "corrupt_total", "stale_total", "resync_total"):
        assert proxy.value(counter) == 0, counter
    assert 0.0 < proxy.value("rtt") < 1.0  # measured, within the deadline (the VMs stall ~20 ms at times)


def config_5_1(tmp_path, link, target):
    """Scenario 5.1 (GAHAM) with the controller swapped by one line: its FMU."""
    params = (f"port = {target.port}" if link == "udp"
              else f'transport = "serial"\ndevice = "{target.device}"')
    # Lockstep is deterministic only while no reply misses its deadline: a loaded
    # host may stall a process for longer than 5 ms, so allow a second here.
    params += "\ndeadline = 1.0"
    text = textwrap.dedent(f"""\
        include = "{ROOT / 'orchestration' / 'configs' / 'paper_5_1_gaham.toml'}"
        [components.pid]
        fmu = "{HIL_FMUS / 'PIDSchedulerProxy.fmu'}"
        [components.pid.parameters]
        """) + params + "\n"
    path = tmp_path / f"hil_5_1_{link}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("link", LINKS)
def test_scenario_5_1_pidscheduler_swap_is_bit_identical(tmp_path, targets, link):
    controller = ROOT / "c_src" / "models" / "PIDScheduler"
    paths = build_hil(controller, out=HIL_FMUS)
    reference = co.run(ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml", out=False)
    target = targets(paths["target"], udp=link == "udp")
    swapped = co.run(config_5_1(tmp_path, link, target), out=False)
    assert swapped.status == reference.status == "completed"
    assert swapped.names == reference.names
    for name in reference.names:
        a, b = np.asarray(reference[name]), np.asarray(swapped[name])
        assert a.shape == b.shape == (3335,), name
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), \
            f"{name}: max difference {np.max(np.abs(a - b))}"
    # the loop really moved: the position follows its square reference
    assert np.ptp(np.asarray(swapped["plant.theta"])) > 0.5


def test_one_target_serves_successive_runs_from_a_fresh_controller(open_fmu, targets):
    paths = glueprobe()
    expected = run(open_fmu(paths["ref2"], instance_name="inproc"), n=50)
    target = targets(paths["target"])
    for i in range(3):  # each proxy's handshake starts a new session: start values again
        proxy = open_fmu(paths[2], instance_name=f"proxy{i}")
        connect(proxy, target, deadline=1.0)
        assert run(proxy, n=50) == expected


NO_MESSAGE = "a warning without its message (a target started with --max-text 0 prints it on its console)"


def cut(text, max_text):
    """The message as hil-target --max-text sends it and the proxy logs it (c_src/hil/README.md),
    for ASCII text: the longest head whose tail ' [+K]' (K the bytes left out) still fits."""
    if len(text) <= max_text:
        return text
    for k in range(max_text, -1, -1):
        tail = f" [+{len(text) - k}]"
        if k + len(tail) <= max_text:
            return text[:k] + tail
    return NO_MESSAGE


@pytest.mark.parametrize("max_text", [40, 0])
def test_a_target_for_a_slow_line_cuts_the_messages_and_nothing_else(tmp_path, targets, max_text):
    """The AdaptiveController in Jacobi order warns from its 15th step on (its torque
    saturates, its error leaves e_max): ~300-character messages, 26 ms at 115200 baud.
    Started with --max-text, the target sends each cut to 40 bytes (or none of it) and prints
    it whole on its stderr; the run's values stay bit for bit the in-process run's."""
    paths = build_hil(ROOT / "c_src" / "models" / "AdaptiveController", out=HIL_FMUS)
    config = ROOT / "orchestration" / "configs" / "thesis_scalar_12ms.toml"
    over = {"simulation.algorithm": "jacobi"}
    reference = co.run(config, out=tmp_path / "ref", stop=0.36, overrides=over)
    target = targets(paths["target"], "--max-text", str(max_text), stderr_path=tmp_path / "err.txt")
    swapped_cfg = proxy_config(tmp_path, config, "controller", "AdaptiveController", "",
                               transport="udp", port=target.port, deadline=1.0)
    swapped = co.run(swapped_cfg, out=tmp_path / "hil", stop=0.36, overrides=over)
    for name in reference.names:
        a, b = np.asarray(reference[name]), np.asarray(swapped[name])
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    said = re.compile(r"^\[controller\] Warning logStatusWarning: (t = .*)$")
    whole = [m.group(1) for m in map(said.match, (tmp_path / "ref" / "log.txt").read_text().splitlines())
             if m]
    assert len(whole) >= 3 and all(len(w) > 150 for w in whole), whole  # steps 15, 18 and 26
    relayed = re.compile(r"^\[controller\] Warning logStatusWarning: hil-target(?: \([^)]*\))?: (.*)$")
    sent = [m.group(1) for m in map(relayed.match, (tmp_path / "hil" / "log.txt").read_text().splitlines())
            if m]
    assert sent == [cut(w, max_text) for w in whole]
    printed = (tmp_path / "err.txt").read_text()
    assert all(f"in its reply: {w}\n" in printed for w in whole)


def test_a_discards_message_is_never_cut(tmp_path, targets):
    """A Discard ends the run, and its message says why: a target started with --max-text 0
    sends it whole (the estimator cannot finish its first step in one substep)."""
    paths = build_hil(ROOT / "c_src" / "models" / "AdaptiveController", out=HIL_FMUS)
    config = ROOT / "orchestration" / "configs" / "thesis_scalar_12ms.toml"
    over = {"simulation.algorithm": "jacobi", "controller.max_substeps": 1}
    with pytest.raises(co.CosimError) as in_process:
        co.run(config, out=False, stop=0.12, overrides=over)
    target = targets(paths["target"], "--max-text", "0")
    swapped = proxy_config(tmp_path, config, "controller", "AdaptiveController", "",
                           transport="udp", port=target.port, deadline=1.0)
    with pytest.raises(co.CosimError) as relayed:
        co.run(swapped, out=False, stop=0.12, overrides=over)
    said = in_process.value.text().split("returned Discard at t = 0 s: ", 1)[1].split(" (the results")[0]
    assert said.startswith("estimator step from t = 0 s to 0.012 s not completed"), said
    assert said in relayed.value.text(), relayed.value.text()
