"""The envelope section of `make reproduce` (orchestration/studies/reproduce/envelope.py):
one real cell through the loop, and the report's marking of each verdict."""
import math

from orchestration.studies.reproduce import envelope as env


def test_a_cell_is_judged_from_the_loop():
    cfg = next(c for c in env.CONFIGS if c.label.startswith("polynomial, one-step-ahead, interpolated estimator, 12"))
    cell = env.evaluate(cfg, 6.0, 0.3, "jacobi")
    assert cell.verdict == "tracks" and cell.e_late < env.E_TRACK
    assert cell.fit_err < 0.05 and cell.phi_range[0] < -0.2


def test_report_marks_divergent_and_bounded_cells(tmp_path):
    cfg = env.Config("polynomial, test", "polynomial", 0.012, {})
    mk = lambda p, a, verdict, e, f: env.Cell(p, a, verdict, e, f, f, 10.0, (-0.3, 0.3), "")
    grid = [[mk(2.0, 0.3, "diverged", math.inf, math.inf), mk(2.0, 1.2, "bounded", 0.5, 0.4)],
            [mk(3.0, 0.3, "tracks", 1e-5, 0.01), mk(3.0, 1.2, "tracks", 1e-4, 0.08)]]
    results = {(cfg.label, "same_instant"): grid}
    text = env.report(tmp_path, results, [cfg])
    assert (tmp_path / "envelope_same_instant.png").stat().st_size > 10_000
    assert (tmp_path / "envelope.json").is_file()
    assert "**diverges**" in text and "bounded, e 0.5 rad" in text and "tracks 1e-05, +1.0 / +1.0 %" in text
    # inside the envelope (3 s) one cell fits 5 %, the other does not: the goal is not met
    assert "1/2 also fit within 5 %" in text and "**not met**" in text
    assert "**1 diverged**" in text
