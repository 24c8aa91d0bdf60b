"""Least-squares Hammerstein models (paper eqs. 10-19), at the 12 ms sample time, y in
degrees and u in volts:

    y(t) = -a1 y(t-1) - ... - a_ma y(t-ma) + r1 u(t-1) + r2 u(t-1)^2 + ... + rp u(t-1)^p

(d = 0, r0 = 0, m_b = 1, b1 = 1 as the paper). The regressor rows are eq. (15)'s
psi(t) = [-y(t-1) ... -y(t-ma) | u(t-1) ... u(t-1)^p]; theta = argmin |Y - Psi theta|^2,
eq. (19), solved by numpy's least squares (an SVD, the Moore-Penrose inverse of the
paper without forming Psi^T Psi). Models are judged as the paper judged them: simulated
freely from the measured start over a separate validation record."""

from dataclasses import dataclass

import numpy as np

MA_RANGE = (1, 2, 3, 4, 5, 6)
P_RANGE = (1, 2, 3, 4, 5)


@dataclass
class HammersteinModel:
    a: np.ndarray  # a1..a_ma
    r: np.ndarray  # r1..r_p

    @property
    def ma(self):
        return len(self.a)

    @property
    def p(self):
        return len(self.r)

    def simulate(self, u, y0):
        """Free run over input u (V) from the measured start y0 (its first ma values)."""
        ma = self.ma
        n = len(u)
        y = np.empty(n)
        y[:ma] = y0[:ma]
        powers = np.vander(u, self.p + 1, increasing=True)[:, 1:] @ self.r
        for t in range(ma, n):
            y[t] = -np.dot(self.a, y[t - ma:t][::-1]) + powers[t - 1]
        return y


def regressors(u, y, ma, p):
    """(Psi, Y) of eqs. (15)-(16) for t = ma .. N-1."""
    n = len(y)
    lagged = np.column_stack([-y[ma - i:n - i] for i in range(1, ma + 1)])
    powers = np.column_stack([u[ma - 1:n - 1] ** j for j in range(1, p + 1)])
    return np.hstack([lagged, powers]), y[ma:]


def _records(u, y):
    """One record (arrays) or several (lists of arrays) as a list of (u, y)."""
    if isinstance(u, (list, tuple)):
        return [(np.asarray(a, float), np.asarray(b, float)) for a, b in zip(u, y)]
    return [(np.asarray(u, float), np.asarray(y, float))]


def fit(u, y, ma=3, p=3, iv_passes=0):
    """LS estimate, eq. (19), from one record or several (their regressor rows stacked).

    iv_passes > 0 refines it by instrumental variables: measurement noise on y enters the
    lagged-output columns of Psi and biases plain LS (errors in the variables); the
    instruments are the same columns built from the current model's noise-free free run
    under the measured input, theta = (Z^T Psi)^-1 Z^T Y, repeated iv_passes times."""
    recs = _records(u, y)
    parts = [regressors(a, b, ma, p) for a, b in recs]
    psi = np.vstack([q[0] for q in parts])
    Y = np.concatenate([q[1] for q in parts])
    theta, *_ = np.linalg.lstsq(psi, Y, rcond=None)
    model = HammersteinModel(theta[:ma].copy(), theta[ma:].copy())
    for _ in range(iv_passes):
        with np.errstate(over="ignore", invalid="ignore"):
            sims = [model.simulate(a, b) for a, b in recs]
        if not all(np.all(np.isfinite(s_)) and np.abs(s_).max() < 1e12 for s_ in sims):
            break  # an unstable first estimate cannot make instruments: keep what we have
        Z = np.vstack([regressors(a, s_, ma, p)[0] for (a, _), s_ in zip(recs, sims)])
        theta = np.linalg.solve(Z.T @ psi, Z.T @ Y)
        model = HammersteinModel(theta[:ma].copy(), theta[ma:].copy())
    return model


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def fit_percent(y, y_model):
    """The normalized fit of system identification tools: 100 (1 - |y - y_m| / |y - mean y|)."""
    y = np.asarray(y)
    return float(100.0 * (1.0 - np.linalg.norm(y - y_model) / np.linalg.norm(y - y.mean())))


def validation_rmse(model, u_val, y_val):
    """Free-run RMSE over one validation record or several (all their samples), and the
    simulated outputs."""
    recs = _records(u_val, y_val)
    with np.errstate(over="ignore", invalid="ignore"):
        sims = [model.simulate(a, b) for a, b in recs]
    if not all(np.all(np.isfinite(s)) for s in sims):
        return np.inf, sims
    return rmse(np.concatenate(sims), np.concatenate([b for _, b in recs])), sims


def order_search(u_id, y_id, u_val, y_val, ma_range=MA_RANGE, p_range=P_RANGE, iv_passes=0):
    """Every (ma, p): fitted on the identification record(s), scored by the free-run RMSE
    on the validation record(s). Returns (best (ma, p), {(ma, p): rmse})."""
    scores = {}
    for ma in ma_range:
        for p in p_range:
            with np.errstate(over="ignore", invalid="ignore"):
                model = fit(u_id, y_id, ma, p, iv_passes)
                scores[(ma, p)] = validation_rmse(model, u_val, y_val)[0]
    best = min(scores, key=scores.get)
    return best, scores
