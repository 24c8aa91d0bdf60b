"""Wire time: the HIL link through a byte-paced serial line (tests/support/
paced_line.py: two pty pairs relayed at the baud rate, 10 bit times a byte, in
real time). The line paces as a UART would, a line too slow for the deadline
is refused at initialization naming the baud rate it needs, a frame cut by the
line is counted and dropped and the next one read, and each algorithm's
exchanges per step are counted on the wire."""
import json
import math
import os
import select
import subprocess
import time

import numpy as np
import pytest

import orchestration as co
from support.paced_line import PacedLine
from test_hil_support import HIL_FMUS, ROOT, build_hil, glueprobe

CONFIGS = ROOT / "orchestration" / "configs"


@pytest.fixture
def line(tmp_path):
    started = []

    def _start(baud, **kw):
        p = PacedLine(baud, tmp_path, **kw)
        started.append(p)
        return p

    yield _start
    for p in started:
        p.stop()


@pytest.fixture
def serial_target():
    procs = []

    def _start(binary, device, *args):
        p = subprocess.Popen([str(binary), "--serial", device, *map(str, args)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        assert p.stdout.readline().startswith("hil-target")
        procs.append(p)
        return p

    yield _start
    for p in procs:
        p.terminate()
        p.wait(timeout=5)


def test_the_line_passes_bytes_no_faster_than_its_baud_rate(line):
    p = line(9600)
    a, b = (os.open(d, os.O_RDWR | os.O_NOCTTY) for d in (p.a, p.b))
    try:
        data = bytes(range(1, 241)) * 4  # 960 bytes: 1.0 s at 9600 8N1
        t0 = time.monotonic()
        os.write(a, data)
        got = b""
        while len(got) < len(data) and time.monotonic() - t0 < 5:
            if select.select([b], [], [], 0.1)[0]:
                got += os.read(b, 4096)
        took = time.monotonic() - t0
    finally:
        os.close(a), os.close(b)
    assert got == data
    assert 0.99 <= took < 1.5, took
    assert p.stop()["a_to_b"]["bytes"] == 960


@pytest.mark.parametrize("protocol", [1, 2])
def test_a_line_too_slow_for_the_deadline_is_refused_at_initialization(open_fmu, line,
                                                                      serial_target, protocol):
    paths = glueprobe()
    p = line(9600)
    serial_target(paths["target"], p.a, "--baud", 9600)
    proxy = open_fmu(paths[2], instance_name="proxy")
    for name, value in (("transport", "serial"), ("device", p.b), ("baud", 9600),
                        ("deadline", 0.005), ("setup_timeout", 2.0), ("protocol", protocol)):
        assert proxy.set(name, value) == 0
    status = proxy.enter_init()
    assert (status if status else proxy.exit_init()) >= 3
    text = "\n".join(proxy.messages())
    assert "is too slow for the step" in text, text
    frames = int(text.split("its frames are ")[1].split(" bytes")[0])
    wire_ms = float(text.split(" bytes, ")[1].split(" ms on the wire")[0])
    if protocol == 1:
        # GlueProbe: 2 inputs and 4 outputs, 56 + 72 bytes with COBS: 133 ms at 9600 baud
        assert frames == 128 and "133.33 ms on the wire at 9600" in text, text
    else:  # the compact frames, measured on the wire: whole values, no base
        assert 30 <= frames < 128, text
    assert abs(wire_ms - frames * 10 / 9.6) < 0.01, text
    needed = int(text.split("it needs at least ")[1].split(" baud")[0])
    assert needed >= frames * 10 / 0.005 and "the standard rate" in text, text


def whole_frame_bytes(n_values, reply):
    """PROTOCOL.md versions 2 to 4: the most a frame of n values can take with every value
    whole (8 bytes) on a base: tag, flags, fields, a 4-byte sequence number, the session, the
    step ahead's status (a reply), the base's number, 4 bits of code a value, the values, the
    CRC; COBS and the delimiter on a serial line."""
    frame = 3 + 4 + 2 + int(reply) + 1 + (n_values + 1) // 2 + 8 * n_values + 4
    return frame + frame // 254 + 2


@pytest.mark.parametrize("baud", [115200, 230400])
def test_a_line_slow_for_the_steps_of_moving_values_is_said_at_initialization(tmp_path, line,
                                                                             serial_target, baud):
    """The thesis loop's first steps from rest move all of its 10 inputs at once, with no
    history to predict them: their frames take up to 136 bytes, 11.8 ms at 115200 baud,
    while the link probes (the values at t0, mostly 0) take 74. At 115200 baud and a 12 ms
    deadline the proxy says so at initialization, with a bound on such a step's bytes that
    holds for the run's 40 first steps and the lowest standard rate that fits it; at 230400
    it fits and nothing is said."""
    from support import qemu_firmware as qf
    name, config, component, record = ADAPTIVE_LOOP
    paths = build_hil(ROOT / "c_src" / "models" / name, out=HIL_FMUS)
    p = line(baud)
    serial_target(paths["target"], p.a, "--baud", baud, "--max-text", 0)
    res = co.run(qf.proxy_config(tmp_path, CONFIGS / config, component, name, p.b, baud=baud,
                                 deadline=0.012), out=tmp_path / "out", stop=0.012)
    assert res.status == "completed"
    said = [m for m in (tmp_path / "out" / "log.txt").read_text().splitlines()
            if "slow for the steps whose values all move at once" in m]
    if baud == 230400:
        assert said == []
        return
    assert len(said) == 1, said  # once, though the glue initializes twice
    text = said[0]
    bound = int(text.split("takes up to ")[1].split(" bytes")[0])
    compute_ms = float(text.split("with the target's ")[1].split(" ms")[0])
    assert f"{bound * 10 / 115.2:.2f} ms on the wire at 115200 baud 8N1" in text, text
    n_inputs, n_read = 10, 8
    assert bound <= whole_frame_bytes(n_inputs, False) + whole_frame_bytes(n_read, True)
    fits = min(r for r in (230400, 460800, 921600) if bound * 10 / r * 1e3 + compute_ms <= 12.0)
    assert text.endswith(f"{fits} baud fits them"), text
    # the bound holds for the steps it speaks of: the first 40, with a deadline that lets
    # no reply miss (a miss sends whole frames with their times, no base)
    (tmp_path / "bytes").mkdir()
    cfg = with_wire_bytes(qf.proxy_config(tmp_path / "bytes", CONFIGS / config, component, name,
                                          p.b, baud=baud, deadline=0.2), component, record)
    per_step = bytes_per_step(co.run(cfg, out=False, stop=40 * 0.012), component)
    assert 130 <= per_step.max() <= bound, (per_step.max(), bound)


def test_a_frame_cut_by_the_line_is_counted_and_dropped(open_fmu, line, serial_target):
    """Every 9th frame from the target loses 3 bytes mid-frame: the proxy counts
    each as corrupt, a cut step reply is a miss (held outputs, Warning), and the
    next frame is read as usual."""
    paths = glueprobe()
    p = line(921600, cut_every=9)
    serial_target(paths["target"], p.a, "--baud", 921600, "--watchdog", 0)
    proxy = open_fmu(paths[2], instance_name="proxy")
    for name, value in (("transport", "serial"), ("device", p.b), ("baud", 921600),
                        ("deadline", 0.2), ("setup_timeout", 5.0)):
        assert proxy.set(name, value) == 0
    assert proxy.enter_init() == 0 and proxy.exit_init() == 0, proxy.messages()
    statuses = [proxy.do_step(k * 0.012, 0.012) for k in range(100)]
    cut = p.stop()["a_to_b"]["cut"]
    assert cut >= 10
    assert proxy.value("corrupt_total") == cut
    missed = proxy.value("missed_total")
    assert 0 < missed <= cut and all(st <= 1 for st in statuses)
    assert sum("no valid reply to STEP" in m for m in proxy.messages()) == missed
    assert proxy.value("steps") > 100 - missed - 1  # the target stepped on the other frames


# ------------------------------------------------------------------ exchanges per step

def v1_wire_bytes(n_values):
    """PROTOCOL.md version 1: 32-byte header, 8 per value, text length, CRC;
    COBS: one code byte per 254 and the delimiter."""
    frame = 32 + 8 * n_values + 2 + 4
    return frame + frame // 254 + 2


def exchanges_per_step(stats, steps):
    """Requests after the setup (up to the last INIT and its 5 probes) per
    step, from the relay's counts; each has its reply."""
    kinds = [k for k, _ in stats["b_to_a"]["sizes"]]
    setup = len(kinds) - kinds[::-1].index(4) + 5
    return (len(kinds) - setup) / steps


def bytes_per_step(result, component):
    """The proxy's own count of each step's bytes on the wire, both directions."""
    total = np.asarray(result[f"{component}.wire_bytes_total"])
    return np.diff(total)


def with_wire_bytes(path, component, record):
    """The config at path, recording `record`, the proxy's wire_bytes_total and its protocol_version."""
    table = f"[components.{component}.parameters]"
    text = path.read_text().replace(table, "[record]\nvariables = " + json.dumps(
        record + [f"{component}.wire_bytes_total", f"{component}.protocol_version"]) + "\n" + table)
    path.write_text(text)
    return path


GOAL_MS = 8.0  # a step's exchanges on the wire at 115200 baud 8N1
# (name, model folder, config, the component its proxy replaces, recorded variables)
PID_LOOP = ("PIDScheduler", "paper_5_1_gaham.toml", "pid",
            ["signals.theta_ref", "signals.theta_ref_raw", "signals.stiffness_ref", "signals.F_dist",
             "pid.u", "pid.V1", "pid.V2", "pid.dV", "pid.P", "pid.I", "pid.D", "pid.N",
             "pid.active_index", "plant.theta", "plant.stiffness"])
PLANT_LOOP = ("AVSAPlant", "rig_5_1.toml", "plant",
              ["signals.theta_ref", "signals.stiffness_ref", "signals.F_dist", "plant.theta",
               "plant.stiffness", "plant.theta_measured", "plant.motor_encoder1",
               "plant.motor_encoder2", "plant.link_torque", "plant.limit_cw", "plant.limit_ccw",
               "plant.u", "plant.dV", "ctl.drive1", "ctl.drive2", "ctl.stiffness_estimate"])
# The thesis loop: 10 inputs and 8 outputs read, 15 of them moving every step. Its goal is
# judged over the wire bench's 5,000 steps: its first 36 steps' frames are its longest.
ADAPTIVE_LOOP = ("AdaptiveController", "thesis_scalar_12ms.toml", "controller",
                 ["signals.yd", "plant.q", "plant.theta", "plant.phi", "plant.K", "plant.tau_e",
                  "controller.tau", "controller.e", "controller.K_hat", "controller.e_aug",
                  "controller.c0_hat", "controller.c1_hat", "controller.c2_hat",
                  "controller.K_floored"])
STEPS = {"AdaptiveController": 5000}  # the others: 250


@pytest.mark.parametrize("loop,protocol,algorithm", [
    (PID_LOOP, 4, "gauss-seidel"), (PID_LOOP, 4, "jacobi"),
    (PID_LOOP, 3, "gauss-seidel"), (PID_LOOP, 3, "jacobi"), (PID_LOOP, 2, "gauss-seidel"),
    (PID_LOOP, 2, "jacobi"), (PID_LOOP, 1, "gauss-seidel"),
    (PLANT_LOOP, 4, "gauss-seidel"), (PLANT_LOOP, 4, "jacobi"),
    (PLANT_LOOP, 3, "gauss-seidel"), (PLANT_LOOP, 3, "jacobi"), (PLANT_LOOP, 2, "gauss-seidel"),
    (ADAPTIVE_LOOP, 4, "gauss-seidel"), (ADAPTIVE_LOOP, 4, "jacobi")],
    ids=["pid-v4-gauss-seidel", "pid-v4-jacobi", "pid-v3-gauss-seidel", "pid-v3-jacobi",
         "pid-v2-gauss-seidel", "pid-v2-jacobi", "pid-v1-gauss-seidel", "plant-v4-gauss-seidel",
         "plant-v4-jacobi", "plant-v3-gauss-seidel", "plant-v3-jacobi", "plant-v2-gauss-seidel",
         "adaptive-v4-gauss-seidel", "adaptive-v4-jacobi"])
def test_exchanges_per_step_on_the_wire(tmp_path, line, serial_target, loop, protocol, algorithm):
    """A loop through a Linux target, lockstep, on a fast paced line: the relay
    counts the frames and bytes of each step. Scenario 5.1 through the
    PIDScheduler target: version 1 makes a STEP and an OUTPUTS exchange a
    Gauss-Seidel step (the new measurement reaches the controller before its
    outputs are read), Jacobi one; version 2 folds the deferred STEP into that
    OUTPUTS exchange: one exchange a step in both, in compact frames, <= 8 ms at
    115200 baud. The rig's 5.1 through the plant's target (AVSAPlantProxy, the
    physical model) in version 2 the same. The thesis loop through the
    AdaptiveController's target in version 4 (its 15 moving values need each
    value's best prediction and its tracking error's relation), over 5,000
    steps. Written to
    results/hil_wire/wire_per_step_*.json for the README."""
    from support import qemu_firmware as qf
    name, config, component, record = loop
    paths = build_hil(ROOT / "c_src" / "models" / name, out=HIL_FMUS)
    p = line(921600)
    serial_target(paths["target"], p.a, "--baud", 921600)
    config = CONFIGS / config
    steps = STEPS.get(name, 250)
    over = {"simulation.algorithm": algorithm}
    ref_cfg = tmp_path / "in_process.toml"
    ref_cfg.write_text(f'include = "{config}"\n[record]\nvariables = {json.dumps(record)}\n')
    ref = co.run(ref_cfg, out=False, stop=steps * 0.012, overrides=over)
    cfg = with_wire_bytes(qf.proxy_config(tmp_path, config, component, name, p.b,
                                          baud=921600, protocol=protocol), component, record)
    swapped = co.run(cfg, out=False, stop=steps * 0.012, overrides=over)
    stats = p.stop()
    assert all(n == 0 for n, _ in qf.differences(ref, swapped).values())
    assert stats["a_to_b"]["frames"] == stats["b_to_a"]["frames"]  # a reply to each
    exchanges = exchanges_per_step(stats, steps)
    per_step = bytes_per_step(swapped, component)
    assert len(per_step) == steps
    ms = per_step * 10 / 115.2
    print(name, protocol, algorithm, exchanges, per_step.mean(), ms.mean(), ms.max())
    if protocol == 1:
        expected = 2 if algorithm == "gauss-seidel" else 1
        assert expected <= exchanges < expected + 0.1
        # its replies carry the outputs the run reads (read_outputs, set by the master): 9 of 10
        read = {v.name: x for v, x in co.check(cfg).components[component].settings}["read_outputs"]
        assert len(read.split(",")) == 9
        assert per_step.min() >= expected * (v1_wire_bytes(3) + v1_wire_bytes(9))
        assert ms.mean() > GOAL_MS
    else:
        assert exchanges < 1.02, exchanges
        assert ms.mean() <= GOAL_MS, ms.mean()
        version = np.asarray(swapped[f"{component}.protocol_version"])
        assert (version[1:] == protocol).all(), version  # the session speaks what was offered
    out = ROOT / "results" / "hil_wire"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"wire_per_step_{name}_v{protocol}_{algorithm}.json").write_text(json.dumps(
        {"loop": name, "algorithm": algorithm, "protocol": protocol, "exchanges_per_step": exchanges,
         "bytes_per_step_mean": per_step.mean(), "bytes_per_step_max": int(per_step.max()),
         "ms_at_115200_mean": ms.mean(), "ms_at_115200_max": ms.max(), "goal_ms": GOAL_MS}))


# ------------------------------------------------------------------ real time at 115200

REALTIME_STEPS = 300  # 3.6 s; the 5,000-step runs are in make bench (bench_hil_wire.py)


def realtime_run(tmp_path, device, algorithm, steps=REALTIME_STEPS):
    """5.1 paced at 12 ms through the line at 115200 baud, deadline one step;
    the in-process run of the same steps."""
    from support import qemu_firmware as qf
    config = CONFIGS / "paper_5_1_gaham.toml"
    over = {"simulation.algorithm": algorithm}
    ref = co.run(config, out=False, stop=steps * 0.012, overrides=over)
    cfg = qf.proxy_config(tmp_path, config, "pid", "PIDScheduler", device, baud=115200,
                          deadline=0.012)
    res = co.run(cfg, out=tmp_path / "out", stop=steps * 0.012,
                 overrides=dict(over, **{"simulation.realtime": True}))
    return ref, res, qf.differences(ref, res)


# Wall-clock goals on a shared host, kept out of make test: make bench runs the same loops for
# 5,000 steps (tests/bench/bench_hil_wire.py); `pytest -m slow tests/test_hil_wire.py` runs these.
@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_linux_target_at_12_ms_and_115200_baud(tmp_path, line, serial_target, algorithm):
    paths = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)
    p = line(115200)
    serial_target(paths["target"], p.a, "--baud", 115200)
    ref, res, diff = realtime_run(tmp_path, p.b, algorithm)
    hil = res.metrics["realtime"]["hil"]["pid"]
    assert hil["missed_replies"] == 0, hil
    assert all(n == 0 for n, _ in diff.values()), diff
    assert hil["wire_bytes_per_step"]["mean"] * 10 / 115.2 <= GOAL_MS, hil


@pytest.mark.slow
def test_the_firmware_in_qemu_at_12_ms_and_115200_baud(tmp_path, line):
    from support import qemu_firmware as qf
    why = qf.missing()
    if why:
        pytest.skip(f"HIL firmware: {why}")
    build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)
    p = line(115200)
    target = qf.QemuTarget(qf.build("PIDScheduler"), tmp_path / "qemu", serial=p.a, icount=False)
    try:
        assert target.wait_debug(r"hil-fw PIDScheduler", timeout=20), target.debug()
        ref, res, diff = realtime_run(tmp_path, p.b, "gauss-seidel")
    finally:
        target.stop()
    hil = res.metrics["realtime"]["hil"]["pid"]
    assert hil["missed_replies"] == 0, hil
    assert all(n == 0 for n, _ in diff.values()), diff
