"""The thesis envelope's second trajectory family (Signals `ramped_harmonic`) and
the bound stated on the trajectory (orchestration/studies/reproduce/trajectory_bound.py):
the derivatives Signals gives, the feedforward torque against the plant FMU, and cells
inside the bound in every master order."""
import numpy as np
import pytest

from orchestration.studies.reproduce import trajectory_bound as tb
from orchestration.studies.reproduce.thesis_loop_fmpy import PLANT
from support.fmu_harness import Fmu, fmu_path

DERIVS = ("yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4")


def signals(open_fmu, **traj):
    f = open_fmu(fmu_path("Signals"))
    f.initialize(**traj)
    return f


def test_ramped_harmonic_is_the_sine_plus_its_third_harmonic_with_exact_derivatives(open_fmu):
    A, T, h = 0.8, 3.0, 1e-3
    f = signals(open_fmu, traj_kind="ramped_harmonic", traj_amplitude=A, traj_period=T, traj_ramp=1.0)
    t, rows = [], []
    for k in range(int(2.5 / h) + 1):
        t.append(k * h)
        rows.append([f.value(n) for n in DERIVS])
        assert f.do_step(k * h, h) == 0
    t, y = np.array(t), np.array(rows).T
    w = 2 * np.pi / T
    after = t >= 1.0  # the ramp is 1 once it ended
    assert np.allclose(y[0][after], A * (np.sin(w * t) + np.sin(3 * w * t) / 9)[after], rtol=0, atol=1e-12)
    smooth = (np.abs(t - 1.0) > 5 * h)[1:-1]  # the ramp's 5th derivative jumps where it ends
    for k in range(1, 5):  # each derivative is the slope of the one below (central differences)
        slope = np.gradient(y[k - 1], h)[1:-1]
        gap = np.abs(slope - y[k][1:-1])[smooth]
        assert np.max(gap) <= 2e-4 * np.max(np.abs(y[k])), k


def _open_loop_error(h, stop=0.5):
    sig, pl = Fmu(fmu_path("Signals")), Fmu(fmu_path("FlexibleJoint"))
    try:
        sig.initialize(traj_kind="ramped_harmonic", traj_amplitude=0.8, traj_period=3.0, traj_ramp=1.0)
        pl.initialize(**PLANT)
        err = 0.0
        for k in range(int(round(stop / h))):
            y = [np.array([sig.value(n)]) for n in DERIVS]
            err = max(err, abs(pl.value("q") - y[0][0]))
            assert pl.set("tau", float(tb.feedforward_torque(*y)[0])) == 0
            assert sig.do_step(k * h, h) == 0 and pl.do_step(k * h, h) == 0
        return err
    finally:
        sig.free()
        pl.free()


def test_the_feedforward_torque_drives_the_plant_fmu_along_the_trajectory():
    """u_ff held over each step: the plant leaves yd by the hold's first-order error only,
    so 4 times shorter steps give a 4 times smaller error (a wrong u_ff would not shrink)."""
    coarse, fine = _open_loop_error(1e-3), _open_loop_error(2.5e-4)
    assert fine < 3e-4
    assert 3.0 < coarse / fine < 5.0, (coarse, fine)


@pytest.mark.parametrize("order", tb.ORDERS)
@pytest.mark.parametrize("family,period,amplitude", [("ramped_harmonic", 3.0, 1.2),
                                                     ("ramped_harmonic", 6.0, 0.8),
                                                     ("ramped_sine", 2.0, 0.5)])
def test_cells_inside_the_bound_track_and_fit_in_every_order(family, period, amplitude, order):
    c = tb.evaluate(family, period, amplitude, order)
    assert c["inside"], c
    assert c["fits"], c
    assert c["switched"] == order.startswith("gs_"), c  # it detects the sequential orders only


def test_the_bound_leaves_out_a_trajectory_the_loop_does_not_fit():
    c = tb.evaluate("ramped_harmonic", 2.0, 0.5, "same_instant")  # its harmonic is at 1.5 Hz
    assert not c["inside"] and not c["fits"], c
