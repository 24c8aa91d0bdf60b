"""Figures of the tuning: gains over (dV, A_r) like the paper's Fig. 12, and
the 45 step responses."""

import numpy as np

from . import batch, cost
from .table import AR, DV


def fig12(path, gains, title):
    """gains: array (5, 9, 4). Four panels P, I, D, N over A_r, one line per dV,
    the 45 tuned points as circles (Fig. 12 shows them over the (dV, A_r) plane)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 8))
    names = ("P [V/deg]", "I [V/(deg s)]", "D [V s/deg]", "N [1/s]")
    A, V = np.meshgrid(AR, DV)
    for k, name in enumerate(names):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        ax.plot_wireframe(A, V, gains[:, :, k], color="k", linewidth=0.6)
        ax.scatter(A.ravel(), V.ravel(), gains[:, :, k].ravel(), color="r", s=14)
        ax.set_xlabel("A_r [deg]")
        ax.set_ylabel("dV [V]")
        ax.set_title(name)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def step_responses(path, results, title, corrected=False, anti_windup="none"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 5, figsize=(16, 6), sharex=True)
    for res in results:
        spec = batch.make_spec(res["dV"] - 1, res["A_r"], corrected=corrected, anti_windup=anti_windup,
                               reversal=cost.REVERSAL[res["cost_kind"]])
        t, r, th, u = batch.trace(spec, np.array(res["gains"]))
        col = res["dV"] - 1
        style = "-" if res["feasible"] else ":"
        axes[0, col].plot(t, th, style, lw=0.8)
        axes[0, col].plot(t, r, "k--", lw=0.4)
        axes[1, col].plot(t, u, style, lw=0.6)
        axes[0, col].set_title(f"dV = {res['dV']} V")
    axes[0, 0].set_ylabel("theta [deg]")
    axes[1, 0].set_ylabel("u [V]")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title + " (dotted: infeasible point)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
