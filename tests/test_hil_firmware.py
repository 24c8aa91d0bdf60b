"""The HIL target firmware (c_src/hil/firmware) in QEMU's Cortex-M3 machine
mps2-an385, its link UART on a pty that the proxy FMU opens as its serial
port: the closed loops give the in-process results bit for bit (the cores
compute exp, sin, cos and pow with vsa_math.c, not with newlib), the fault
behaviours of the Linux hil-target hold, and the Due build fits the SAM3X8E.
Short slices here; the full runs and the cycle counts are in
tests/bench/bench_firmware.py."""
import os
import select
import struct
import time
import tomllib

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from test_hil_support import (HIL_FMUS, ROOT, build_hil, cobs_decode, cobs_encode, frame,
                              glueprobe_hash, parse)

WHY = qf.missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=f"HIL firmware tests: {WHY}")
CONFIGS = ROOT / "orchestration" / "configs"
MODELS = ROOT / "c_src" / "models"


@pytest.fixture
def qemu(tmp_path):
    started = []

    def _start(controller):
        build_hil(MODELS / controller, out=HIL_FMUS)  # the proxy FMUs
        t = qf.QemuTarget(qf.build(controller), tmp_path / f"qemu-{len(started)}")
        started.append(t)
        return t

    yield _start
    for t in started:
        t.stop()


def test_due_image_fits_the_sam3x8e_and_boots_from_flash():
    for controller in ("PIDScheduler", "AdaptiveController"):
        qf.build(controller)
        elf = qf.FIRMWARE / f"{controller}-due.elf"
        image = (qf.FIRMWARE / f"{controller}-due.bin").read_bytes()
        assert 0 < len(image) <= 512 * 1024
        sp, reset = struct.unpack_from("<II", image)
        assert sp == 0x20070000 + 96 * 1024          # the top of the 96 KB SRAM
        assert 0x80000 <= reset - 1 < 0x80000 + len(image) and reset & 1  # Thumb code in flash
        text = elf.read_bytes()
        assert b"/rom" in text and (controller != "PIDScheduler" or b"gaham_gains.txt" in text)


def run_pair(config, component, controller, target, tmp_path, stop, **overrides):
    ref = co.run(config, out=False, stop=stop, overrides=overrides or None)
    swapped_cfg = qf.proxy_config(tmp_path, config, component, controller, target.device)
    swapped = co.run(swapped_cfg, out=False, stop=stop, overrides=overrides or None)
    assert ref.status == swapped.status == "completed"
    assert swapped.names == ref.names
    return ref, swapped, qf.differences(ref, swapped)


def test_scenario_5_1_pidscheduler_on_the_firmware(qemu, tmp_path):
    target = qemu("PIDScheduler")
    config = CONFIGS / "paper_5_1_gaham.toml"
    # The default gain smoothing (gain_tau = 0.05 s) calls exp(-Ts / gain_tau), where
    # newlib's exp is 1 ulp below glibc's: vsa_exp gives both the same bits, so the
    # run is bit-identical. 6 s: both reference steps and a gain change.
    ref, swapped, diff = run_pair(config, "pid", "PIDScheduler", target, tmp_path, 6.0)
    assert all(n == 0 for n, _ in diff.values()), diff
    assert np.ptp(np.asarray(swapped["plant.theta"])) > 0.5  # the loop moved
    # the same in Jacobi order (every component reads the outputs of the last step),
    # and without gain smoothing (no exp at all)
    ref, swapped, diff = run_pair(config, "pid", "PIDScheduler", target, tmp_path, 3.0,
                                  **{"pid.gain_tau": 0.0, "simulation.algorithm": "jacobi"})
    assert all(n == 0 for n, _ in diff.values()), diff
    stats = target.stats()
    assert stats and stats["steps"] >= 500 and stats["bad_frames"] == 0, target.debug()


def test_thesis_loop_adaptive_controller_on_the_firmware(qemu, tmp_path):
    target = qemu("AdaptiveController")
    # 1.2 s of the 5 s loop (the estimator's integration is slow under QEMU)
    ref, swapped, diff = run_pair(CONFIGS / "thesis_scalar_12ms.toml", "controller",
                                  "AdaptiveController", target, tmp_path, 1.2)
    # sin and cos in the law, pow in the step control of the estimator's integration:
    # all vsa_math, so bit-identical (with newlib's they differed by up to 1.8e-8 in K_hat)
    assert all(n == 0 for n, _ in diff.values()), diff
    assert float(np.max(np.abs(np.asarray(swapped["controller.K_hat"]) - 30.0))) > 1.0  # it adapted


def test_the_due_option_exact_linear_through_the_proxy(qemu, tmp_path):
    """The FMU's default design (polynomial least squares, one_step_ahead, interpolated) with
    the option that fits the Due's 12 ms (AdaptiveController README): the proxy sends the
    parameters in its CONFIG frame, the firmware runs them as the in-process FMU does."""
    target = qemu("AdaptiveController")
    due = {"controller.estimator_integrator": "exact_linear", "controller.estimator_substeps": 2,
           "controller.predict_substeps": 2}
    ref, swapped, diff = run_pair(CONFIGS / "thesis_polynomial_12ms_one_step_ahead.toml",
                                  "controller", "AdaptiveController", target, tmp_path, 1.2, **due)
    # sin, cos and expm1 on this path: vsa_math, so bit-identical
    assert all(n == 0 for n, _ in diff.values()), diff
    assert abs(float(np.asarray(swapped["controller.c2_hat"])[-1])) > 1000.0  # it identified K(phi)
    rk45 = co.run(CONFIGS / "thesis_polynomial_12ms_one_step_ahead.toml", out=False, stop=1.2)
    # against the rk45 default: the option's accuracy cost (README: 0.4 N.m/rad, 0.05 N.m)
    assert float(np.max(np.abs(np.asarray(swapped["controller.K_hat"]) -
                               np.asarray(rk45["controller.K_hat"])))) < 1.0


# ------------------------------------------------------------ faults, frame by frame

def interface(controller):
    """The interface hash of PROTOCOL.md and the CONFIG values (start values of
    the numeric parameters in vr order, then a 0 safe value per output), from
    the controller's model.toml, independently of the C."""
    d = tomllib.loads((MODELS / controller / "model.toml").read_text())
    params, outputs, inputs = [], [], []
    for v in sorted(d["var"], key=lambda v: v["vr"]):
        if v.get("variability") == "constant":
            continue
        if v["causality"] == "parameter" and v["type"] != "String":
            start = v["start"]
            if v["type"] == "Enumeration":
                start = d["enum"][v["enum"]]["items"].index(start) + 1
            params.append(float(start))
        elif v["causality"] == "output":
            outputs.append(0.0)
        elif v["causality"] == "input":
            inputs.append(float(v.get("start", 0.0)))
    return glueprobe_hash(MODELS / controller), params + outputs, inputs


def n_outputs(controller):
    d = tomllib.loads((MODELS / controller / "model.toml").read_text())
    return sum(v["causality"] == "output" for v in d["var"])


def n_strings(controller):
    """How many String parameters the CONFIG text carries (each NUL-terminated)."""
    d = tomllib.loads((MODELS / controller / "model.toml").read_text())
    return sum(v["causality"] == "parameter" and v["type"] == "String" and
               v.get("variability") != "constant" for v in d["var"])


class Wire:
    """Raw COBS frames on the firmware's pty (no proxy running)."""

    def __init__(self, fd):
        self.fd, self.buf = fd, b""

    def send(self, data):
        os.write(self.fd, data)

    def frame(self, raw):
        self.send(cobs_encode(raw) + b"\0")

    def reply(self, timeout=3.0):
        data = self.raw_reply(timeout)
        return None if data is None else parse(data)

    def raw_reply(self, timeout=3.0):
        """The next frame's bytes (COBS decoded), or None."""
        deadline = time.monotonic() + timeout
        while b"\0" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            if select.select([self.fd], [], [], left)[0]:
                self.buf += os.read(self.fd, 4096)
        data, _, self.buf = self.buf.partition(b"\0")
        return cobs_decode(data)


def test_firmware_rejects_bad_frames_and_trips_its_watchdog(qemu):
    target = qemu("PIDScheduler")
    h, config, inputs = interface("PIDScheduler")
    assert target.wait_debug(f"interface {h:016x}"), target.debug()
    w = Wire(target.fd)
    w.frame(frame(1, 1, arg=h ^ 1, text=b"Other"))  # another interface: refused
    r = w.reply()
    assert r["type"] == 2 and r["status"] == 3
    w.frame(frame(1, 2, arg=h, text=b"PIDScheduler"))
    r = w.reply()
    assert r["type"] == 2 and r["status"] == 0 and r["arg"] == h and r["text"] == b"PIDScheduler"
    sid = r["session"]
    r = w.reply(0.0) if w.buf else None
    assert r is None
    strings = b"\0" * n_strings("PIDScheduler")  # all "": gain_table = /rom/gaham_gains_inverse.txt, no map
    w.frame(frame(3, 3, sid, values=config, text=strings))
    r = w.reply()
    assert (r["type"], r["seq"], r["status"]) == (7, 3, 0), r["text"]
    bad = list(config)
    bad[1] = -1.0  # Ts
    r = (w.frame(frame(3, 4, sid, values=bad, text=strings)), w.reply())[1]
    assert r["status"] == 3 and b"'Ts'" in r["text"], r  # the model's own message
    w.frame(frame(4, 5, sid, 0.0, values=inputs))
    r = w.reply()
    assert r["status"] == 0 and r["flags"] & 4 and len(r["values"]) == n_outputs("PIDScheduler") == 10, r
    step = struct.unpack("<Q", struct.pack("<d", 0.012))[0]
    good = frame(6, 6, sid, 0.0, step, values=[0.1, 20.0, 0.0])
    corrupt = bytearray(good)
    corrupt[20] ^= 0x10
    w.frame(bytes(corrupt))                       # CRC: dropped, no reply
    w.send(b"\x55" * 4000 + b"\0")                # longer than any frame: dropped
    w.send(b"\x02\x01\x01\0")                     # too short
    w.frame(good)
    r = w.reply()
    assert (r["type"], r["seq"], r["status"]) == (7, 6, 0) and r["flags"] & 4, r
    assert target.wait_debug(r"(?s)CRC.*length.*short"), target.debug()
    w.frame(good)                                 # the same request: the cached reply
    assert w.reply() == r
    r = (w.frame(frame(6, 7, sid + 1, 0.012, step, values=[0.1, 20.0, 0.0])), w.reply())[1]
    assert r["status"] == 3 and r["flags"] & 1 and b"handshake again" in r["text"]
    # no frame for more than the 100 ms watchdog: safe outputs, then the flag
    # (it may have tripped already while this test waited above: wait for a new trip)
    trips = target.debug().count("watchdog: no frame for")
    deadline = time.monotonic() + 10.0
    while target.debug().count("watchdog: no frame for") == trips:
        assert time.monotonic() < deadline, target.debug()
        time.sleep(0.02)
    w.frame(frame(6, 8, sid, 0.012, step, values=[0.1, 20.0, 0.0]))
    r = w.reply()
    assert r["status"] == 0 and r["flags"] & 2 and r["flags"] & 4, r
    w.frame(frame(6, 9, sid, 0.024, step, values=[0.1, 20.0, 0.0]))
    assert not w.reply()["flags"] & 2  # once per trip


def test_the_libm_functions_the_controllers_call_differ_by_one_ulp_at_most(tmp_path):
    """What the bounds above rest on: newlib's exp, sin, cos and pow (fdlibm)
    against this host's glibc (Python's math) at the arguments the controllers
    use: never more than 1 ulp apart, and exp(-0.24) (PIDScheduler's default
    gain smoothing) is one of the values that differ."""
    import math
    host = {"exp": math.exp, "sin": math.sin, "cos": math.cos, "pow": lambda x: math.pow(x, -0.2)}
    values = qf.libm_probe(tmp_path)
    differ = {f: 0 for f in host}
    count = {f: 0 for f in host}
    for f, x, y in values:
        g = host[f](x)
        count[f] += 1
        if g != y:
            differ[f] += 1
            assert abs(g - y) <= math.ulp(g), (f, x, y, g)
    first_f, first_x, first_y = values[0]
    assert (first_f, first_x) == ("exp", -0.24) and first_y != math.exp(-0.24)
    assert all(count[f] >= 4000 for f in host)
    print("values that differ by 1 ulp:", {f: f"{differ[f]} of {count[f]}" for f in host})


def test_vsa_math_gives_the_host_bits_in_the_firmware(tmp_path):
    """Why the loops above are bit-identical: vsa_math.c built for the Cortex-M3
    (soft-float, newlib) returns, at the same 12,001 arguments, the same bits as
    the host's build, where newlib's own functions differed on hundreds."""
    from support import vsa_math_lib
    host = vsa_math_lib.build(tmp_path)
    fns = {"exp": host.vsa_exp, "sin": host.vsa_sin, "cos": host.vsa_cos, "pow": lambda x: host.vsa_pow(x, -0.2)}
    values = qf.libm_probe(tmp_path, vsa_math=True)
    assert len(values) >= 16000
    differ = [(f, x, y, fns[f](x)) for f, x, y in values if struct.pack("<d", fns[f](x)) != struct.pack("<d", y)]
    assert not differ, f"{len(differ)} of {len(values)} differ, first {differ[0]}"
