"""The report's verdicts on the paper's statements follow the data they are given."""
import numpy as np

from orchestration.studies.reproduce import claims


class Run:
    def __init__(self, t, **cols):
        self.time, self.cols = t, cols

    def __getitem__(self, name):
        return self.cols[name]


def square_run(err_deg, u_noise=0.0, seed=0):
    t = np.arange(0, 20.004, 0.012)
    raw = np.where(np.mod(t, 10) < 5, 0.5, -0.5)
    theta = raw - np.deg2rad(err_deg) * np.ones_like(t)
    u = np.random.default_rng(seed).normal(0, u_noise, t.size) if u_noise else np.zeros_like(t)
    k = np.where(t < 10, 10.0, 40.0)
    return Run(t, **{"signals.theta_ref": raw, "signals.theta_ref_raw": raw, "plant.theta": theta,
                     "pid.u": u, "signals.stiffness_ref": k, "pid.active_index": np.where(t < 10, 1, 4)})


def test_decay_to_zero_follows_the_end_of_hold_error():
    good, bad = square_run(0.01), square_run(2.0)
    assert claims.judge("5.4", good, bad)[0][1].startswith("agrees")
    assert claims.judge("5.4", bad, good)[0][1].startswith("disagrees")


def test_low_stiffness_oscillation_compares_the_controllers():
    calm, shaky = square_run(0.0), square_run(0.0, u_noise=1.0)
    verdicts = dict(claims.judge("5.1", calm, shaky))
    assert verdicts["LS oscillates at low stiffness"].startswith("agrees")
    verdicts = dict(claims.judge("5.1", shaky, calm))
    assert verdicts["LS oscillates at low stiffness"].startswith("disagrees")


def test_similar_and_clearly_better():
    a, b = square_run(1.0), square_run(1.1)
    assert claims.judge("5.2", a, b)[0][1].startswith("agrees")
    assert claims.judge("5.3", a, b)[0][1].startswith("disagrees")
    assert claims.judge("5.3", square_run(0.2), b)[0][1].startswith("agrees")
