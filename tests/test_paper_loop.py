"""Closed loop of scenario 5.1 with GAHAM: Signals -> PIDScheduler -> AVSAPlant.

Bound (documented in c_src/models/PIDScheduler/README.md): from 3 s after each
reference step to the next step, |theta_ref - theta| < 1 deg; where the link
and the reference are on the same side (eq. 4 branch agrees), the plant's
stiffness equals the reference to 1e-6 N.m/rad."""
import math

import numpy as np
import pytest

import orchestration as co
from support.fmu_harness import OK, Fmu, fmu_path

DEG = 180.0 / math.pi
H = 0.012
CONFIG = "orchestration/configs/paper_5_1_gaham.toml"
SS_BOUND_DEG = 1.0


def check_loop(t, ref, theta, S_ref, S):
    for j in range(int(t[-1] // 5.0)):
        win = (t >= 5.0 * j + 3.0) & (t < 5.0 * (j + 1))
        err = np.abs(ref[win] - theta[win]) * DEG
        assert err.max() < SS_BOUND_DEG, f"plateau {j}: max |e| = {err.max():.3g} deg"
    same_side = np.sign(ref) == np.sign(theta)
    assert same_side.mean() > 0.8
    np.testing.assert_allclose(S[same_side], S_ref[same_side], atol=1e-6)


def sampled_loop(stop=40.008):
    """The loop as the paper's HIL runs it: at each 12 ms sample the plant's
    theta (no feedthrough) goes to the controller, its (V1, V2) to the plant,
    then all three step. Driven directly through the FMUs."""
    sig, pid, pl = (Fmu(fmu_path(n), instance_name=n) for n in ("Signals", "PIDScheduler", "AVSAPlant"))
    try:
        sig.initialize(position_amplitude=30.0 / DEG, stiffness_offset=25.0, stiffness_amplitude=15.0,
                       stiffness_delay=2.5)
        pl.set("theta0", 30.0 / DEG)
        for f in (pid, pl):
            assert f.enter_init() == OK

        def propagate():
            for name in ("theta_ref", "stiffness_ref"):
                pid.set(name, sig.value(name))
            pid.set("theta", pl.value("theta"))
            pl.set("V1", pid.value("V1"))
            pl.set("V2", pid.value("V2"))

        propagate()
        assert pid.exit_init() == OK and pl.exit_init() == OK
        n = int(round(stop / H))
        rows = np.empty((n, 4))
        for k in range(n):
            propagate()
            rows[k] = (sig.value("theta_ref"), pl.value("theta"), sig.value("stiffness_ref"),
                       pl.value("stiffness"))
            for f in (sig, pid, pl):
                assert f.do_step(k * H, H) == OK, f.messages()
        return np.arange(n) * H, rows.T
    finally:
        for f in (sig, pid, pl):
            f.free()


# With the PID on volts (inverse_statics = false) the robust table left up to 1.2 deg here, 0.5 s
# after the stiffness step to 40 N.m/rad, where the holding voltage jumps by ~15 V; the static
# inverse (the default) holds a static output instead and meets the bound.
def test_scenario_5_1_gaham_sampled_loop():
    t, (ref, theta, S_ref, S) = sampled_loop()
    check_loop(t, ref, theta, S_ref, S)


def test_scenario_5_1_gaham_in_the_master():
    res = co.run(CONFIG, out=False)
    check_loop(res.time, res["signals.theta_ref"], res["plant.theta"], res["signals.stiffness_ref"],
               res["plant.stiffness"])
