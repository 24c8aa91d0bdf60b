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
