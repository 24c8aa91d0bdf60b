"""Every HIL proxy in every legal master order (tests/support/orders.py: Gauss-Seidel,
Jacobi, sequential with the controller first and with the plant first, and Gauss-Seidel
and Jacobi with one sample of latency on the commands), in lockstep: the swapped loop
gives the in-process run in the same order bit for bit (a missed reply would not). The
proxies' step ahead, undo and late-reply paths depend on when the master calls doStep
and on which inputs it set before, and that differs between these orders.
On the Linux targets over UDP: both controllers, the DualLoopController, and the plant
proxy against the physical rig and against the identified Hammerstein model; on QEMU's
Cortex-M3 over its UART: the PIDScheduler firmware, and the rig firmware against the
DualLoopController and against the PIDScheduler (the paper's own arrangement)."""
import math

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from support.fmu_harness import OK
from support.orders import ORDER_IDS, ORDERS, in_order, loop_in_order
from test_hil_late_bases import RequestLog
from test_hil_support import H, HIL_FMUS, ROOT, build_hil, glueprobe, targets  # noqa: F401

CONFIGS = ROOT / "orchestration" / "configs"
MODELS = ROOT / "c_src" / "models"
STOP = 1.8  # s: 150 steps, past the start, where each loop's values all move at once
# 5.1 starts at rest on its reference: past its first edge (5 s), 450 steps
STOPS = {"paper_5_1_gaham.toml": 5.4, "rig_5_1_gaham.toml": 5.4}
# (what runs on the target, the loop, the component it takes the place of)
LINUX = [("PIDScheduler", "paper_5_1_gaham.toml", "pid"),
         ("AdaptiveController", "thesis_scalar_12ms.toml", "controller"),
         ("DualLoopController", "rig_5_1.toml", "ctl"),
         ("AVSAPlant", "rig_5_1.toml", "plant"),          # the physical rig
         ("AVSAPlant", "paper_5_1_gaham.toml", "plant")]  # the identified Hammerstein model
FIRMWARE = [("PIDScheduler", "paper_5_1_gaham.toml", "pid"),
            ("AVSAPlant", "rig_5_1.toml", "plant"),         # the DualLoopController's drives
            ("AVSAPlant", "rig_5_1_gaham.toml", "plant")]   # the PIDScheduler's voltages
WHY = qf.missing()


def judge_swap(tmp_path, name, config, component, order, device=None, **link):
    base, algorithm, turn = loop_in_order(tmp_path, CONFIGS / config, order)
    stop = STOPS.get(config, STOP)
    ref = co.run(in_order(base, algorithm, turn), out=False, stop=stop)
    swap = qf.proxy_config(tmp_path, base, component, name, device, **link)
    res = co.run(in_order(swap, algorithm, turn), out=False, stop=stop)
    assert ref.status == res.status == "completed"
    assert res.names == ref.names
    diff = {k: v for k, v in qf.differences(ref, res).items() if v[0]}
    assert not diff, diff
    moved = [k for k in ref.names if np.ptp(np.asarray(ref[k], float)) > 0]
    assert len(moved) >= 3, moved  # the loop ran, not a still start
    return res


@pytest.mark.parametrize("order", ORDERS, ids=ORDER_IDS)
@pytest.mark.parametrize("name,config,component", LINUX, ids=[f"{n} {c}" for n, c, _ in LINUX])
def test_each_proxy_on_its_linux_target_in_every_order(tmp_path, targets, name, config,  # noqa: F811
                                                        component, order):
    paths = build_hil(MODELS / name, out=HIL_FMUS)
    target = targets(paths["target"], udp=True)
    # a second per reply: lockstep is exact only while no reply misses (the host stalls)
    judge_swap(tmp_path, name, config, component, order, transport="udp", port=target.port,
               deadline=1.0)


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    """One QEMU M3 per firmware, shared by the orders (a new proxy session gets in once
    the last has been silent for the watchdog's 100 ms)."""
    started = {}

    def _get(name):
        if name not in started:
            build_hil(MODELS / name, out=HIL_FMUS)
            started[name] = qf.QemuTarget(qf.build(name), tmp_path_factory.mktemp(f"qemu-{name}"),
                                          icount=False)
        return started[name]

    yield _get
    for t in started.values():
        t.stop()


@pytest.mark.skipif(WHY is not None, reason=f"HIL firmware tests: {WHY}")
@pytest.mark.parametrize("order", ORDERS, ids=ORDER_IDS)
@pytest.mark.parametrize("name,config,component", FIRMWARE, ids=[f"{n} {c}" for n, c, _ in FIRMWARE])
def test_each_firmware_in_qemu_in_every_order(tmp_path, firmware, name, config, component, order):
    target = firmware(name)
    judge_swap(tmp_path, name, config, component, order, target.device, deadline=5.0,
               setup_timeout=10.0)
    stats = target.stats()
    assert stats and stats["bad_frames"] == 0, target.debug()


def test_inputs_set_again_after_the_read_are_the_ones_stepped_on(open_fmu, targets):  # noqa: F811
    """An importer that reads the outputs and then sets an input again before its doStep
    (an algebraic loop's iteration, a correction). The OUTPUTS exchange of the read had the
    target make the step ahead on the inputs of the read: the doStep takes it when the
    inputs were set again to the same bits, and has it undone, stepping on the new inputs,
    when one changed by one ulp. Against the in-process FMU, bit for bit, and counted on
    the wire (a UDP relay that logs the requests)."""
    relay = RequestLog(targets(glueprobe()["target"]).port)
    relay.start()
    try:
        proxy = open_fmu(glueprobe()[2], instance_name="proxy")
        for name, value in (("port", relay.port), ("deadline", 1.0), ("protocol", 4)):
            assert proxy.set(name, value) == OK, proxy.messages()
        ref = open_fmu(glueprobe()["ref2"], instance_name="ref")
        for f in (proxy, ref):
            f.set("k", 1.5)
            assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
        for k in range(60):
            u = 0.4 * math.sin(0.03 * k) + 0.05
            for f in (proxy, ref):
                f.set("u", u)
                f.set("flag", k % 3 == 0)
            assert proxy.value("y") == ref.value("y"), f"read {k + 1}"
            again = math.nextafter(u, 1.0) if k % 2 else u
            for f in (proxy, ref):
                f.set("u", again)
                assert f.do_step(k * H, H) == OK, f.messages()
            assert (proxy.value("x"), proxy.value("y")) == (ref.value("x"), ref.value("y")), \
                f"step {k + 1}"
        missed = proxy.value("missed_total")
    finally:
        relay.stop = True
        relay.join()
    steps = [kind for kind, _ in relay.requests].count(6)
    # the first doStep has no step ahead to take (no step size yet); then each odd one
    assert (steps, missed) == (1 + 30, 0), (steps, missed)
