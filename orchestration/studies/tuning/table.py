"""The GAHAM gain table file the PIDScheduler FMU reads (gain_table.c):
rows 'dV A_r P I D N' in V, deg, V/deg, V/(deg s), V s/deg, 1/s."""

from pathlib import Path

import numpy as np

DV = (1, 2, 3, 4, 5)
AR = (10, 20, 30, 40, 50, 60, 70, 80, 90)


def grid():
    """The 45 points (dV, A_r) in file order."""
    return [(dv, ar) for dv in DV for ar in AR]


def write(path, rows, header_lines=(), unit="V"):
    """rows: [(dV, A_r, P, I, D, N, comment)]; unit: what the PID's output is in (V, or deg of
    eq. 10's static output with the static inverse)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"# {h}" for h in header_lines]
    lines.append(f"# dV[V] A_r[deg]  P[{unit}/deg]  I[{unit}/(deg s)]  D[{unit} s/deg]  N[1/s]")
    for dv, ar, p, i, d, n, comment in rows:
        lines.append(f"{dv:g} {ar:g} {p!r} {i!r} {d!r} {n!r}" + (f"  # {comment}" if comment else ""))
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tmp.replace(path)


def read(path):
    """-> array (5, 9, 4) of P, I, D, N indexed [dV-1, A_r/10-1]."""
    out = np.full((len(DV), len(AR), 4), np.nan)
    for lineno, line in enumerate(Path(path).read_text().splitlines(), 1):
        text = line.split("#", 1)[0].split()
        if not text:
            continue
        if len(text) != 6:
            raise ValueError(f"{path}:{lineno}: expected 6 numbers 'dV A_r P I D N', got {len(text)}")
        v = [float(x) for x in text]
        out[DV.index(int(round(v[0]))), AR.index(int(round(v[1])))] = v[2:]
    if np.isnan(out).any():
        raise ValueError(f"{path}: not all 45 grid points are present")
    return out
