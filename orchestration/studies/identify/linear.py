"""Linear models of the same PRBS records (the paper's eq. 5 counterpart): a discrete
transfer function B(q)/A(q) of orders (na, nb) with one sample delay, fitted to the
simulated (output-error) response by scipy.optimize.least_squares from an ARX start,
simulated by scipy.signal.lfilter; its poles by python-control for the report. Same validation as the Hammerstein models: free-run RMSE on the other record."""

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from .hammerstein import _records, rmse

TS = 0.012


@dataclass
class LinearModel:
    b: np.ndarray   # b1..b_nb (q^-1 .. q^-nb)
    a: np.ndarray   # a1..a_na (A = 1 + a1 q^-1 + ...)

    def simulate(self, u, y0):
        """Free run; the model's deviation from the measured start value y0[0]."""
        num = np.concatenate([[0.0], self.b])
        den = np.concatenate([[1.0], self.a])
        du = np.asarray(u, float)
        return y0[0] + lfilter(num, den, du)

    def transfer_function(self):
        """The model as a python-control discrete transfer function (dt = 12 ms)."""
        return control.tf(np.concatenate([[0.0], self.b]), np.concatenate([[1.0], self.a]), TS)

    def poles(self):
        return control.poles(self.transfer_function())


def _arx(u, y, na, nb):
    n = len(y)
    k0 = max(na, nb)
    cols = [-y[k0 - i:n - i] for i in range(1, na + 1)] + [u[k0 - i:n - i] for i in range(1, nb + 1)]
    theta, *_ = np.linalg.lstsq(np.column_stack(cols), y[k0:], rcond=None)
    return theta[na:], theta[:na]


def fit(u, y, na=3, nb=3):
    """Output-error fit over one record or several (lists of arrays)."""
    recs = _records(u, y)
    b0, a0 = _arx(*recs[0], na, nb)

    def residual(z):
        m = LinearModel(z[:nb], z[nb:])
        with np.errstate(over="ignore", invalid="ignore"):
            e = np.concatenate([m.simulate(a, b) - b for a, b in recs])
        return np.where(np.isfinite(e), e, 1e6)

    sol = least_squares(residual, np.concatenate([b0, a0]), method="lm", max_nfev=4000)
    return LinearModel(sol.x[:nb].copy(), sol.x[nb:].copy())


def validation_rmse(model, u_val, y_val):
    """As hammerstein.validation_rmse."""
    recs = _records(u_val, y_val)
    sims = [model.simulate(a, b) for a, b in recs]
    if not all(np.all(np.isfinite(s)) for s in sims):
        return np.inf, sims
    return rmse(np.concatenate(sims), np.concatenate([b for _, b in recs])), sims
