"""AVSAPlantProxy: the plant behind the HIL link and a controller FMU in the master,
the paper's own arrangement. On hil-target-AVSAPlant (Linux, the plant's model code)
and on the rig firmware in QEMU's mps2-an385 (c_src/hil/rig: AVSAPlant's interface
over the rig's board layer, there a simulated rig that runs the physical model as the
hardware, its sensors quantised as the real ones) the closed loops give the in-process
run bit for bit. The load cell's reading is the in-process torque through a 12-bit ADC
(computed here with numpy); the limit switches gate the motors in both input modes
(the simulated hardware leaves the cut to the firmware); the watchdog cuts them."""
import re
import struct

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from test_hil_support import HIL_FMUS, ROOT, build_hil, targets  # noqa: F401

CONFIGS = ROOT / "orchestration" / "configs"
PLANT = ROOT / "c_src" / "models" / "AVSAPlant"
LIMIT = 0.525  # rad: just above theta0 = 30 deg, so that the square's overshoot presses a switch
RIG_RECORD = ["signals.theta_ref", "signals.stiffness_ref", "signals.F_dist", "plant.theta", "plant.stiffness", "plant.theta_measured",
              "plant.motor_encoder1", "plant.motor_encoder2", "plant.limit_cw", "plant.limit_ccw",
              "plant.at_limit", "plant.current1", "plant.current2", "plant.tendon_force1",
              "plant.substeps", "plant.u", "plant.dV", "ctl.drive1", "ctl.drive2",
              "ctl.stiffness_estimate", "ctl.status"]
PID_RECORD = ["signals.theta_ref", "signals.theta_ref_raw", "signals.stiffness_ref", "signals.F_dist",
              "pid.u", "pid.V1", "pid.V2", "pid.dV", "pid.P", "pid.I", "pid.D", "pid.N",
              "pid.active_index",
              "plant.theta", "plant.stiffness", "plant.theta_measured", "plant.limit_cw",
              "plant.limit_ccw", "plant.at_limit", "plant.current1", "plant.current2", "plant.u",
              "plant.dV", "plant.substeps"]
LOAD_LSB = 2.0 / 2048  # N.m per ADC count: +-2 N.m on 12 bits (c_src/hil/rig/README.md)


def with_record(tmp_path, config, variables, name, plant_fmu=None, **link):
    """config with these recorded variables (plus the load cell) and, given plant_fmu,
    the plant swapped for it with the link parameters."""
    text = f'include = "{config}"\n[record]\nvariables = {variables + ["plant.link_torque"]!r}\n'
    text = text.replace("'", '"')
    if plant_fmu:
        text += f'[components.plant]\nfmu = "{plant_fmu}"\n[components.plant.parameters]\n'
        text += "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in link.items())
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def assert_identical(ref, swapped, skip=()):
    assert ref.status == swapped.status == "completed"
    assert swapped.names == ref.names
    diff = {k: v for k, v in qf.differences(ref, swapped).items() if v[0] and k not in skip}
    assert not diff, diff


def test_the_plant_on_the_linux_target_is_bit_identical(tmp_path, targets):  # noqa: F811
    paths = build_hil(PLANT, out=HIL_FMUS)
    target = targets(paths["target"], udp=True)
    config = CONFIGS / "rig_5_1.toml"
    ref = co.run(with_record(tmp_path, config, RIG_RECORD, "ref"), out=False, stop=1.2)
    for fmi in (2, 3):
        swapped = co.run(with_record(tmp_path, config, RIG_RECORD, f"hil{fmi}", paths[fmi],
                                     port=target.port, deadline=1.0), out=False, stop=1.2)
        assert_identical(ref, swapped)
        assert np.ptp(np.asarray(swapped["plant.stiffness"])) > 2.0  # it moved to its reference


WHY = qf.missing()
firmware = pytest.mark.skipif(WHY is not None, reason=f"rig firmware tests: {WHY}")


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """The rig firmware in QEMU, shared by the tests here (a new proxy session gets in once
    the last one has been silent for the watchdog's 100 ms). No -icount: faster; the
    instruction counts are the bench's."""
    build_hil(PLANT, out=HIL_FMUS)
    t = qf.QemuTarget(qf.build("AVSAPlant"), tmp_path_factory.mktemp("qemu-rig"), icount=False)
    yield t
    t.stop()


def run_on_rig(tmp_path, rig, config, record, stop, overrides):
    ref = co.run(with_record(tmp_path, config, record, "ref"), out=False, stop=stop,
                 overrides=overrides)
    swapped = co.run(with_record(tmp_path, config, record, "rig", HIL_FMUS / "AVSAPlantProxy.fmu",
                                 transport="serial", device=rig.device, deadline=5.0,
                                 setup_timeout=10.0), out=False, stop=stop, overrides=overrides)
    assert_identical(ref, swapped, skip=("plant.link_torque",))
    # the load cell: the in-process torque through the 12-bit ADC, count 2048 at zero
    torque = np.asarray(ref["plant.link_torque"])
    adc = np.clip(np.floor(torque / LOAD_LSB), -2048, 2047) * LOAD_LSB
    read = np.asarray(swapped["plant.link_torque"])
    assert np.array_equal(read.view(np.uint64), adc.view(np.uint64))
    assert np.max(np.abs(read - torque)) <= LOAD_LSB and np.ptp(read) > 20 * LOAD_LSB
    return ref, swapped


@firmware
def test_dual_loop_controller_against_the_rig_firmware_drivers_mode(tmp_path, rig):
    ref, swapped = run_on_rig(tmp_path, rig, CONFIGS / "rig_5_1.toml", RIG_RECORD, 5.004,
                              {"plant.theta_limit": LIMIT})
    # the CW switch was pressed and cut the motors that drive further CW
    assert np.sum(np.asarray(swapped["plant.limit_cw"])) > 50
    stats = rig.stats()
    assert stats and stats["steps"] >= 400 and stats["bad_frames"] == 0, rig.debug()
    # the simulated rig kept the time of its readings on the grid of its own clock (rig_clock.c;
    # how many were late depends on the host's load: QEMU emulates the rig's physics in wall time)
    timing = re.findall(r"hil-rig timing drives=(\d+) late=(\d+)", rig.debug())
    assert timing and int(timing[-1][0]) >= 400 and int(timing[-1][1]) <= int(timing[-1][0])
    # Gauss-Seidel with the DualLoopController: a STEP a step, nothing else in a period, so the
    # reading waits h less the STEP's wire and QEMU's guard
    others, margin = last_period(rig)
    assert others == 0 and margin > 0, (others, margin)
    # the proxy is silent now: the watchdog puts both motors at 0 V
    assert rig.wait_debug(r"hil-rig: watchdog: both motors at 0 V", timeout=5.0), rig.debug()


@firmware
def test_pid_scheduler_against_the_rig_firmware_voltages_mode(tmp_path, rig):
    ref, swapped = run_on_rig(tmp_path, rig, CONFIGS / "paper_5_1_gaham.toml", PID_RECORD, 7.008,
                              {"plant.model": "physical", "plant.theta_limit": LIMIT})
    assert np.sum(np.asarray(swapped["plant.limit_cw"])) > 10
    assert np.sum(np.asarray(swapped["plant.limit_ccw"])) > 3
    # Gauss-Seidel with the PIDScheduler: the master reads the stiffness (it depends on V1, V2)
    # after setting them, an OUTPUTS exchange after the STEP reply in each step while the
    # voltages move; the rig takes it off its wait too: its wire and QEMU's 2.5 ms
    others, margin = last_period(rig)
    assert others == 1 and margin < 0, (others, margin)


def last_period(rig):
    """(other exchanges, the wait's margin in us) of the rig firmware's last timing report
    (rig_sim.c), the margin checked against c_src/hil/rig/README.md's formula: h less the
    wire time of the bytes it counts at 115200 8N1, QEMU's guard of 5 ms and 2.5 ms for
    each other exchange."""
    found = re.findall(r"hil-rig timing .* guard_us=(\d+) baud=(\d+) others=(\d+) "
                       r"wire_bytes=(\d+) margin_us=(-?\d+)", rig.debug())
    assert found, rig.debug()
    guard, baud, others, wire, margin = map(int, found[-1])
    assert (guard, baud) == (5000, 115200)
    assert abs(margin - (12000 - wire * 10 / baud * 1e6 - 5000 - 2500 * others)) <= 1, found[-1]
    return others, margin


@firmware
def test_the_rig_image_fits_the_due_and_boots_from_flash():
    qf.build("AVSAPlant")
    image = (qf.FIRMWARE / "AVSAPlant-due.bin").read_bytes()
    assert 0 < len(image) <= 512 * 1024
    sp, reset = struct.unpack_from("<II", image)
    assert sp == 0x20070000 + 96 * 1024  # the top of the 96 KB SRAM
    assert 0x80000 <= reset - 1 < 0x80000 + len(image) and reset & 1  # Thumb code in flash
    # the Due's rig layer is linked in (its refusal of other encoders), not the simulation
    elf = (qf.FIRMWARE / "AVSAPlant-due.elf").read_bytes()
    assert b"4x of 256 lines" in elf and b"avsa_rig_step" not in elf


@firmware
def test_the_rig_firmware_refuses_the_identified_models(open_fmu, rig):
    proxy = open_fmu(HIL_FMUS / "AVSAPlantProxy.fmu", instance_name="plant")
    for name, value in (("transport", "serial"), ("device", rig.device), ("deadline", 5.0),
                        ("setup_timeout", 10.0)):  # model left at its default, hammerstein
        assert proxy.set(name, value) == 0
    status = proxy.enter_init()
    assert (status if status else proxy.exit_init()) >= 3
    text = "\n".join(proxy.messages())
    assert "this is the rig's firmware, the physical rig itself; set model = physical" in text, text
