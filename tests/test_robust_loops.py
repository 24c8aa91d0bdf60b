"""Fast versions of the robustness goals on the shipped FMUs and table (the full
matrix is in `make reproduce`, section "Robustness"): the paper's loop and the
loops users meet, a Jacobi master and one sample of I/O latency.

Bounds are the goals: GAHAM position RMSE <= 1.5 deg under Gauss-Seidel and
<= 2.0 deg under Jacobi and with one sample of latency, in every scenario
(c_src/models/PIDScheduler/README.md "The static inverse" lists the measured
values; the PID on volts missed 5.4 under Jacobi and 5.5)."""
import pytest

from orchestration.studies.reproduce import robustness as R

GOAL_GS, GOAL_JACOBI = 1.5, 2.0  # deg


def run(n, ctrl, loop, overrides=None):
    import orchestration as co
    return co.run(R.loop_config(R.CONFIGS / f"paper_5_{n}_{ctrl}.toml", loop, overrides), out=False)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_gaham_meets_both_goals_in_every_scenario(n):
    assert R.rmse(run(n, "gaham", "gauss-seidel")) <= GOAL_GS
    assert R.rmse(run(n, "gaham", "jacobi")) <= GOAL_JACOBI
    assert R.rmse(run(n, "gaham", "latency")) <= GOAL_JACOBI


@pytest.mark.parametrize("n", [4, 5])
def test_the_pid_on_volts_misses_under_jacobi_where_the_inverse_meets(n):
    """The paper's PID on volts (its own robust table) with a Jacobi master: 2.66 and 2.97 deg,
    the gap the static inverse closes (its runs are in the test above)."""
    assert R.rmse(run(n, "gaham", "jacobi", {"pid.inverse_statics": False})) > GOAL_JACOBI


def test_gaham_5_1_under_jacobi_has_no_limit_cycle():
    res = run(1, "gaham", "jacobi")  # the table tuned on the exact loop gave 22.7 deg here
    assert R.rmse(res) <= GOAL_JACOBI
    assert R.rmse(run(1, "gaham", "latency")) <= GOAL_JACOBI


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("loop", ["gauss-seidel", "jacobi"])
def test_gaham_clearly_better_than_ls_where_the_paper_says_so(n, loop):
    g, ls = R.rmse(run(n, "gaham", loop)), R.rmse(run(n, "ls", loop))
    assert g < R.CLEARLY * ls, (g, ls)


@pytest.mark.parametrize("S,order,loop", [(40, 1, "gauss-seidel"), (20, 2, "latency"), (5, 2, "jacobi"),
                                          (50, 1, "jacobi"), (10, 1, "latency")])
def test_no_limit_cycle_at_constant_stiffness(S, order, loop):
    """40 N.m/rad with a first-order reference filter limit-cycled at 11.2 deg RMSE with the
    exactly tuned table; 20 N.m/rad with one sample of latency at 0 <-> 58 deg; 10 N.m/rad,
    first order, one sample of latency at +-12 V while GAHAM scheduled on |theta_ref| itself
    (amplitude_tau = 0, see the next test)."""
    ov = {"signals.stiffness_waveform": "constant", "signals.stiffness_offset": float(S),
          "signals.stiffness_amplitude": 0.0, "signals.position_filter_order": order}
    res = run(1, "gaham", loop, ov)
    assert R.late_error(res) < R.HOLD_BOUND


def test_amplitude_envelope_removes_the_zero_crossing_cycle():
    """The case above with A_r = |theta_ref| (amplitude_tau = 0) and the PID on volts: the
    small-amplitude gains act while the reference crosses zero and the loop cycles; the envelope
    (the default) holds. The static inverse holds either way."""
    ov = {"signals.stiffness_waveform": "constant", "signals.stiffness_offset": 10.0,
          "signals.stiffness_amplitude": 0.0, "signals.position_filter_order": 1}
    volts = {**ov, "pid.inverse_statics": False}
    assert R.late_error(run(1, "gaham", "latency", {**volts, "pid.amplitude_tau": 0.0})) > 10.0
    assert R.late_error(run(1, "gaham", "latency", volts)) < R.HOLD_BOUND
    assert R.late_error(run(1, "gaham", "latency", {**ov, "pid.amplitude_tau": 0.0})) < R.HOLD_BOUND
