"""LS's eq. (22) in its bumpless reading (the default, soft_switching =
bumpless): at a switch of eq. (21) the output is the new PID's plus the jump
between the last output and the new PID's, decaying through 3/(s + 3) (pole
matched at Ts), until the jump left is below switch_tolerance. Checked against
an independent implementation (lfilter PIDs, explicit decay)."""
import math

import numpy as np

from support.fmu_harness import fmu_path
from support.pid_reference import DEG, TABLE3, TS, eq4, eq21, pid_lfilter
from test_pid_scheduler import drive

RNG = np.random.default_rng(11)


def test_bumpless_soft_switching_decays_only_the_jump(open_fmu):
    f = open_fmu(fmu_path("PIDScheduler"))
    f.initialize(scheduling="switching", V_limit=1e9, stiffness_ref=8.0)
    assert f.value("soft_switching") == 2  # bumpless is the default
    n = 600
    S = np.concatenate([np.full(100, 8.0), np.full(150, 22.0), np.full(150, 45.0), np.full(100, 12.0),
                        np.full(100, 33.0)])
    ref = -0.3 + 0.05 * np.sin(np.arange(n) * 0.05)
    th = ref + RNG.normal(0.0, 0.02, n)
    out = drive(f, {"stiffness_ref": S, "theta_ref": ref, "theta": th}, ["u", "active_index"])
    idx = np.array([eq21(eq4(s, cw=False)) for s in S])
    e = (ref - th) * DEG
    u_pid = np.array([pid_lfilter(TABLE3[i], e) for i in range(5)])
    alpha = math.exp(-3.0 * TS)
    jump, expect, u_prev = 0.0, np.empty(n), 0.0
    for k in range(n):
        j = idx[k] - 1
        if k > 0 and idx[k] != idx[k - 1]:
            jump = u_prev - u_pid[j, k]
        jump *= alpha
        if abs(jump) < 0.01:
            jump = 0.0
        expect[k] = u_pid[j, k] + jump
        u_prev = expect[k]
    np.testing.assert_allclose(out["u"], expect, rtol=0, atol=1e-9)  # u_pid + jump: rounding of a sum
    jumps = [k for k in range(1, n) if idx[k] != idx[k - 1]]
    assert len(jumps) == 4
    raw = max(abs(u_pid[idx[k] - 1, k] - u_pid[idx[k - 1] - 1, k - 1]) for k in jumps)
    assert max(abs(out["u"][k] - out["u"][k - 1]) for k in jumps) < 0.2 * raw  # no bump at a switch
