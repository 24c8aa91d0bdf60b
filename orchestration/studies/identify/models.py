"""Per voltage difference: the Hammerstein order search, the paper-form (m_a = p = 3)
model, the linear model of the same records, and the Table 2 figures."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import CosimError
from . import hammerstein, linear
from .logs import check_dv, read_log


@dataclass
class DvResult:
    dV: float
    ident: list
    valid: list
    best_order: tuple
    scores: dict
    best: hammerstein.HammersteinModel
    paper_form: hammerstein.HammersteinModel
    linear: linear.LinearModel
    rmse_ham: float
    rmse_ham33: float
    rmse_lin: float
    fit_ham: float
    fit_lin: float
    sims: dict = field(default_factory=dict)

    @property
    def improvement(self):
        return 100.0 * (1.0 - self.rmse_ham / self.rmse_lin)


def find_logs(folder, dV):
    """The identification and validation logs of one dV in a folder (names as `cosim
    identify` writes them: prbs_dV<dV>_ident<k>.csv, prbs_dV<dV>_valid<k>.csv)."""
    folder = Path(folder)
    ident = sorted(folder.glob(f"prbs_dV{dV:g}_ident*.csv"))
    valid = sorted(folder.glob(f"prbs_dV{dV:g}_valid*.csv"))
    if not ident or not valid:
        have = sorted(p.name for p in folder.glob("prbs_dV*_*.csv"))
        raise CosimError(str(folder), f"no {'identification' if not ident else 'validation'} log for"
                         f" dV = {dV:g} V (expected prbs_dV{dV:g}_{'ident' if not ident else 'valid'}<k>.csv)",
                         f"logs there: {', '.join(have) or 'none'}; identify only the dV you logged (--dv)")
    return ident, valid


def identify_dv(dV, ident_paths, valid_paths, iv_passes=0):
    ident = [read_log(p) for p in ident_paths]
    valid = [read_log(p) for p in valid_paths]
    for log in ident + valid:
        check_dv(log, dV)
    U = [g.u for g in ident]
    Y = [g.theta_deg for g in ident]
    Uv = [g.u for g in valid]
    Yv = [g.theta_deg for g in valid]
    order, scores = hammerstein.order_search(U, Y, Uv, Yv, iv_passes=iv_passes)
    best = hammerstein.fit(U, Y, *order, iv_passes=iv_passes)
    paper = hammerstein.fit(U, Y, 3, 3, iv_passes=iv_passes)
    lin = linear.fit(U, Y)
    r_best, s_best = hammerstein.validation_rmse(best, Uv, Yv)
    r33, _ = hammerstein.validation_rmse(paper, Uv, Yv)
    r_lin, s_lin = linear.validation_rmse(lin, Uv, Yv)
    y_all = np.concatenate(Yv)
    fit_h = hammerstein.fit_percent(y_all, np.concatenate(s_best))
    fit_l = hammerstein.fit_percent(y_all, np.concatenate(s_lin))
    return DvResult(dV, ident_paths, valid_paths, order, scores, best, paper, lin, r_best, r33, r_lin,
                    fit_h, fit_l, {"t": valid[0].time, "y": Yv[0], "ham": s_best[0], "lin": s_lin[0]})


def write_parameter_set(path, results, header=()):
    """The m_a = p = 3 models as the AVSAPlant FMU's hammerstein_file reads them: one row
    'dV a1 a2 a3 r1 r2 r3' per voltage difference (deg and V, 12 ms)."""
    path = Path(path)
    lines = [f"# {h}" for h in header]
    lines.append("# dV[V]  a1  a2  a3  r1[deg/V]  r2[deg/V^2]  r3[deg/V^3]")
    for r in results:
        m = r.paper_form
        lines.append(f"{r.dV:g} " + " ".join(repr(float(x)) for x in (*m.a, *m.r)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_parameter_set(path):
    """The 30 values (a1 a2 a3 r1 r2 r3 for dV = 1..5) of a parameter-set file, checked
    as the FMU checks it."""
    rows = {}
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise CosimError(str(path), f"cannot read the parameter set: {e.strerror}",
                         "give the hammerstein_models.txt `cosim identify` wrote")
    for k, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            v = [float(x) for x in line.split()]
        except ValueError:
            v = []
        if len(v) != 7 or v[0] not in (1, 2, 3, 4, 5) or v[0] in rows:
            raise CosimError(f"{path}:{k}", "expected 'dV a1 a2 a3 r1 r2 r3' with dV one of 1..5, once each",
                             "write the file with `cosim identify`")
        rows[int(v[0])] = v[1:]
    missing = [d for d in (1, 2, 3, 4, 5) if d not in rows]
    if missing:
        raise CosimError(str(path), f"no row for dV = {missing[0]} V", "the tuning needs all five models")
    return [x for d in (1, 2, 3, 4, 5) for x in rows[d]]


def plot_validation(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(8, 2.2 * len(results)), sharex=True)
    for ax, r in zip(np.atleast_1d(axes), results):
        s = r.sims
        ax.plot(s["t"], s["y"], "k-", lw=1, label="rig (encoder)")
        ax.plot(s["t"], s["ham"], "-", color="tab:green", lw=1,
                label=f"Hammerstein m_a={r.best_order[0]} p={r.best_order[1]}")
        ax.plot(s["t"], s["lin"], "-", color="tab:orange", lw=1, label="linear")
        ax.set_ylabel(f"dV={r.dV:g} V\n(deg)")
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.suptitle("Validation records: measured and simulated link position")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
