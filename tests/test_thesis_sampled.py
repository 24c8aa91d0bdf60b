"""The sampled-data thesis configuration through the co-simulation master:
thesis_polynomial_12ms_one_step_ahead.toml runs in Jacobi order, gives the same
loop in Gauss-Seidel order, tracks and fits K(phi) within 5 % of 30 + 2200 phi^2."""
from pathlib import Path

import numpy as np

import orchestration as co

CONFIG = Path(__file__).resolve().parent.parent / "orchestration" / "configs" / \
    "thesis_polynomial_12ms_one_step_ahead.toml"


def test_one_step_ahead_config_is_the_same_loop_in_both_orders_and_meets_5_percent():
    cfg = co.load_config(CONFIG)
    assert cfg.simulation.algorithm == "jacobi" and cfg.simulation.step == 0.012
    jac = co.run(CONFIG, out=False)
    gs = co.run(CONFIG, out=False, overrides={"simulation.algorithm": "gauss-seidel"})
    np.testing.assert_allclose(jac["plant.q"], gs["plant.q"], rtol=0, atol=1e-12)
    e = jac["plant.q"] - jac["signals.yd"]
    assert np.max(np.abs(e)) < 1e-3, np.max(np.abs(e))
    c0, c2 = jac["controller.c0_hat"][-1], jac["controller.c2_hat"][-1]
    assert abs(c0 / 30.0 - 1) < 0.05 and abs(c2 / 2200.0 - 1) < 0.05, (c0, c2)
    assert not jac["controller.K_floored"].any()
