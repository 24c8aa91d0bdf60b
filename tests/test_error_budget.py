"""The reproduction report's error budget: every sample in exactly one class, the
classes' RMSE shares add up (in squares) to the run's RMSE, and each event claims
the samples after it."""
import numpy as np

from orchestration.studies.reproduce import error_budget as EB


class Run(dict):
    def __init__(self, t, **signals):
        super().__init__(signals)
        self.time = t


def test_classes_and_shares_add_up():
    t = np.arange(0, 20.0, 0.012)
    raw = np.where(t < 10.0, 30.0, -30.0)
    S = np.where(t < 5.0, 10.0, 40.0) + np.where(t > 14.0, t - 14.0, 0.0)
    F = np.where((t >= 7.5) & (t < 7.9), 12.0, 0.0)
    run = Run(t, **{"signals.theta_ref_raw": raw, "signals.stiffness_ref": S, "signals.F_dist": F})
    e = np.random.default_rng(3).normal(size=len(t))
    cls = EB.classify(t, raw, S, F)
    at = lambda s: cls[np.searchsorted(t, s)]  # noqa: E731
    names = dict(enumerate(EB.CLASSES))
    assert [names[at(x)] for x in (0.5, 3.0, 5.5, 7.0, 7.6, 8.2, 10.5, 12.0, 16.0)] == [
        "start", "hold", "S step", "hold", "disturbance", "after dist.", "ref jump", "hold", "S ramp"]
    b = EB.budget(run, e)
    assert abs(sum(v[0] for v in b.values()) - 1.0) < 1e-12
    assert abs(sum(v[1] ** 2 for v in b.values()) - np.mean(e ** 2)) < 1e-12
