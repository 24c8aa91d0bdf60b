"""Genetic tuning of the 45 GAHAM gain sets (paper section 4.2) with
scipy.optimize.differential_evolution: population 30 (a Latin-hypercube
initial population of exactly 30), at most 100 generations, no gradient
polish, a fixed seed per point. Each generation is one call into the C batch
evaluator (vectorized); the 45 independent points run in parallel, as Dask
tasks (a LocalCluster, or a cluster given by --scheduler)."""

import time

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from . import batch, cost, robust
from .table import grid

POPSIZE = 30
MAXITER = 100
# The robust cost runs 14 loops per candidate: a smaller search keeps `make tune`
# near a minute on 2 cores; 30 x 100 gives the same table to ~1 % in RMSE (README.md).
ROBUST_POPSIZE = 20
ROBUST_MAXITER = 60
# With the static inverse a sample costs 1.7x (its Newton steps); 30 generations keep `make
# tune` under a minute and end where 60 do (mean robust cost 19.13 against 19.11).
ROBUST_MAXITER_INVERSE = 30


def robust_maxiter(inverse):
    """The robust tuning's generations for the controller with or without the static inverse."""
    return ROBUST_MAXITER_INVERSE if inverse else ROBUST_MAXITER


def tune_point(job):
    """job: dict(model, A_r, kind, seed, corrected, anti_windup). Returns a result dict."""
    t0 = time.perf_counter()
    if job["kind"] == "robust":
        return robust_point(job, t0)
    spec = batch.make_spec(job["model"], job["A_r"], corrected=job["corrected"],
                           anti_windup=job["anti_windup"], reversal=cost.REVERSAL[job["kind"]],
                           coeffs=job.get("coeffs"))
    bounds = cost.bounds_list()
    lo, hi = np.array(bounds).T

    def fitness(x):  # x: (4, S), vectorized
        return cost.combine(job["kind"], batch.evaluate(spec, x.T))

    init = qmc.scale(qmc.LatinHypercube(d=4, rng=job["seed"]).random(job.get("popsize", POPSIZE)), lo, hi)
    res = differential_evolution(fitness, bounds, init=init, maxiter=job.get("maxiter", MAXITER),
                                 polish=False, vectorized=True, updating="deferred", tol=0.0,
                                 rng=job["seed"])
    m = batch.evaluate(spec, res.x)[0]
    t, r, th, u = batch.trace(spec, res.x)
    return {"dV": job["model"] + 1, "A_r": job["A_r"], "cost_kind": job["kind"], "gains": res.x.tolist(),
            "cost": float(res.fun), "metrics": dict(zip(batch.METRIC_NAMES, map(float, m))),
            "cost_literal": float(cost.combine("literal", m[None])[0]),
            "cost_smooth": float(cost.combine("smooth", m[None])[0]),
            "feasible": cost.feasible(m, job["A_r"]),
            "rise_time": cost.rise_time(t[:len(t) // (2 if spec.reversal else 1)], job["A_r"], th),
            "generations": int(res.nit), "evaluations": int(res.nfev),
            "seconds": time.perf_counter() - t0}


def robust_point(job, t0):
    """One grid point with the robust cost (robust.py): the same search, the
    fitness summed over the uncertainty set plus the margin penalty."""
    bounds = robust.bounds_list(job.get("inverse", False))
    lo, hi = np.array(bounds).T
    init = qmc.scale(qmc.LatinHypercube(d=4, rng=job["seed"]).random(job.get("popsize", POPSIZE)), lo, hi)
    res = differential_evolution(robust.fitness(job), bounds, init=init, maxiter=job.get("maxiter", MAXITER),
                                 polish=False, vectorized=True, updating="deferred", tol=0.0,
                                 rng=job["seed"])
    d = robust.describe(job, res.x)
    gs = d["members"]["gs/pub/own/ref2"]
    feasible = gs["ss_err"] <= cost.SS_FEASIBLE and any(
        v is not None and v["stable"] for v in d["margins"].values())
    d["unsettled"] = [n for n, m in d["members"].items() if m["ss_err"] > cost.SS_FEASIBLE]
    return {"dV": job["model"] + 1, "A_r": job["A_r"], "cost_kind": "robust", "gains": res.x.tolist(),
            "cost": float(res.fun), "metrics": gs, "robust": d, "on_bounds": robust.on_bounds(res.x, inverse=job.get("inverse", False)),
            "feasible": bool(feasible), "generations": int(res.nit), "evaluations": int(res.nfev),
            "seconds": time.perf_counter() - t0}


def jobs(kind, seed, corrected=False, anti_windup="none", maxiter=MAXITER, popsize=POPSIZE,
         combination="mean", coeffs=None, inverse=None):
    inverse = robust.INVERSE and coeffs is None if inverse is None else inverse
    out = []
    for n, (dv, ar) in enumerate(grid()):
        out.append({"model": dv - 1, "A_r": float(ar), "kind": kind, "seed": seed + n,
                    "corrected": corrected, "anti_windup": anti_windup, "maxiter": maxiter,
                    "popsize": popsize, "combination": combination, "coeffs": coeffs, "inverse": inverse})
    return out


def run_jobs(job_list, workers=2, scheduler=None):
    """Results in job order. workers = 1 (and no scheduler) runs in this
    process; else the points are Dask tasks, on a LocalCluster of `workers`
    processes or on the cluster at scheduler ("tcp://HOST:PORT", whose
    workers run this project's environment and build the batch library there
    if they lack it). Each point has its own seed, so where it runs changes
    nothing in its result."""
    batch.build()  # once, before the workers load it
    if workers <= 1 and not scheduler:
        return [tune_point(j) for j in job_list]
    from ...sweep.cluster import open_client

    with open_client(workers, scheduler) as (client, _):
        futures = client.map(tune_point, job_list, pure=False,
                             key=[f"cosim-tune-{j['kind']}-{j['seed']}-{n}" for n, j in enumerate(job_list)])
        return client.gather(futures)
