"""PIDScheduler's inverse_statics (GAHAM) against an independent numpy loop: the
PID's output w is eq. (23) through scipy's lfilter, and the command is the
voltage whose Table 1 statics (blended between the neighbouring dV models as the
plant blends them) give w, on the branch numpy's roots of the cubic put outside
the dead zone."""
import numpy as np
import pytest

from support.avsa_reference import TABLE1
from support.fmu_harness import ERROR, OK, fmu_path
from support.pid_reference import DEG, eq4, pid_lfilter, write_table
from test_pid_scheduler import drive

GAINS = (0.02, 0.1, 0.0005, 80.0)  # deg of static output per deg, as the inverse table
V_LIMIT = 12.0


def blended(dV):
    if dV <= 1.0:
        return TABLE1[:, 0]
    if dV >= 5.0:
        return TABLE1[:, 4]
    lo, w = int(np.floor(dV)) - 1, dV - np.floor(dV)
    return (1.0 - w) * TABLE1[:, lo] + w * TABLE1[:, lo + 1]


def inverse(dV, w):
    """The outermost real root of r1 u + r2 u^2 + r3 u^3 = w on w's side (u < 0 for
    w > 0), or the voltage limit when w is beyond what it reaches."""
    _, _, _, r1, r2, r3 = blended(dV)
    f = lambda u: ((r3 * u + r2) * u + r1) * u  # noqa: E731
    if w == 0.0:
        return 0.0
    side = -np.sign(w)
    if (w > 0 and w >= f(-V_LIMIT)) or (w < 0 and w <= f(V_LIMIT)):
        return side * V_LIMIT
    roots = [z.real for z in np.roots([r3, r2, r1, -w]) if abs(z.imag) < 1e-7 and z.real * side > 0]
    return max(roots, key=abs)


@pytest.mark.parametrize("version", [2, 3])
def test_inverse_statics_matches_numpy(open_fmu, tmp_path, version):
    rng = np.random.default_rng(5)
    n = 600
    S = np.repeat(rng.uniform(6.0, 50.0, 6), n // 6)  # blended models, both eq. 4 branches
    ref_deg = np.repeat(rng.choice([-40.0, -10.0, 12.0, 35.0], 6), n // 6)
    th_deg = ref_deg + rng.normal(0.0, 3.0, n)
    w = pid_lfilter(GAINS, ref_deg - th_deg)
    dv = np.clip([eq4(s, r > 0) for s, r in zip(S, ref_deg)], 0.0, V_LIMIT)
    f = open_fmu(fmu_path("PIDScheduler", version))
    table = np.tile(np.asarray(GAINS, float), (5, 9, 1))
    f.initialize(gain_table=write_table(tmp_path / "g.txt", table), V_limit=V_LIMIT, anti_windup="none",
                 inverse_statics=True, theta_ref=ref_deg[0] / DEG, stiffness_ref=S[0])
    out = drive(f, {"theta_ref": ref_deg / DEG, "stiffness_ref": S, "theta": th_deg / DEG}, ["u", "w", "dV"])
    np.testing.assert_allclose(out["dV"], dv, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["w"] * DEG, w, rtol=0, atol=1e-12)
    expect = np.array([inverse(d, x) for d, x in zip(dv, w)])
    np.testing.assert_allclose(out["u"], expect, rtol=0, atol=1e-9)
    inside = np.abs(expect) < V_LIMIT
    assert inside.mean() > 0.8 and (~inside).any()  # both the inverse and the limit were exercised
    assert np.all(np.abs(out["u"][inside & (w != 0)]) > 2.0)  # outside the dead zone (2.9 V at dV = 1)


def test_inverse_refuses_an_integrator_preset(open_fmu):
    f = open_fmu(fmu_path("PIDScheduler"))
    assert f.set("inverse_statics", True) == OK
    assert f.set("integrator_preset", "shift") == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any("inverse_statics" in m and "integrator_preset" in m for m in f.messages()), f.messages()


def test_inverse_is_the_default_with_its_shipped_table(open_fmu):
    """By default (inverse_statics = true, gain_table empty) the FMU reads
    resources/gaham_gains_inverse.txt: positive gains (w raises the position); with
    inverse_statics = false the voltage table's negative ones."""
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(theta_ref=0.3, stiffness_ref=20.0)
    assert f.value("P") > 0 and f.value("I") > 0
    assert f.do_step(0.0, 0.012) == OK and f.value("w") != 0.0
    g = open_fmu(fmu_path("PIDScheduler"))
    g.initialize(inverse_statics=False, theta_ref=0.3, stiffness_ref=20.0)
    assert g.value("P") < 0 and g.value("w") == 0.0


@pytest.mark.parametrize("loop", ["gauss-seidel", "jacobi"])
def test_batch_inverse_reproduces_the_master(loop):
    """5.5 (force pulses at 5 N.m/rad) with inverse_statics: the batch evaluator the
    tuning scores with gives the master's link positions on the three FMUs."""
    import orchestration as co
    from orchestration.studies.reproduce import robustness as R
    from orchestration.studies.tuning import batch, oracle, table

    tab = table.read(R.TABLE_INVERSE)
    res = co.run(R.loop_config(R.CONFIGS / "paper_5_5_gaham.toml", loop, {"pid.inverse_statics": True}),
                 out=False)
    spec = oracle.scenario_specs(5, (loop,))[loop]
    spec.inverse = 1
    _, _, th, _ = batch.trace_table(spec, tab)
    np.testing.assert_allclose(th, np.asarray(res["plant.theta"]) * DEG, rtol=0, atol=1e-8)


def test_inverse_refuses_a_voltage_limit_inside_the_dead_zone(open_fmu):
    """At V_limit = 2 V the Table 1 statics keep the dead zone's wrong sign at +-V_limit: no outer
    branch to invert (dV = 1 first)."""
    f = open_fmu(fmu_path("PIDScheduler"))
    assert f.set("V_limit", 2.0) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any("inverse_statics" in m and "dV = 1 V" in m for m in f.messages()), f.messages()


def test_the_tuning_and_the_fmu_agree_on_the_default():
    """make tune writes the table of the controller the FMU runs by default."""
    import tomllib
    from pathlib import Path

    from orchestration.studies.tuning import robust
    from orchestration.studies.tuning.main import _parser

    toml = Path(__file__).resolve().parents[1] / "c_src/models/PIDScheduler/model.toml"
    var = next(v for v in tomllib.loads(toml.read_text())["var"] if v["name"] == "inverse_statics")
    assert var["start"] is robust.INVERSE
    assert _parser().parse_args([]).inverse is None  # resolved to robust.INVERSE without --models


def test_tuning_refuses_the_inverse_on_identified_models(tmp_path, capsys):
    from orchestration.studies.tuning.main import main

    assert main(["--inverse", "--models", str(tmp_path / "m.txt"), "--out", str(tmp_path)]) == 2
    assert "--inverse with --models" in capsys.readouterr().err
