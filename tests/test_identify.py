"""cosim identify: the least-squares Hammerstein fit, the linear fit, the stiffness map, the
log checks, and the pipeline on the physical virtual rig (fast parts; the whole pipeline
runs in `make reproduce`)."""
import math

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from orchestration.errors import CosimError
from orchestration.studies.identify import excitation, experiments, hammerstein, linear, models, stiffness
from orchestration.studies.identify.logs import read_csv, read_log
from orchestration.studies.identify.main import main as identify_main

TABLE1 = {1: (-2.51, 2.17, -0.655, 0.0122, 4.58e-5, -0.00147),
          2: (-2.22, 1.65, -0.432, 0.0101, 5.29e-4, -8.67e-4),
          3: (-2.25, 1.67, -0.423, 0.00934, 5.06e-4, -4.89e-4),
          4: (-2.03, 1.3, -0.268, 0.00471, 4.99e-4, -2.65e-4),
          5: (-1.94, 1.17, -0.234, 0.00497, 6.37e-4, -1.95e-4)}


def write_log(path, t, V1, V2, theta_rad, extra=None, encoders=True):
    cols = {"time": t, "plant.V1": V1, "plant.V2": V2, "plant.theta_measured": theta_rad, **(extra or {})}
    if encoders:
        cols.update({"plant.motor_encoder1": -theta_rad, "plant.motor_encoder2": -theta_rad})
    units = {"time": "s", "plant.V1": "V", "plant.V2": "V", "plant.theta_measured": "rad",
             "plant.motor_encoder1": "rad", "plant.motor_encoder2": "rad"}
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n" + ",".join(units.get(k, "1") for k in cols) + "\n")
        np.savetxt(f, np.column_stack(list(cols.values())), fmt="%.15g", delimiter=",")
    return path


def test_ls_is_exact_on_noise_free_hammerstein_data():
    # independent data: the static polynomial, then the linear part by scipy's lfilter
    rng = np.random.default_rng(0)
    u = np.repeat(rng.choice([-9.0, -6.5, -4.0, 4.0, 6.5, 9.0], 120), 8)
    a, r = np.array([-1.7, 0.9, -0.2]), np.array([0.05, 1e-3, -5e-4, 2e-6])
    x = np.polyval(np.concatenate([r[::-1], [0.0]]), u)
    y = lfilter([0.0, 1.0], np.concatenate([[1.0], a]), x)
    m = hammerstein.fit(u, y, 3, 4)
    np.testing.assert_allclose(m.a, a, rtol=1e-9)
    np.testing.assert_allclose(m.r, r, rtol=1e-7)
    np.testing.assert_allclose(m.simulate(u, y), y, atol=1e-8)
    best, scores = hammerstein.order_search(u[:500], y[:500], u[500:], y[500:])
    assert scores[(3, 4)] < 1e-6 and best[0] >= 3 and best[1] >= 4


def test_linear_fit_recovers_a_linear_system():
    G = control.c2d(control.tf([2.0], [1.0, 8.0, 0.0]), 0.012)  # motor: voltage -> angle
    num, den = np.ravel(G.num[0][0]), np.ravel(G.den[0][0])
    num = np.concatenate([np.zeros(len(den) - len(num)), num])  # b0 = 0: one sample delay
    rng = np.random.default_rng(1)
    u = np.repeat(rng.choice([-5.0, 5.0], 100), 10)
    y = lfilter(num, den, u)
    m = linear.fit(u, y, na=2, nb=2)
    assert linear.validation_rmse(m, u, y)[0] < 1e-6 * np.ptp(y)
    np.testing.assert_allclose(sorted(np.abs(m.poles())), sorted(np.abs(control.poles(G))), atol=1e-6)


@pytest.fixture(scope="module")
def hammerstein_fmu_records(tmp_path_factory):
    """PRBS records of the AVSAPlant FMU in Hammerstein mode (Table 1 integrator-corrected,
    no stops) through the master, the tail at rest (another model) cut off."""
    out = tmp_path_factory.mktemp("ham")
    recs = {}
    for dV in TABLE1:
        recs[dV] = []
        for k, seed in enumerate(excitation.candidate_seeds(dV, count=10)):
            path = experiments.prbs_run(dV, f"ham_dV{dV}_{k}", out, seed,
                                        {"plant.model": "hammerstein", "plant.theta_limit": 1e9,
                                         "plant.coefficients": "integrator_corrected"})
            names, _, data = read_csv(path)
            c = dict(zip(names, data.T))
            last = np.nonzero(np.abs(c["plant.dV"] - dV) < 1e-9)[0][-1]
            u = np.where(c["plant.V1"] >= c["plant.V2"], c["plant.V1"], -c["plant.V2"])[:last + 2]
            recs[dV].append((u, np.degrees(c["plant.theta"])[:last + 2]))
    return recs


def test_recovers_table1_within_1_percent_with_measurement_noise(hammerstein_fmu_records):
    rng = np.random.default_rng(2)
    sigma = 0.002  # deg, white measurement noise on every sample (README: what larger noise does)
    for dV, recs in hammerstein_fmu_records.items():
        us = [u for u, _ in recs]
        ys = [y + rng.normal(0.0, sigma, len(y)) for _, y in recs]
        m = hammerstein.fit(us, ys, 3, 3, iv_passes=3)
        want = np.array(TABLE1[dV])
        want[2] = -(1.0 + want[0] + want[1])
        got = np.concatenate([m.a, m.r])
        assert np.all(np.abs(got / want - 1.0) < 0.01), (dV, got, want)


def test_log_errors_name_file_and_column(tmp_path):
    t = np.arange(400) * 0.012
    V1, V2 = excitation.split(np.where((np.arange(400) // 20) % 2, 6.0, -6.0), 2.0)
    th = np.radians(10 * np.sin(t))
    good = write_log(tmp_path / "good.csv", t, V1, V2, th)
    assert read_log(good).u[0] == -6.0
    cases = {
        "short": (write_log(tmp_path / "short.csv", t[:50], V1[:50], V2[:50], th[:50]), "time", "only 50"),
        "nan": (write_log(tmp_path / "nan.csv", t, V1, np.where(t > 1, np.nan, V2), th), "plant.V2", "NaN"),
        "sat": (write_log(tmp_path / "sat.csv", t, V1, V2, np.radians(95 * np.sin(t))),
                "plant.theta_measured", "saturated"),
    }
    for name, (path, column, words) in cases.items():
        with pytest.raises(CosimError) as e:
            read_log(path)
        assert str(path) in e.value.where and column in e.value.where and words in e.value.what, name
    no_enc = write_log(tmp_path / "no_enc.csv", t, V1, V2, th,
                       extra={"plant.motor_encoder1": -th}, encoders=False)
    with pytest.raises(CosimError) as e:
        read_log(no_enc)
    assert "motor_encoder2" in e.value.what and str(no_enc) in e.value.where
    names = tmp_path / "names.csv"
    names.write_text("time,V1,theta\ns,V,rad\n" + "0,1,0\n" * 300)
    with pytest.raises(CosimError) as e:
        read_log(names)
    assert "V2" in e.value.what and str(names) in e.value.where
    with pytest.raises(CosimError) as e:
        models.identify_dv(3.0, [good], [good])
    assert "2 V, not the dV = 3 V" in e.value.what and "V1" in e.value.where
    with pytest.raises(CosimError) as e:
        models.find_logs(tmp_path, 4.0)
    assert "dV = 4 V" in e.value.what and str(tmp_path) in e.value.where


def test_identify_refuses_logs_without_motor_encoders(tmp_path, capsys):
    t = np.arange(400) * 0.012
    V1, V2 = excitation.split(np.where((np.arange(400) // 20) % 2, 6.0, -6.0), 2.0)
    th = np.radians(10 * np.sin(t))
    for role in ("ident1", "valid1"):
        write_log(tmp_path / f"prbs_dV2_{role}.csv", t, V1, V2, th, encoders=False)
    assert identify_main(["--out", str(tmp_path / "out"), "--logs", str(tmp_path), "--dv", "2"]) == 2
    err = capsys.readouterr().err
    assert "motor_encoder1" in err and "prbs_dV2_ident1.csv" in err


def test_stiffness_fit_and_inverse():
    S = np.linspace(8, 55, 10)
    c = (1.2e-5, -4e-4, 0.09, 0.2)
    pts = [stiffness.Point(d, float(np.polyval(c, s)), 1.0, 6.0, 0.1, s, s) for d in ("CW", "CCW") for s in S]
    fits = stiffness.fit_polynomials(pts)
    np.testing.assert_allclose(fits["CW"], c, rtol=1e-6, atol=1e-12)
    for s in S:
        assert stiffness.stiffness_from_dv(c, np.polyval(c, s)) == pytest.approx(s, rel=1e-9)
    assert max(abs(e[4]) for e in stiffness.map_errors(pts, fits)) < 1e-6


def test_stiffness_map_on_the_rig_within_10_percent(tmp_path):
    dvs = (1.0, 2.0, 3.0, 4.0, 5.0)
    points = stiffness.experiment(tmp_path, dvs=dvs)
    assert all(4.0 < p.deflection < 8.0 for p in points), "pushes of about 3 deg each way"
    fits = stiffness.fit_polynomials(points)
    errors = stiffness.map_errors(points, fits)
    assert len(errors) >= 8
    assert max(abs(e[4]) for e in errors) < 0.10


def test_pipeline_on_the_rig_beats_linear(tmp_path):
    assert identify_main(["--out", str(tmp_path), "--dv", "3", "--no-stiffness"]) == 0
    report = (tmp_path / "REPORT.md").read_text()
    assert "Table 2 on the virtual rig" in report
    rows = (tmp_path / "hammerstein_models.txt").read_text().splitlines()
    assert rows[-1].split()[0] == "3" and len(rows[-1].split()) == 7
    import json
    s = json.loads((tmp_path / "identify.json").read_text())
    assert s["min_improvement_percent"] >= 85.0
    # the same logs through --logs give the same models (a rig's own logs go this way)
    again = tmp_path / "again"
    assert identify_main(["--out", str(again), "--dv", "3", "--logs", str(tmp_path / "logs")]) == 0
    assert (again / "hammerstein_models.txt").read_text().splitlines()[-1] == rows[-1]
    assert identify_main(["--out", str(again), "--dv", "4", "--logs", str(tmp_path / "logs")]) == 2
