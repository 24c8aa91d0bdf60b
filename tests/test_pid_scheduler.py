"""PIDScheduler FMU against independent implementations of the paper's
section 4: eq. (23) and eq. (25) through scipy.signal.lfilter, the bilinear
interpolation, eq. (21) switching with eq. (22), eq. (4) and the (V1, V2)
round trip through the AVSAPlant FMU."""
import math

import numpy as np
import pytest

from support.fmu_harness import ERROR, OK, fmu_path
from support.pid_reference import (DEG, TABLE3, TS, bilinear, eq4, eq21, one_pole, pid_lfilter, smooth,
                           write_table)
from scipy.signal import lfilter

RNG = np.random.default_rng(5)
VERSIONS = [2, 3]


def constant_table(tmp_path, gains):
    return write_table(tmp_path / "const.txt", np.tile(np.asarray(gains, float), (5, 9, 1)))


def drive(f, inputs, outputs, h=TS):
    """inputs: {name: array}; returns {name: array} of outputs read before each step."""
    n = len(next(iter(inputs.values())))
    out = {o: np.empty(n) for o in outputs}
    for k in range(n):
        for name, x in inputs.items():
            assert f.set(name, float(x[k])) == OK
        for o in outputs:
            out[o][k] = f.value(o)
        assert f.do_step(k * h, h) == OK, f.messages()
    return out


@pytest.mark.parametrize("version", VERSIONS)
def test_gaham_pid_is_eq23(open_fmu, tmp_path, version):
    gains = (-0.83, -2.4, -0.047, 120.0)
    f = open_fmu(fmu_path("PIDScheduler", version))
    f.initialize(gain_table=constant_table(tmp_path, gains), V_limit=1e9, inverse_statics=False)
    n = 400
    th = RNG.normal(0.0, 0.02, n)  # errors of about 1 deg: u of a few volts
    ref = RNG.normal(0.0, 0.02, n)
    out = drive(f, {"theta_ref": ref, "theta": th, "stiffness_ref": np.full(n, 20.0)}, ["u", "P", "N"])
    expect = pid_lfilter(gains, (ref - th) * DEG)
    np.testing.assert_allclose(out["u"], expect, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out["P"] / DEG, gains[0], rtol=1e-15)
    assert np.all(out["N"] == gains[3])


@pytest.mark.parametrize("i", range(5))
def test_ls_pid_i_is_eq23_with_table3(open_fmu, i):
    n = 300
    dv_mid = i + 1.0  # inside interval i of eq. 21: pick S with eq. 4 giving about i + 1 V (CCW branch)
    S = next(s for s in np.linspace(1, 60, 5901) if eq4(s, cw=False) >= dv_mid)
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(scheduling="switching", V_limit=1e9, stiffness_ref=S)  # no switch at the first sample
    ref = -np.abs(RNG.normal(0.0, 0.3, n))
    th = ref + RNG.normal(0.0, 0.02, n)  # CCW: eq. 4 CCW branch
    out = drive(f, {"stiffness_ref": np.full(n, S), "theta_ref": ref, "theta": th},
                ["u", "active_index", "P", "I", "D", "N"])
    assert np.all(out["active_index"] == i + 1)
    np.testing.assert_allclose(out["P"] / DEG, TABLE3[i, 0], rtol=1e-14)
    np.testing.assert_allclose(out["u"], pid_lfilter(TABLE3[i], (ref - th) * DEG), rtol=1e-12, atol=1e-12)


def test_gain_smoothing_is_eq25(open_fmu, tmp_path):
    table = RNG.uniform(-3.0, -0.1, (5, 9, 4))
    table[:, :, 3] = RNG.uniform(10.0, 150.0, (5, 9))
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(gain_table=write_table(tmp_path / "t.txt", table), theta_ref=15.0 / DEG, stiffness_ref=30.0,
                 amplitude_tau=0.0)  # A_r = |theta_ref| (the envelope: test_amplitude_envelope)
    n = 400
    ref_deg = np.repeat(RNG.uniform(-100.0, 100.0, 20), 20)
    ref_deg[0] = 15.0
    S = np.repeat(RNG.uniform(3.0, 55.0, 16), 25)
    S[0] = 30.0
    out = drive(f, {"theta_ref": ref_deg / DEG, "stiffness_ref": S, "theta": np.zeros(n)}, ["P", "I", "D", "N", "dV"])
    dv = np.clip([eq4(s, r > 0) for s, r in zip(S, ref_deg)], 0.0, 12.0)
    np.testing.assert_allclose(out["dV"], dv, rtol=1e-13, atol=1e-15)
    target = np.array([bilinear(table, d, abs(r)) for d, r in zip(dv, ref_deg)])
    for k, name in enumerate("PIDN"):
        scale = 1.0 if name == "N" else DEG
        np.testing.assert_allclose(out[name] / scale, smooth(target[:, k], 0.05), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("tau", [1.0, 0.3])
def test_amplitude_envelope(open_fmu, tmp_path, tau):
    """amplitude_tau > 0 (default 1 s): GAHAM's A_r is the peak envelope of |theta_ref|,
    rising with it at once, decaying by (2 tau - Ts)/(2 tau + Ts) a sample; the gains are
    the table at (dV, A_r) through eq. 25."""
    rng = np.random.default_rng(11)  # its own stream: the module's RNG feeds the tests below
    table = rng.uniform(-3.0, -0.1, (5, 9, 4))
    table[:, :, 3] = rng.uniform(10.0, 150.0, (5, 9))
    f = open_fmu(fmu_path("PIDScheduler"))
    init = {"gain_table": write_table(tmp_path / "t.txt", table), "theta_ref": 40.0 / DEG, "stiffness_ref": 30.0}
    if tau != 1.0:
        init["amplitude_tau"] = tau
    f.initialize(**init)
    assert f.value("amplitude_tau") == tau  # 1 s: the default
    n = 600
    t = np.arange(n) * TS
    ref_deg = 40.0 * np.cos(2 * np.pi * t / 2.5) + np.repeat(rng.uniform(-30.0, 30.0, 12), 50)
    ref_deg[0] = 40.0
    S = np.full(n, 30.0)
    out = drive(f, {"theta_ref": ref_deg / DEG, "stiffness_ref": S, "theta": np.zeros(n)}, ["P", "I", "D", "N", "dV"])
    amp = np.empty(n)
    decay = (2 * tau - TS) / (2 * tau + TS)
    for k in range(n):
        amp[k] = abs(ref_deg[k]) if k == 0 else max(abs(ref_deg[k]), amp[k - 1] * decay)
    assert (amp > np.abs(ref_deg) + 1.0).mean() > 0.2  # the envelope differs from |theta_ref| here
    target = np.array([bilinear(table, d, a) for d, a in zip(out["dV"], amp)])
    for k, name in enumerate("PIDN"):
        scale = 1.0 if name == "N" else DEG
        np.testing.assert_allclose(out[name] / scale, smooth(target[:, k], 0.05), rtol=1e-12, atol=1e-12)
    f2 = open_fmu(fmu_path("PIDScheduler"))
    assert f2.set("amplitude_tau", -1.0) == ERROR
    assert any("amplitude_tau" in m for m in f2.messages())


def test_interpolation_exact_on_grid_and_linear_between(open_fmu, tmp_path):
    """gain_tau = 0: the gains are the interpolated table (clamped outside the grid)."""
    table = RNG.uniform(-3.0, -0.1, (5, 9, 4))
    table[:, :, 3] = RNG.uniform(10.0, 150.0, (5, 9))
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(gain_table=write_table(tmp_path / "t.txt", table), gain_tau=0.0, amplitude_tau=0.0)
    S_for = {}
    for dv in (0.5, 1.0, 1.3, 2.0, 3.75, 5.0, 6.0):  # exact-ish dV via the inverse of eq. 4 (CW)
        lo, hi = 0.0, 120.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if eq4(mid, True) < dv else (lo, mid)
        S_for[dv] = 0.5 * (lo + hi)
    k = 0
    for dv, S in S_for.items():
        for ar in (5.0, 10.0, 20.0, 35.0, 57.5, 90.0, 120.0):
            f.set("theta_ref", ar / DEG)
            f.set("stiffness_ref", S)
            f.set("theta", 0.0)
            got = np.array([f.value(n) for n in "PIDN"]) / np.array([DEG, DEG, DEG, 1.0])
            d = f.value("dV")
            np.testing.assert_allclose(got, bilinear(table, d, ar), rtol=1e-12)
            assert f.do_step(k * TS, TS) == OK
            k += 1


def test_table_lookup_exact_on_grid_points():
    """The C lookup itself (gain_table_lookup via the batch library) on the grid."""
    import ctypes
    from orchestration.studies.tuning import batch

    class G(ctypes.Structure):
        _fields_ = [(n, ctypes.c_double) for n in "PIDN"]

    class T(ctypes.Structure):
        _fields_ = [("g", G * 9 * 5)]

    lib = batch.library()
    lib.gain_table_lookup.restype = G
    lib.gain_table_lookup.argtypes = [ctypes.POINTER(T), ctypes.c_double, ctypes.c_double]
    table = RNG.uniform(-3.0, 3.0, (5, 9, 4))
    t = T()
    for i in range(5):
        for j in range(9):
            t.g[i][j] = G(*table[i, j])
    for i in range(5):
        for j in range(9):
            g = lib.gain_table_lookup(ctypes.byref(t), i + 1.0, 10.0 * (j + 1))
            assert (g.P, g.I, g.D, g.N) == tuple(table[i, j])
    g = lib.gain_table_lookup(ctypes.byref(t), 2.25, 47.5)
    np.testing.assert_allclose([g.P, g.I, g.D, g.N], bilinear(table, 2.25, 47.5), rtol=1e-14)


def test_ls_switching_eq21_and_soft_switch_eq22(open_fmu):
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(scheduling="switching", soft_switching="filter", V_limit=1e9, stiffness_ref=8.0)
    n = 600
    S = np.concatenate([np.full(100, 8.0), np.full(150, 22.0), np.full(150, 45.0), np.full(100, 12.0),
                        np.full(100, 33.0)])
    ref = -0.3 + 0.05 * np.sin(np.arange(n) * 0.05)  # CCW branch throughout
    th = ref + RNG.normal(0.0, 0.02, n)
    out = drive(f, {"stiffness_ref": S, "theta_ref": ref, "theta": th}, ["u", "active_index"])
    idx = np.array([eq21(eq4(s, cw=False)) for s in S])
    assert np.array_equal(out["active_index"], idx)
    assert len(set(idx)) >= 3
    e = (ref - th) * DEG
    u_pid = np.array([pid_lfilter(TABLE3[i], e) for i in range(5)])
    b, a = one_pole(1.0 / 3.0)
    tol, soft, u_prev, uf = 0.01, False, 0.0, 0.0
    expect = np.empty(n)
    switches = 0
    for k in range(n):  # the documented rule: eq. 22 from the last output at a switch until within tol
        j = idx[k] - 1
        if k > 0 and idx[k] != idx[k - 1]:
            soft, uf, switches = True, u_prev, switches + 1
        if soft:
            uf = lfilter(b, a, [u_pid[j, k]], zi=[-a[1] * uf])[0][0]
            if abs(uf - u_pid[j, k]) < tol:
                soft = False
        expect[k] = uf if soft else u_pid[j, k]
        u_prev = expect[k]
    assert switches == 4
    np.testing.assert_allclose(out["u"], expect, rtol=1e-12, atol=1e-12)
    jumps = [k for k in range(1, n) if idx[k] != idx[k - 1]]
    raw_jump = max(abs(u_pid[idx[k] - 1, k] - u_pid[idx[k - 1] - 1, k - 1]) for k in jumps)
    soft_jump = max(abs(out["u"][k] - out["u"][k - 1]) for k in jumps)
    assert soft_jump < 0.2 * raw_jump


@pytest.mark.parametrize("theta_ref_deg", [25.0, -40.0])
def test_eq4_and_voltage_split_round_trip_with_plant(open_fmu, theta_ref_deg):
    pid = open_fmu(fmu_path("PIDScheduler"), instance_name="pid")
    plant = open_fmu(fmu_path("AVSAPlant"), instance_name="plant")
    pid.initialize(scheduling="switching")
    plant.initialize(theta0=theta_ref_deg / DEG * 0.9)
    for S in (5.0, 10.0, 22.5, 40.0, 50.0):
        for th in (-60.0, -1.0, 0.0, 3.0, 70.0):
            pid.set("stiffness_ref", S)
            pid.set("theta_ref", theta_ref_deg / DEG)
            pid.set("theta", th / DEG)
            V1, V2, u, dV = (pid.value(n) for n in ("V1", "V2", "u", "dV"))
            assert max(abs(V1), abs(V2), abs(u)) <= 12.0
            assert dV == pytest.approx(eq4(S, theta_ref_deg > 0), rel=1e-14)
            assert V1 - V2 == pytest.approx(dV if u >= 0 else -dV, abs=1e-14)
            plant.set("V1", V1)
            plant.set("V2", V2)
            assert plant.value("u") == u
            assert plant.value("dV") == pytest.approx(dV, abs=1e-14)
            assert plant.value("stiffness") == pytest.approx(S, rel=1e-9)


def test_bad_table_and_step_are_refused_with_a_message(open_fmu, tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 10 -1 -1 -0.1 20\n1 10 -1 -1 -0.1 20\n")
    f = open_fmu(fmu_path("PIDScheduler"))
    assert f.set("gain_table", str(bad)) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any("bad.txt' line 2" in m and "twice" in m for m in f.messages()), f.messages()
    g = open_fmu(fmu_path("PIDScheduler"), instance_name="g")
    g.initialize()
    assert g.do_step(0.0, 0.005) == ERROR
    assert any("whole multiple of Ts" in m for m in g.messages())
