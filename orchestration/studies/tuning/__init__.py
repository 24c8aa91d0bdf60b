"""Genetic tuning of the PIDScheduler's 45 GAHAM gain sets (paper section 4.2).

    python -m orchestration.studies.tuning [--out results/tuning] [--table PATH]

runs both costs (cost.py: the paper's literal one and the shipped smooth one)
over the 45 (dV, A_r) points on 2 processes, writes the table the FMU ships
(c_src/models/PIDScheduler/resources/gaham_gains.txt, from the smooth cost),
both tables, tuning.json and Fig. 12-style figures into --out."""

from .main import main

__all__ = ["main"]
