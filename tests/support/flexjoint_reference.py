"""The thesis's flexible joint, eqs. (2.0.8)-(2.0.12), written with numpy and
integrated by scipy: the reference of the FlexibleJoint tests (both interfaces)."""
import math

import numpy as np
from scipy.integrate import solve_ivp

H = 0.012
DEFAULTS = dict(M=5.0575, B=0.5, m=7.0, g=9.81, L=0.85, c=(30.0, 0.0, 2200.0, 0.0))


def thesis_rhs(par, tau):
    """Eqs. (2.0.8)-(2.0.12) with K(phi) = sum c_i phi^i and viscous friction."""
    M, B, m, g, L, c = (par[k] for k in ("M", "B", "m", "g", "L", "c"))
    d_link, d_motor = par.get("d_link", 0.0), par.get("d_motor", 0.0)

    def f(t, x):
        q, qd, th, thd, te = x
        K = np.polynomial.polynomial.polyval(q - th, c)
        return [qd, (-m * g * L * math.sin(q) - te - d_link * qd) / M, thd,
                (te + tau(t) - d_motor * thd) / B, K * (qd - thd)]
    return f


def reference(par, x0, tau_of_step, n_steps, h=H):
    """The same held-input experiment, one solve_ivp per communication step."""
    x = np.array(x0, float)
    out = [x.copy()]
    for k in range(n_steps):
        u = tau_of_step(k)
        sol = solve_ivp(thesis_rhs(par, lambda t: u), (k * h, (k + 1) * h), x,
                        method="DOP853", rtol=1e-13, atol=1e-14)
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


