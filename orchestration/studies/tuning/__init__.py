"""Genetic tuning of the PIDScheduler's 45 GAHAM gain sets (paper section 4.2).

    python -m orchestration.studies.tuning [--out results/tuning] [--table PATH] [--no-inverse]

runs the robust cost (robust.py: each candidate on 14 loops with and without
I/O latency, both Table 1 variants, a plant half way to the neighbouring
model, both reference filters, a stiffness step, a force pulse; plus a penalty below the delay and gain margin
goals, margins.py) over the 45 (dV, A_r) points on 2 processes and writes the
table the FMU ships: for its default static inverse (inverse_statics = true, the gains
act on eq. 10's static output; resources/gaham_gains_inverse.txt) or, with
--no-inverse, for the PID on volts (resources/gaham_gains.txt), and
tuning.json, margins.md (python-control margins per point, gains on a bound,
Fig. 12 trends) and Fig. 12-style figures into --out. --costs smooth literal
run the single-loop costs of cost.py for comparison."""

from .main import main

__all__ = ["main"]
