"""Figures next to the sweep table, one PNG per kept metric:
- one numeric grid axis: metric vs parameter, a line per combination of the
  other (few-valued) grid axes (e.g. GAHAM and LS);
- two numeric grid axes: a heat map, one panel per combination of the others;
- random samples: a histogram of the metric, one per grid combination.
Failed runs are gaps (NaN). Nothing is drawn for more than two numeric axes."""

import itertools
import math
import re
from pathlib import Path

import numpy as np

MAX_GROUPS = 8


def _label(name, unit):
    return f"{name} [{unit}]" if unit else name


def _groups(rows, axes):
    keys = [a for a in axes]
    values = [sorted({r[k] for r in rows}, key=str) for k in keys]
    combos = list(itertools.product(*values)) if keys else [()]
    return keys, combos


def _subset(rows, keys, combo):
    return [r for r in rows if all(r[k] == v for k, v in zip(keys, combo))]


def _title(keys, combo):
    return ", ".join(f"{k} = {v}" for k, v in zip(keys, combo))


def write_plots(out_dir, spec, rows, info):
    """Returns the list of files written."""
    grid = [a for a in spec.grid if len(a.values) > 1]
    numeric = [a for a in grid if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a.values)]
    others = [a.target for a in grid if a not in numeric]
    if not rows or (not spec.random and not 1 <= len(numeric) <= 2):
        return []
    if spec.random:
        others = [a.target for a in grid]
    keys, combos = _groups(rows, others)
    if len(combos) > MAX_GROUPS:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    units = {p["name"]: p["unit"] for p in info["parameters"]}
    shown = info.get("metric_display_units", {})
    written = []
    for metric, unit in info["metrics"].items():
        unit, factor = shown.get(metric, (unit, 1.0))
        rows_m = [{**r, metric: r[metric] * factor} for r in rows]  # in the display unit (e.g. deg)
        if spec.random:
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            for combo in combos:
                x = np.array([r[metric] for r in _subset(rows_m, keys, combo)], dtype=float)
                x = x[np.isfinite(x)]
                if x.size:
                    ax.hist(x, bins=max(5, min(40, int(math.sqrt(x.size)) * 2)), histtype="step",
                            label=_title(keys, combo) or None)
            ax.set_xlabel(_label(metric, unit))
            ax.set_ylabel("runs")
            ax.set_title(f"{metric}: {spec.samples} samples, seed {spec.seed}")
            if keys:
                ax.legend(fontsize=7)
        elif len(numeric) == 1:
            a = numeric[0]
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            for combo in combos:
                sub = sorted(_subset(rows_m, keys, combo), key=lambda r: r[a.target])
                ax.plot([r[a.target] for r in sub], [r[metric] for r in sub], "o-", label=_title(keys, combo) or None)
            ax.set_xlabel(_label(a.target, units.get(a.target)))
            ax.set_ylabel(_label(metric, unit))
            ax.grid(True, alpha=0.3)
            if keys:
                ax.legend(fontsize=7)
        else:
            ax_x, ax_y = numeric
            xs, ys = sorted(set(ax_x.values)), sorted(set(ax_y.values))
            fig, axes = plt.subplots(1, len(combos), figsize=(5.2 * len(combos), 4.2), squeeze=False)
            grids = []
            for combo in combos:
                z = np.full((len(ys), len(xs)), np.nan)
                for r in _subset(rows_m, keys, combo):
                    z[ys.index(r[ax_y.target]), xs.index(r[ax_x.target])] = r[metric]
                grids.append(z)
            finite = [g[np.isfinite(g)] for g in grids]
            lo = min((f.min() for f in finite if f.size), default=0.0)
            hi = max((f.max() for f in finite if f.size), default=1.0)
            for ax, combo, z in zip(axes[0], combos, grids):
                im = ax.imshow(z, origin="lower", aspect="auto", vmin=lo, vmax=hi, cmap="viridis")
                ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])  # cells, whatever the spacing
                ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
                ax.set_xlabel(_label(ax_x.target, units.get(ax_x.target)))
                ax.set_ylabel(_label(ax_y.target, units.get(ax_y.target)))
                ax.set_title(_title(keys, combo) or metric, fontsize=9)
            fig.colorbar(im, ax=list(axes[0]), label=_label(metric, unit))
        if not (len(numeric) == 2 and not spec.random):
            fig.tight_layout()
        path = Path(out_dir) / f"sweep_{re.sub(r'[^A-Za-z0-9_.-]', '_', metric)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path.name)
    return written

