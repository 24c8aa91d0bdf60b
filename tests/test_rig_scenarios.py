"""The rig scenarios with the controller reading the encoder: the loop is closed through
plant.theta_measured, whose value is the exact angle floored to 2 pi / 1024 steps."""
import math

import numpy as np

import orchestration as co
from orchestration.studies.identify import scenarios


def test_encoder_loop_feeds_the_quantized_angle_back():
    cfg = scenarios.encoder_loop(2, "ls")
    fb = [c for c in cfg.connections if c.dst_comp == "pid" and c.dst_var == "theta"]
    assert [(c.src_comp, c.src_var) for c in fb] == [("plant", "theta_measured")]
    assert len(cfg.connections) == len(co.load_config(scenarios.CONFIGS / "paper_5_2_ls.toml").connections)
    cfg.record.variables = list(cfg.record.variables) + ["pid.theta", "plant.theta_measured"]
    cfg.record.variable_locs = list(cfg.record.variable_locs) + cfg.record.variable_locs[:1] * 2
    r = co.run(cfg, out=False, stop=3.0, overrides={"plant.model": "physical"})
    q = 2 * math.pi / 1024
    # the controller got the encoder's reading: whole counts, below the exact angle by < 1 count
    np.testing.assert_allclose(r["pid.theta"], r["plant.theta_measured"], rtol=0, atol=1e-12)
    counts = r["pid.theta"] / q
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    lag = r["plant.theta"] - r["pid.theta"]
    assert np.all(lag >= -1e-12) and np.all(lag < q + 1e-12) and np.ptp(r["plant.theta"]) > 0.1


def test_goal_lines_mark_each_goal():
    from orchestration.studies.identify.rig import goal_lines

    ident = {"min_improvement_percent": 85.9, "stiffness": {"max_rel_error": 0.02}}
    tuning = {"runs": {"robust": {"margins": {"worst_dm_s": 0.024, "worst_gm_db": 6.0, "misses": []}}}}
    summary = {f"5.{n} {a}": {"rmse_ratio_rig_to_models": 1.2, "plateau_max_err_deg": [0.1, 0.2]}
               for n in range(1, 6) for a in ("gauss-seidel", "jacobi")}
    summary["5.5 jacobi"]["rmse_ratio_rig_to_models"] = 2.61
    summary["5.4 gauss-seidel"]["plateau_max_err_deg"] = [0.1, 0.7]
    lines = goal_lines(ident, tuning, summary, {"total_s": 124.0})
    table = [l for l in lines if l.startswith("| ") and not l.startswith("| goal")]
    assert len(table) == 8 and all(l.count("|") == 4 for l in table)
    bad = [l for l in table if l.endswith("| NOT met |")]
    assert len(bad) == 2
    assert "jacobi" in bad[1] and "2.61" in bad[1] and "gauss-seidel" in bad[0] and "0.7" in bad[0]
