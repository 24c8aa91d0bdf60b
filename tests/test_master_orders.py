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
