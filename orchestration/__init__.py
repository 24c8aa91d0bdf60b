"""Co-simulation master on fmpy: TOML configs, Gauss-Seidel/Jacobi stepping
of FMI 2.0/3.0 co-simulation FMUs, results as CSV/MAT/metrics/plots.

Notebook use:
    import orchestration as co
    cfg = co.load_config("orchestration/configs/default.toml")
    cfg.set("signals.position_amplitude", 0.3)
    res = co.run(cfg, out=False)          # False: keep results in memory only
    res.time, res["signals.theta_ref"]    # numpy arrays

Packages: config/ (files, format, units), system/ (FMUs, checks, Plan),
execution/ (FMI call boundary, algorithms, master), output/ (recorder,
results, metrics, plots, FMI trace), studies/ (tuning, reproduction, fits).
    table = co.sweep(cfg, "my_sweep.toml", workers=2).table   # pyarrow, one row per run
    with co.InstancePool() as pool:       # many runs in one process: FMU instances reset, not remade
        results = [co.run(cfg, out=False, overrides={"plant.theta0": x}, instances=pool) for x in (0.1, 0.2)]
"""

from .config.schema import Config, load_config
from .errors import CosimError, StepError
from .execution.fmi import FmiStatus
from .execution.instances import InstancePool
from .output.results import Result
from .run import run_config
from .sweep import sweep
from .system.plan import build_plan


def check(config):
    """Check a Config (or a config path) against its FMUs; returns the Plan."""
    return build_plan(load_config(config) if not isinstance(config, Config) else config)


def run(config, out=None, stop=None, overrides=None, progress=False, fmi_hook=None, trace_fmi=None, instances=None):
    """Run a Config or a config path; overrides: {"comp.var": value}.
    out: a folder, None for results/<config name>/, False for no files.
    fmi_hook(instance, function, args, status, seconds): called on every FMI
    call; trace_fmi: a file that gets every FMI call, one line each.
    instances: an InstancePool whose FMU instances the run resets and reuses."""
    cfg = load_config(config) if not isinstance(config, Config) else config.copy()
    for target, value in (overrides or {}).items():
        cfg.set(target, value)
    if stop is not None:
        cfg.set("simulation.stop", stop)
    return run_config(cfg, out=out, progress=progress, fmi_hook=fmi_hook, trace_fmi=trace_fmi, instances=instances)


__all__ = ["Config", "CosimError", "FmiStatus", "InstancePool", "Result", "StepError", "check", "load_config", "run", "sweep"]
