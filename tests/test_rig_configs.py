"""The shipped rig_5_1..5 configs (DualLoopController on AVSAPlant model = physical): their
shape as the project promises it, and the goals of position and stiffness control on the
rig with the shipped (identified and tuned) parameters, in both master orders."""
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from orchestration.studies.identify import dual_scenarios as D

CONFIGS = Path(__file__).resolve().parents[1] / "orchestration" / "configs"
POSITION_GOAL = {"gauss-seidel": 1.5, "jacobi": 2.0}


@pytest.mark.parametrize("n", range(1, 6))
def test_config_shape(n):
    cfg = co.load_config(CONFIGS / f"rig_5_{n}.toml")
    paper = co.load_config(CONFIGS / f"paper_5_{n}_gaham.toml")
    assert {"signals", "ctl", "plant"} <= set(cfg.components)
    assert cfg.components["plant"].parameters["model"].value == "physical"
    assert cfg.components["plant"].parameters["input_mode"].value == "drivers"

    def values(comp):
        return {k: (s.value, s.unit) for k, s in comp.parameters.items()}
    assert values(cfg.components["signals"]) == values(paper.components["signals"])
    for v in ("plant.stiffness", "signals.stiffness_ref", "plant.theta", "signals.theta_ref"):
        assert v in cfg.record.variables
    rmse = cfg.metrics.rmse
    assert tuple(rmse["position"][:2]) == ("signals.theta_ref", "plant.theta")
    assert tuple(rmse["stiffness"][:2]) == ("signals.stiffness_ref", "plant.stiffness")
    # the controller reads only what the rig measures
    into_ctl = {c.src_comp + "." + c.src_var for c in cfg.connections if c.dst_comp == "ctl"}
    assert into_ctl == {"signals.theta_ref", "signals.stiffness_ref", "plant.theta_measured",
                        "plant.motor_encoder1", "plant.motor_encoder2"}


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("n", range(1, 6))
def test_goals_on_the_rig(n, order):
    m = D.metrics(D.run(n, order))
    assert m["stiff_rmse"] <= 4.0, m["stiff_rmse"]
    assert m["rmse_deg"] <= POSITION_GOAL[order], m["rmse_deg"]
    assert m["sign_changes_per_s"] <= 3.0, m["sign_changes_per_s"]
    assert all(s["worst_over_tol"] <= 1.0 for s in m["settling"]), m["settling"]


def test_stiffness_steps_at_rest_hold_the_link():
    moved, res = D.rest_steps()
    m = D.metrics(res)
    assert moved <= 1.0
    assert len(m["settling"]) >= 6 and all(s["worst_over_tol"] <= 1.0 for s in m["settling"])
    assert m["sign_changes_per_s"] <= 3.0
