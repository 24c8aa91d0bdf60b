"""FlexibleJoint: error at the communication points against scipy
solve_ivp(method="Radau", rtol=1e-11) of the thesis equations, and the wall
time of one 12 ms doStep (goal: < 1e-8 rad at < 20 us with the default
tolerances). `make bench` runs this file; results/bench/flexible_joint.json."""
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from support.fmu_harness import Fmu, fmu_path

H, N = 0.012, 417  # the thesis's 5 s at the master's step
PAR = dict(M=5.0575, B=0.5, mgL=7.0 * 9.81 * 0.85)
OUT = Path(__file__).resolve().parents[2] / "results" / "bench"


def torque(k):
    """Roughly what the controller asks for on the thesis trajectory: +-50 N.m, 0.25 Hz."""
    return 45.0 * math.sin(2 * math.pi * 0.25 * k * H) + 5.0 * math.sin(7.0 * k * H)


def radau_reference():
    def f(t, x, u):
        q, qd, th, thd, te = x
        K = 30.0 + 2200.0 * (q - th) ** 2
        return [qd, (-PAR["mgL"] * math.sin(q) - te) / PAR["M"], thd, (te + u) / PAR["B"],
                K * (qd - thd)]
    x = np.array([0.0, 0.0, 0.1, 0.0, 0.0])
    out = [x]
    for k in range(N):
        sol = solve_ivp(f, (k * H, (k + 1) * H), x, method="Radau", rtol=1e-11, atol=1e-13,
                        args=(torque(k),))
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def run(rtol, atol):
    f = Fmu(fmu_path("FlexibleJoint", 2))
    f.initialize(rtol=rtol, atol=atol)
    slave = f.slave
    vr_tau, vr_out = f.vr("tau"), [f.vr(n) for n in ("q", "qd", "theta", "thetad", "tau_e")]
    vr_sub = f.vr("substeps")
    rows, step_time, substeps = [slave.getReal(vr_out)], 0.0, 0
    for k in range(N):
        slave.setReal([vr_tau], [torque(k)])
        t0 = time.perf_counter()
        slave.doStep(k * H, H)
        step_time += time.perf_counter() - t0
        rows.append(slave.getReal(vr_out))
        substeps += slave.getInteger([vr_sub])[0]
    f.free()
    return np.array(rows), 1e6 * step_time / N, substeps / N


def test_accuracy_and_cost_per_step(goal):
    ref = radau_reference()
    report = {}
    for rtol, atol in [(1e-8, 1e-10), (1e-10, 1e-12), (1e-12, 1e-14)]:
        best = None
        for _ in range(3):  # best of three for the time
            got, us, sub = run(rtol, atol)
            best = us if best is None else min(best, us)
        err_angle = float(np.max(np.abs(got[:, [0, 2]] - ref[:, [0, 2]])))
        err_te = float(np.max(np.abs(got[:, 4] - ref[:, 4])))
        report[f"rtol={rtol:g}"] = dict(angle_error_rad=err_angle, tau_e_error_Nm=err_te,
                                         us_per_step=best, substeps_per_step=sub)
        print(f"FlexibleJoint rtol={rtol:g} atol={atol:g}: max angle error {err_angle:.2e} rad, "
              f"tau_e error {err_te:.2e} N.m, {best:.1f} us per 12 ms doStep "
              f"(fmpy call included), {sub:.1f} substeps")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "flexible_joint.json").write_text(json.dumps(report, indent=2))
    default = report["rtol=1e-10"]
    goal("FlexibleJoint max angle error (rtol 1e-10)", default["angle_error_rad"], 1e-8, "rad")
    goal("FlexibleJoint cost per 12 ms doStep", default["us_per_step"], 20.0, "us")
