"""Fit the pairs (phi(t), K_hat(t)) of a thesis-loop run to a polynomial K(phi)
by least squares (thesis ch. 4: the scalar estimate K_hat(t) is fitted afterwards)
and report the coefficients against the true ones.

API:  fit_stiffness(phi, K_hat, degree=2, t=None, t_min=0.0) -> StiffnessFit
      compare(fit, true_coeffs) -> rows (coefficient, fitted, true, relative error)
CLI:  python -m orchestration.studies.stiffness_fit results/run.csv \
          [--phi plant.phi] [--k controller.K_hat] [--degree 2] [--t-min 1.0] \
          [--true 30,0,2200] [--terms 0,2]
The CSV is the master's: a header row of names, a row of units, then numbers
(time in the first column).
"""
import argparse
import csv
import sys
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

THESIS_TRUE = (30.0, 0.0, 2200.0)      # K_t(phi) = 2200 phi^2 + 30 (thesis 4.1)
THESIS_FITTED = (28.13, 0.0, 1810.0)   # the thesis's result, 1810 phi^2 + 28.13


@dataclass
class StiffnessFit:
    coeffs: np.ndarray  # c0, c1, ... of K(phi) = sum c_i phi^i (N.m/rad^(i+1))
    terms: tuple        # the powers of phi that were fitted (others are 0)
    phi_range: tuple    # (min, max) of the deformation used
    n_points: int
    rms_residual: float  # N.m/rad

    def __call__(self, phi):
        return P.polyval(phi, self.coeffs)


def fit_stiffness(phi, k_hat, degree=2, t=None, t_min=0.0, terms=None):
    """Least-squares K(phi) through the pairs; only the samples with t >= t_min
    when t is given (the first part of a run is the estimator's transient).
    terms: the powers to fit, e.g. (0, 2) for c0 + c2 phi^2 as in the thesis;
    default all of 0..degree."""
    phi = np.asarray(phi, dtype=float)
    k_hat = np.asarray(k_hat, dtype=float)
    if phi.shape != k_hat.shape or phi.ndim != 1:
        raise ValueError(f"phi and K_hat must be 1-D and of one length, got {phi.shape} and {k_hat.shape}")
    keep = np.isfinite(phi) & np.isfinite(k_hat)
    if t is not None:
        keep &= np.asarray(t, dtype=float) >= t_min
    terms = tuple(range(degree + 1)) if terms is None else tuple(sorted(set(terms)))
    if keep.sum() <= len(terms):
        raise ValueError(f"{keep.sum()} usable samples for {len(terms)} coefficients: "
                         "the run is too short or t_min too late")
    x, y = phi[keep], k_hat[keep]
    if terms == tuple(range(len(terms))):
        coeffs = P.polyfit(x, y, len(terms) - 1)
    else:
        basis = np.stack([x ** i for i in terms], axis=1)
        sol, *_ = np.linalg.lstsq(basis, y, rcond=None)
        coeffs = np.zeros(max(terms) + 1)
        coeffs[list(terms)] = sol
    resid = y - P.polyval(x, coeffs)
    return StiffnessFit(np.asarray(coeffs), terms, (float(x.min()), float(x.max())), int(x.size),
                        float(np.sqrt(np.mean(resid ** 2))))


def compare(fit, true_coeffs):
    """(index, fitted, true, relative error or None where the true one is 0)."""
    n = max(len(fit.coeffs), len(true_coeffs))
    c = np.zeros(n)
    c[:len(fit.coeffs)] = fit.coeffs
    ct = np.zeros(n)
    ct[:len(true_coeffs)] = true_coeffs
    return [(i, c[i], ct[i], (c[i] - ct[i]) / ct[i] if ct[i] != 0 else None) for i in range(n)]


def read_csv_columns(path, names):
    """Columns of a master CSV by name (row 1 names, row 2 units)."""
    with open(path, newline="") as f:
        rows = csv.reader(f)
        try:
            header = next(rows)
            next(rows)
        except StopIteration:
            raise ValueError(f"{path}: needs a row of names and a row of units") from None
        missing = [n for n in names if n not in header]
        if missing:
            raise ValueError(f"{path}: no column {missing}; columns are {header} "
                             "(choose with --phi / --k)")
        idx = [header.index(n) for n in names]
        data = [[float(r[i]) for i in idx] for r in rows if r]
    return [np.array(col) for col in zip(*data)] if data else [np.array([]) for _ in names]


def report(fit, true_coeffs=THESIS_TRUE, thesis=THESIS_FITTED):
    lines = [f"K(phi) fitted to {fit.n_points} samples, phi in [{fit.phi_range[0]:.3f}, "
             f"{fit.phi_range[1]:.3f}] rad, rms residual {fit.rms_residual:.3g} N.m/rad",
             f"{'coef':>5} {'fitted':>12} {'true':>12} {'error':>9} {'thesis':>10} {'error':>9}"]
    th = compare(fit, thesis)
    for (i, c, ct, rel), (_, _, cth, rel_th) in zip(compare(fit, true_coeffs), th):
        true_rel = (cth - ct) / ct if ct != 0 else None
        fmt = lambda r: "" if r is None else f"{100 * r:+.1f}%"
        lines.append(f"{'c' + str(i):>5} {c:12.4g} {ct:12.4g} {fmt(rel):>9} {cth:10.4g} {fmt(true_rel):>9}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="results CSV of a run (names row, units row, numbers)")
    ap.add_argument("--phi", default="plant.phi", help="column of the deformation (rad)")
    ap.add_argument("--k", default="controller.K_hat", help="column of the stiffness estimate")
    ap.add_argument("--time", default="time", help="column of the time (for --t-min)")
    ap.add_argument("--degree", type=int, default=2)
    ap.add_argument("--terms", default=None, help="powers to fit, e.g. 0,2 (default 0..degree)")
    ap.add_argument("--t-min", type=float, default=0.0, help="ignore samples before this time (s)")
    ap.add_argument("--true", default=",".join(str(c) for c in THESIS_TRUE),
                    help="true coefficients c0,c1,... (default the thesis's 30,0,2200)")
    args = ap.parse_args(argv)
    try:
        t, phi, k = read_csv_columns(args.csv, [args.time, args.phi, args.k])
        terms = None if args.terms is None else [int(s) for s in args.terms.split(",")]
        fit = fit_stiffness(phi, k, args.degree, t=t, t_min=args.t_min, terms=terms)
        true = [float(s) for s in args.true.split(",")]
    except (OSError, ValueError) as exc:
        print(f"stiffness_fit: {exc}", file=sys.stderr)
        return 2
    print(report(fit, true))
    return 0


if __name__ == "__main__":
    sys.exit(main())
