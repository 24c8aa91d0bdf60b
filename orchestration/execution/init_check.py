"""`cosim check --init`: instantiate and initialize every component as a run would,
take no step, free them. What an FMU refuses at the start (a parameter out of its
range, a binary with a missing symbol) is reported by the check, not the run."""

import tempfile

from ..errors import CosimError
from .algorithms import algorithm
from .execution import Execution


def fixed_step(info):
    """(step, what says so) for an FMU that takes only whole multiples of its own step:
    canHandleVariableCommunicationStepSize="false" with FMI 3 fixedInternalStepSize, or
    (FMI 2, which has no such attribute) with its DefaultExperiment stepSize; else None."""
    cs = info.md.coSimulation
    if cs.canHandleVariableCommunicationStepSize:
        return None
    fixed = getattr(cs, "fixedInternalStepSize", None)
    if fixed:
        return float(fixed), f"fixedInternalStepSize = {float(fixed):g} s"
    if "step" in info.default_experiment:
        return info.default_experiment["step"], f"DefaultExperiment stepSize = {info.default_experiment['step']:g} s"
    return None


def check_steps(plan):
    """The communication step against every FMU's metadata."""
    sim = plan.config.simulation
    for name, comp in plan.components.items():
        fixed = fixed_step(comp.info)
        if fixed is None:
            continue
        n = sim.step / fixed[0]
        if round(n) < 1 or abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise CosimError(str(sim.locs.get("step") or "[simulation] step"),
                             f"step = {sim.step:g} s is not a whole multiple of component '{name}''s own step: "
                             f"{comp.info.path.name} says canHandleVariableCommunicationStepSize=\"false\" and "
                             f"{fixed[1]}", f"use step = {max(1, round(n)) * fixed[0]:.10g} or another multiple")


def check_initialization(plan):
    """Raises the CosimError (a StepError for an FMU's refusal) a run would raise
    before its first step; returns None when every component initialized."""
    check_steps(plan)
    ex = Execution(plan)
    algo = algorithm(plan.config.simulation.algorithm)
    with tempfile.TemporaryDirectory(prefix="cosim-check-") as tmp:
        try:
            ex.instantiate(lambda: tmp)
            ex.prepare(algo.plan(plan))
            algo.initialize(ex)
        finally:
            ex.close(completed=False)
