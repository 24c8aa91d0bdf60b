"""PIDScheduler's integrator_preset (GAHAM) against an independent numpy loop:
eq. (23) through scipy's lfilter plus the integral's jumps at each dV jump,
the holding voltages from numpy's roots of the Hammerstein statics (Table 1,
blended between the neighbouring dV models as the plant blends them)."""
import numpy as np
import pytest

from support.avsa_reference import TABLE1
from support.fmu_harness import ERROR, OK, fmu_path
from support.pid_reference import DEG, eq4, pid_lfilter, write_table
from test_pid_scheduler import drive

GAINS = (-0.3, -2.0, -0.01, 50.0)
V_LIMIT, JUMP = 12.0, 0.5


def holding(dV, theta_deg, u0):
    """The root of r1 u + r2 u^2 + r3 u^3 = (1 + a1 + a2 + a3) theta with a negative
    slope, nearest u0, within +-V_LIMIT (None: no such root)."""
    if dV <= 1.0:
        c = TABLE1[:, 0]
    elif dV >= 5.0:
        c = TABLE1[:, 4]
    else:
        lo, w = int(np.floor(dV)) - 1, dV - np.floor(dV)
        c = (1.0 - w) * TABLE1[:, lo] + w * TABLE1[:, lo + 1]
    a1, a2, a3, r1, r2, r3 = c
    roots = [z.real for z in np.roots([r3, r2, r1, -(1.0 + a1 + a2 + a3) * theta_deg])
             if abs(z.imag) < 1e-9 and abs(z.real) <= V_LIMIT and r1 + 2 * r2 * z.real + 3 * r3 * z.real ** 2 < 0]
    return min(roots, key=lambda u: abs(u - u0)) if roots else None


def expected(mode, ref_deg, th_deg, S):
    """u before the clamp: the linear PID plus every preset's step of the integral."""
    lin = pid_lfilter(GAINS, ref_deg - th_deg)
    dv = np.clip([eq4(s, r > 0) for s, r in zip(S, ref_deg)], 0.0, V_LIMIT)
    u, offset, n_jumps = np.empty(len(lin)), 0.0, 0
    for k in range(len(lin)):
        uk = lin[k] + offset
        if k and abs(dv[k] - dv[k - 1]) >= JUMP:
            if mode == "continuous":
                target, frm = u[k - 1], uk
            elif mode == "holding":
                target, frm = holding(dv[k], th_deg[k], uk), uk
            else:  # shift
                target, frm = holding(dv[k], ref_deg[k], uk), holding(dv[k - 1], ref_deg[k], uk)
            if target is not None and frm is not None:
                offset += target - frm
                uk += target - frm
                n_jumps += 1
        u[k] = uk
    return u, n_jumps


@pytest.mark.parametrize("mode", ["holding", "continuous", "shift"])
@pytest.mark.parametrize("version", [2, 3])
def test_preset_at_dv_jumps_matches_numpy(open_fmu, tmp_path, mode, version):
    rng = np.random.default_rng(11)
    blocks = 12
    S = np.repeat(rng.uniform(6.0, 50.0, blocks), 40)  # stiffness steps: dV jumps
    S[40:80] += np.linspace(0.0, 1.0, 40)  # a slow ramp inside a block: no preset
    ref_deg = np.repeat(rng.choice([-20.0, -12.0, 8.0, 15.0], blocks), 40)  # branch changes too
    th_deg = ref_deg + rng.normal(0.0, 0.5, len(S))
    u, n_jumps = expected(mode, ref_deg, th_deg, S)
    assert n_jumps >= 6
    f = open_fmu(fmu_path("PIDScheduler", version))
    table = np.tile(np.asarray(GAINS, float), (5, 9, 1))
    f.initialize(gain_table=write_table(tmp_path / "g.txt", table), V_limit=V_LIMIT, anti_windup="none",
                 inverse_statics=False, integrator_preset=mode, preset_jump=JUMP, theta_ref=ref_deg[0] / DEG, stiffness_ref=S[0])
    out = drive(f, {"theta_ref": ref_deg / DEG, "stiffness_ref": S, "theta": th_deg / DEG}, ["u"])
    np.testing.assert_allclose(out["u"], np.clip(u, -V_LIMIT, V_LIMIT), rtol=0, atol=1e-9)
    off = np.clip(pid_lfilter(GAINS, ref_deg - th_deg), -V_LIMIT, V_LIMIT)
    assert np.max(np.abs(out["u"] - off)) > 0.1  # the preset acted


def test_preset_jump_must_be_positive(open_fmu):
    f = open_fmu(fmu_path("PIDScheduler"))
    assert f.set("inverse_statics", False) == OK
    assert f.set("integrator_preset", "shift") == OK
    assert f.set("preset_jump", 0.0) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any("preset_jump" in m for m in f.messages()), f.messages()


@pytest.mark.parametrize("loop", ["gauss-seidel", "jacobi"])
def test_batch_preset_reproduces_the_master(loop):
    """5.4 (the stiffness falls 50 -> 5 N.m/rad in one sample) with integrator_preset =
    shift: the batch evaluator, which the tuning scores with, gives the master's link
    positions on the three FMUs, and the preset changed them."""
    import orchestration as co
    from orchestration.studies.reproduce import robustness as R
    from orchestration.studies.tuning import batch, oracle, table

    res = co.run(R.loop_config(R.CONFIGS / "paper_5_4_gaham.toml", loop,
                               {"pid.integrator_preset": "shift", "pid.inverse_statics": False}), out=False)
    spec = oracle.scenario_specs(4, (loop,))[loop]
    spec.preset, spec.preset_jump, spec.inverse = batch.PRESET["shift"], JUMP, 0
    _, _, th, _ = batch.trace_table(spec, table.read(R.TABLE_VOLTAGE))
    np.testing.assert_allclose(th, np.asarray(res["plant.theta"]) * DEG, rtol=0, atol=1e-8)
    spec.preset = batch.PRESET["off"]
    assert np.max(np.abs(batch.trace_table(spec, table.read(R.TABLE_VOLTAGE))[2] - th)) > 1.0
