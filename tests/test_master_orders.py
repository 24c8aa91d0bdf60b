"""The shipped thesis loops in every legal master order, coupled by a plain
fmpy loop (orchestration/studies/reproduce/thesis_loop_fmpy.py): the
FMI-consistent point, Jacobi, and sequential Gauss-Seidel with the controller
first and with the plant first. Goal: |e| < 0.01 rad after 1 s and the
(phi, K_hat) fit within 5 % of the true 30 + 2200 phi^2."""
import numpy as np
import pytest

import orchestration as co
from orchestration.studies.reproduce.thesis_loop_fmpy import run_loop
from orchestration.studies.stiffness_fit import THESIS_TRUE, fit_stiffness
from support.fmu_harness import REPO
from support.orders import in_order

CONFIGS = REPO / "orchestration" / "configs"
DETECTED = "sequential Gauss-Seidel master"
SEQUENTIAL = ("gs_controller_first", "gs_plant_first")
CASES = [  # the one-step-ahead design holds in Jacobi order too; the held laws need the same instant
    ("thesis_polynomial_12ms_one_step_ahead", ("same_instant", "jacobi") + SEQUENTIAL),
    ("thesis_polynomial_12ms", ("same_instant",) + SEQUENTIAL),
]


def controller_parameters(name):
    cfg = co.load_config(CONFIGS / f"{name}.toml")
    return cfg.simulation.step, {k: s.value for k, s in cfg.components["controller"].parameters.items()}


@pytest.mark.parametrize("name,order", [(n, o) for n, orders in CASES for o in orders])
def test_the_shipped_thesis_loops_track_and_fit_in_every_legal_order(name, order):
    step, params = controller_parameters(name)
    r = run_loop(1.2, 4.0, params, step=step, stop=5.004, ramp=2.0, order=order)
    assert r.status == "ok", r.status
    late = r.t >= 1.0
    assert np.max(np.abs(r["e"][late])) < 0.01
    fit = fit_stiffness(r["phi"], r["K_hat"], t=r.t, t_min=1.0, terms=(0, 2))
    for got, true in ((fit.coeffs[0], THESIS_TRUE[0]), (fit.coeffs[2], THESIS_TRUE[2])):
        assert abs(got - true) <= 0.05 * true, (fit.coeffs, order)
    switched = [m for m in r.messages if DETECTED in m[2]]
    predicting = params.get("sampling") == "one_step_ahead"
    assert len(switched) == (1 if predicting and order in SEQUENTIAL else 0), switched


# ---- the master's sequential algorithm ---------------------------------------------

@pytest.mark.parametrize("order,harness", [(["controller", "plant", "signals"], "gs_controller_first"),
                                           (["signals", "plant", "controller"], "gs_plant_first")])
def test_the_sequential_algorithm_is_the_plain_fmpy_loop_bit_for_bit(order, harness):
    name = "thesis_polynomial_12ms_one_step_ahead"
    cfg = co.load_config(CONFIGS / f"{name}.toml")
    res = co.run(in_order(cfg, "sequential", order), out=False)
    step, params = controller_parameters(name)
    r = run_loop(1.2, 4.0, params, step=step, stop=5.004, ramp=2.0, order=harness)
    assert np.array_equal(res["plant.q"], r["q"]) and np.array_equal(res["plant.phi"], r["phi"])
    # each component's outputs are read right after its own step: the controller's, computed
    # from the inputs it stepped on, are those of the point before when it steps first
    e, shift = res["controller.e"], 1 if order[0] == "controller" else 0
    assert np.array_equal(e[shift:], r["e"][:len(e) - shift])


def test_check_prints_the_sequential_turns():
    from support.cosim_helpers import cosim
    r = cosim("check", CONFIGS / "thesis_loop.toml")
    assert r.returncode == 0, r.stderr
    assert ('with algorithm = "sequential" it would be: each in turn: -; doStep signals; get signals['
            in r.stdout), r.stdout


PAPER_GOAL_DEG = 1.5  # the scenarios' RMSE goal for Gauss-Seidel (Jacobi: 2.0)


@pytest.mark.parametrize("scenario", ["5_1", "5_2", "5_3", "5_4", "5_5"])
@pytest.mark.parametrize("order", [["pid", "plant", "signals"], ["signals", "plant", "pid"]],
                         ids=["controller_first", "plant_first"])
def test_gaham_meets_the_scenario_goal_in_both_sequential_orders(scenario, order):
    from orchestration.studies.reproduce.paper import metrics
    cfg = co.load_config(CONFIGS / f"paper_{scenario}_gaham.toml")
    assert metrics(co.run(in_order(cfg, "sequential", order), out=False))["rmse_deg"] < PAPER_GOAL_DEG
