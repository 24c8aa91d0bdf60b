"""What the page needs to know about a run's columns, as plain JSON (it
crosses to the server process): names, display units and the affine map to
them, plot groups, the real-time settings; and the map itself."""

import numpy as np

from ..output.plots import figure_groups

WIDE = {"i": np.int64, "u": np.uint64}  # 64-bit integer columns, kept as their bits


def make_meta(title, names, units, displays, plot_configs, scaled=(), kinds=None, realtime=None):
    """names/units: the numeric recorded columns without time (SI units);
    displays: name -> (display unit, factor, offset); scaled: the recorder's
    (column, gain, offset) of connected inputs (applied before the display
    unit); kinds: the recorder's kinds, time first."""
    gain = {col: (g, o) for col, g, o in scaled}
    shown, a, b = [], [], []
    for j, (name, unit) in enumerate(zip(names, units)):
        du, f, o = displays.get(name) or (unit, 1.0, 0.0)
        g, off = gain.get(j + 1, (1.0, 0.0))
        shown.append(du or "")
        a.append(g * f)
        b.append(off * f + o)
    known = set(names)
    groups = []
    for _, gtitle, ylabel, gnames, subplots in figure_groups(list(names), plot_configs):
        gnames = [n for n in gnames if n in known]
        if gnames:
            groups.append((gtitle, ylabel, gnames, subplots))
    return {"title": title, "names": list(names), "units": shown, "a": a, "b": b,
            "wide": [(j, k) for j, k in enumerate(kinds or ()) if k in WIDE],
            "groups": groups, "realtime": realtime,
            "missed": [n for n in names if n.endswith(".missed_total")]}


def to_display(rows, meta):
    """Raw rows (time first, 64-bit integers as bits) -> display units."""
    rows = np.array(rows, dtype=np.float64)
    for j, kind in meta["wide"]:
        rows[:, j] = np.ascontiguousarray(rows[:, j]).view(WIDE[kind]).astype(np.float64)
    if rows.shape[1] > 1:
        rows[:, 1:] *= np.asarray(meta["a"])
        rows[:, 1:] += np.asarray(meta["b"])
    return rows


def decimate(t, columns, i0, i1, buckets=2000):
    """Row numbers in [i0, i1) that keep the shape of every column: the min
    and the max of each of `buckets` equal slices (and both ends); all rows
    when there are few. The full data shows again on zoom."""
    n = i1 - i0
    if n <= 2 * buckets:
        return np.arange(i0, i1)
    size = n // buckets
    m = size * buckets
    base = i0 + np.arange(buckets) * size
    keep = [np.array([i0, i1 - 1]), np.arange(i0 + m, i1)]
    for y in columns:
        seg = y[i0:i0 + m].reshape(buckets, size)
        keep.append(base + seg.argmin(axis=1))  # a NaN in a slice is kept: it shows as a gap
        keep.append(base + seg.argmax(axis=1))
    return np.unique(np.concatenate(keep))
