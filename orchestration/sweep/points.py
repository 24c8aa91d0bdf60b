"""The runs of a sweep: the grid's cartesian product (first axis slowest),
times the random samples (sample index fastest) when there are both.

Random draws: one numpy Generator (PCG64) seeded with [random].seed; each
parameter, in file order, draws all its samples at once. So the same file
gives the same runs on any machine, and adding samples keeps the earlier
draws of the first parameter only (each parameter draws after the previous)."""

import hashlib
import itertools
import json
import math

import numpy as np

from ..errors import CosimError


def draw(spec):
    """{target: [value per sample]} for the random axes."""
    rng = np.random.default_rng(spec.seed)
    out = {}
    for a in spec.random:
        n = spec.samples
        if a.distribution == "uniform":
            x = rng.uniform(a.args["low"], a.args["high"], n)
        elif a.distribution == "normal":
            x = rng.normal(a.args["mean"], a.args["std"], n)
        else:  # log-uniform
            x = np.exp(rng.uniform(math.log(a.args["low"]), math.log(a.args["high"]), n))
        if not np.all(np.isfinite(x)):  # a normal of huge mean or std
            raise CosimError(str(a.loc), f"'{a.target}': the {a.distribution} distribution drew a value that is "
                                         "not a finite number", "give a smaller mean and std")
        out[a.target] = [float(v) for v in x]
    return out


def runs(spec):
    """[{target: value}] in run order (run id = index)."""
    grid = list(itertools.product(*(a.values for a in spec.grid))) if spec.grid else [()]
    samples = draw(spec)
    n_samples = spec.samples if spec.random else 1
    out = []
    for g in grid:
        for s in range(n_samples):
            point = {a.target: v for a, v in zip(spec.grid, g)}
            point.update({a.target: samples[a.target][s] for a in spec.random})
            out.append(point)
    return out


def overrides(spec, point):
    """What a run sets on the config: [(target, value)], values with their unit."""
    units = {a.target: a.unit for a in spec.axes}
    out = []
    for target, value in point.items():
        unit = units[target]
        out.append((target, {"value": value, "unit": unit} if unit else value))
    return out


def digest(spec, config_digest, points):
    """A name for this set of runs: changes when the config, the fixed values
    or any run's parameters change (resume refuses a different sweep)."""
    h = hashlib.sha256(config_digest.encode())
    h.update(json.dumps([[t, repr(v)] for t, v, _ in spec.fixed]).encode())
    h.update(json.dumps([[a.target, a.unit] for a in spec.axes]).encode())
    for p in points:
        h.update(json.dumps({k: repr(v) for k, v in p.items()}).encode())
    return h.hexdigest()[:16]
