"""stiffness_fit: least squares K(phi) from (phi, K_hat) pairs, arrays and master CSV."""
import numpy as np
import pytest

from orchestration.studies import stiffness_fit as sf


def test_recovers_a_known_polynomial_from_noisy_pairs():
    rng = np.random.default_rng(1)
    phi = rng.uniform(-0.39, 0.35, 2000)
    k = 30.0 + 2200.0 * phi ** 2 + rng.normal(0.0, 2.0, phi.size)
    fit = sf.fit_stiffness(phi, k, degree=2)
    # standard error of c2 here is about 2 / (std(phi^2) sqrt(2000)) ~ 1.2
    assert fit.coeffs == pytest.approx([30.0, 0.0, 2200.0], abs=8.0)
    assert fit.rms_residual == pytest.approx(2.0, rel=0.1)
    rows = sf.compare(fit, sf.THESIS_TRUE)
    assert rows[1][3] is None and abs(rows[2][3]) < 0.005


def test_terms_and_t_min_select_what_is_fitted():
    t = np.linspace(0.0, 5.0, 501)
    phi = 0.35 * np.sin(2.0 * t)
    k = np.where(t < 1.0, 500.0, 28.13 + 1810.0 * phi ** 2)  # a transient before t = 1
    fit = sf.fit_stiffness(phi, k, t=t, t_min=1.0, terms=(0, 2))
    assert fit.terms == (0, 2)
    assert fit.coeffs == pytest.approx([28.13, 0.0, 1810.0], rel=1e-9)
    biased = sf.fit_stiffness(phi, k, terms=(0, 2))
    assert abs(biased.coeffs[0] - 28.13) > 10.0


def test_reads_a_master_csv_by_column_name(tmp_path, capsys):
    t = np.linspace(0.0, 5.0, 418)
    phi = -0.39 + 0.74 * t / 5.0
    k = 30.0 + 2200.0 * phi ** 2
    path = tmp_path / "run.csv"
    with open(path, "w") as f:
        f.write("time,plant.phi,ctrl.K_hat\ns,rad,N.m/rad\n")
        for row in zip(t, phi, k):
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    assert sf.main([str(path), "--k", "ctrl.K_hat"]) == 0
    out = capsys.readouterr().out
    assert "c2" in out and "+0.0%" in out and "-17.7%" in out  # thesis 1810 vs 2200
    assert sf.main([str(path)]) == 2  # default column controller.K_hat is absent
    assert "no column ['controller.K_hat']" in capsys.readouterr().err


def test_refuses_too_few_points():
    with pytest.raises(ValueError, match="usable samples"):
        sf.fit_stiffness([0.1, 0.2], [1.0, 2.0], degree=2)
