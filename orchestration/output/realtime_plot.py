"""The figure of a real-time run (`cosim run --realtime`): each macro step's
lateness against its wall-clock deadline, and for each HIL proxy the bytes its
exchanges put on the wire and the replies it missed, step by step."""
from pathlib import Path

import numpy as np

FILE = "realtime.png"


def write_realtime_plot(out_dir, realtime):
    """Write realtime.png from the run report's real-time section; returns its
    name, or None when the run made no step."""
    lateness = np.asarray(realtime.get("lateness_per_step_s", []), dtype=float)
    if lateness.size == 0:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    links = realtime.get("hil", {})
    fig, axes = plt.subplots(1 + bool(links), 1, figsize=(7.0, 5.2 if links else 3.2), sharex=True,
                             squeeze=False)
    steps = np.arange(1, lateness.size + 1)
    ax = axes[0][0]
    ax.plot(steps, lateness * 1e3, lw=0.6)
    ax.axhline(realtime["step_s"] * 1e3, color="r", lw=0.6, ls="--", label="one step")
    ax.set_ylabel("lateness (ms)")
    ax.set_title(f"real time at {realtime['step_s'] * 1e3:g} ms: {realtime['overruns']} overruns"
                 f" of {realtime['steps']} steps")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    if links:
        ax = axes[1][0]
        for name, link in links.items():
            wire = np.asarray(link["wire_bytes_per_step_list"], dtype=float)
            ax.plot(steps[:wire.size], wire, lw=0.6,
                    label=f"{name}: {link['missed_replies']} missed replies")
            missed = np.flatnonzero(np.asarray(link["missed_per_step"]) > 0)
            if missed.size:
                ax.plot(steps[missed], wire[missed], "rx", ms=4)
        ax.set_ylabel("wire bytes per step")
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    axes[-1][0].set_xlabel("macro step")
    fig.tight_layout()
    fig.savefig(Path(out_dir) / FILE, dpi=110)
    plt.close(fig)
    return FILE
