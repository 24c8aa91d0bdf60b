"""Parameter sweeps and Monte Carlo studies of a config on Dask: `cosim sweep`
and orchestration.sweep(). See spec.py for the sweep file, table.py for the
results, worker.py for how configs and FMUs reach the workers."""

from .run import SweepResult, sweep
from .spec import load_spec

__all__ = ["SweepResult", "load_spec", "sweep"]
