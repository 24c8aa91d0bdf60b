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


def test_a_line_too_slow_for_the_deadline_is_refused_at_initialization(open_fmu, line,
                                                                      serial_target):
    paths = glueprobe()
    p = line(9600)
    serial_target(paths["target"], p.a, "--baud", 9600)
    proxy = open_fmu(paths[2], instance_name="proxy")
    for name, value in (("transport", "serial"), ("device", p.b), ("baud", 9600),
                        ("deadline", 0.005), ("setup_timeout", 2.0)):
        assert proxy.set(name, value) == 0
    status = proxy.enter_init()
    assert (status if status else proxy.exit_init()) >= 3
    text = "\n".join(proxy.messages())
    # GlueProbe: 2 inputs and 4 outputs, 56 + 72 bytes with COBS: 133 ms at 9600 baud
    assert "is too slow for the step" in text and "128 bytes, 133.33 ms on the wire at 9600" in text, text
    needed = int(text.split("it needs at least ")[1].split(" baud")[0])
    assert needed >= 128 * 10 / 0.005 and "the standard rate 460800" in text, text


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


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_exchanges_per_step_on_the_wire(tmp_path, line, serial_target, algorithm):
    """Scenario 5.1 through the PIDScheduler target, lockstep, on a fast paced
    line: the relay counts the frames and bytes. Gauss-Seidel makes a STEP and
    an OUTPUTS exchange a step (the new measurement reaches the controller
    before its outputs are read); Jacobi one. The wire time per step at
    115200 baud follows (written to wire_per_step.json for the README)."""
    from support import qemu_firmware as qf
    controller = ROOT / "c_src" / "models" / "PIDScheduler"
    paths = build_hil(controller, out=HIL_FMUS)
    p = line(921600)
    serial_target(paths["target"], p.a, "--baud", 921600)
    config = CONFIGS / "paper_5_1_gaham.toml"
    steps = 250
    over = {"simulation.algorithm": algorithm}
    ref = co.run(config, out=False, stop=steps * 0.012, overrides=over)
    swapped = co.run(qf.proxy_config(tmp_path, config, "pid", "PIDScheduler", p.b, baud=921600),
                     out=False, stop=steps * 0.012, overrides=over)
    stats = p.stop()
    assert all(n == 0 for n, _ in qf.differences(ref, swapped).values())
    kinds = stats["b_to_a"]["types"]  # requests by type: 1 HELLO, 3 CONFIG, 4 INIT, 5 OUTPUTS, 6 STEP
    assert stats["a_to_b"]["frames"] == stats["b_to_a"]["frames"]  # a reply to each
    assert kinds["6"] == steps, kinds  # (setup frames may be repeated: not counted)
    outputs = kinds["5"] - 5  # less the link probes at initialization
    per_step = (kinds["6"] + outputs) / steps
    print(algorithm, kinds, per_step)
    expected = 2 if algorithm == "gauss-seidel" else 1
    assert outputs >= (expected - 1) * steps and per_step < expected + 0.1, kinds
    exchange = v1_wire_bytes(3) + v1_wire_bytes(10)
    measured = (stats["a_to_b"]["bytes"] + stats["b_to_a"]["bytes"]) / steps
    # the rest is the setup (HELLO, CONFIG with every parameter, INIT, probes), once
    assert 0 <= measured - per_step * exchange < 4000 / steps, (measured, per_step * exchange)
    out = ROOT / "results" / "hil_wire"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"wire_per_step_{algorithm}.json").write_text(json.dumps(
        {"algorithm": algorithm, "protocol": 1, "exchanges_per_step": per_step,
         "bytes_per_step": per_step * exchange, "ms_at_115200": per_step * exchange * 10 / 115.2,
         "goal_ms": 8.0}))
