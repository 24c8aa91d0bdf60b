"""`cosim check --init`: instantiate and initialize every component as a run would,
take no step, free them. What an FMU refuses at the start (a parameter out of its
range, a binary with a missing symbol) is reported by the check, not the run."""

import tempfile

from .algorithms import algorithm
from .execution import Execution


def check_initialization(plan):
    """Raises the CosimError (a StepError for an FMU's refusal) a run would raise
    before its first step; returns None when every component initialized."""
    ex = Execution(plan)
    algo = algorithm(plan.config.simulation.algorithm)
    with tempfile.TemporaryDirectory(prefix="cosim-check-") as tmp:
        try:
            ex.instantiate(lambda: tmp)
            ex.prepare(algo.plan(plan))
            algo.initialize(ex)
        finally:
            ex.close(completed=False)
