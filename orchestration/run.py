"""Run a config: check it, run the master, write the result files."""

import sys
from pathlib import Path

from .errors import CosimError, StepError
from .execution.master import Master
from .execution.fmi import FmiStatus
from .output.metrics import compute
from .output.results import Result, displays_for, run_info, write_metrics
from .system.plan import build_plan

CSV_NAME, MAT_NAME, METRICS_NAME, LOG_NAME = "results.csv", "results.mat", "metrics.json", "log.txt"


def default_out_dir(cfg):
    """results/<config name>/; an SSP archive's run goes to results/ssp/<name>/ and a run
    with components swapped on the command line to results/<config name>.<comp>-<FMU name>/, so neither
    overwrites the results of a config of the same name."""
    if cfg.path.suffix.lower() == ".ssp":
        return Path.cwd() / "results" / "ssp" / cfg.name
    swapped = "".join(f".{s.component}-{s.new.stem}" for s in cfg.swaps
                      if not s.in_config and s.new.resolve() != s.old.resolve())
    return Path.cwd() / "results" / (cfg.name + swapped)


def prepare_out_dir(out_dir, where="output folder"):
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / METRICS_NAME
        with open(probe, "a", encoding="utf-8"):
            pass
    except OSError as e:
        raise CosimError(where, f"cannot write results into {out_dir}: {e.strerror or e}",
                         "choose a folder you can write with --out DIR") from None
    return out_dir


def _progress_bar(total):
    from tqdm import tqdm

    bar = tqdm(total=total, unit="step", delay=2.0, mininterval=0.5, disable=None, file=sys.stderr,
               dynamic_ncols=True)
    return bar, (lambda k: bar.update(k - bar.n))


def _write_log(path, master):
    lines = []
    for name, slave in master.slaves.items():
        for status, category, message in slave.messages:
            lines.append(f"[{name}] {FmiStatus.label(status)} {category}: {message}")
    path.write_text("\n".join(lines) + ("\n" if lines else ""), encoding="utf-8")


def _open_trace(path):
    from .output.fmi_trace import FmiTrace

    try:
        return FmiTrace(path)
    except OSError as e:
        raise CosimError("--trace-fmi", f"cannot write {path}: {e.strerror or e}",
                         "give a file in a folder you can write") from None


def _both(hook, trace):
    if hook is None or trace is None:
        return hook or trace

    def both(*call):
        hook(*call)
        trace(*call)

    return both


def run_config(cfg, out=None, progress=False, fmi_hook=None, trace_fmi=None, instances=None, observers=()):
    """Run a Config. out: a folder, None for results/<config name>/, or False
    to write no files. fmi_hook: called on every FMI call (execution/fmi.py);
    trace_fmi: a file to write every FMI call into. instances: an
    InstancePool (execution/instances.py) to reuse FMU instances from, for
    many runs in one process. observers: more execution Observers (e.g. the
    live view's, live/observer.py). Returns a Result; raises
    CosimError (after writing what was computed) when an FMU fails."""
    plan = build_plan(cfg)
    out_dir = None if out is False else prepare_out_dir(out if out is not None else default_out_dir(cfg),
                                                        "--out" if out is not None else "output folder")
    bar, tick = _progress_bar(cfg.simulation.n_steps) if progress else (None, None)

    def started(master):
        if out_dir is not None and cfg.outputs.metrics:
            write_metrics(out_dir / METRICS_NAME, run_info(plan, master.state, cfg.path))

    csv_path = out_dir / CSV_NAME if out_dir is not None and cfg.outputs.csv else None
    trace = _open_trace(trace_fmi) if trace_fmi is not None else None
    hook = _both(fmi_hook, trace)
    master = Master(plan, csv_path=csv_path, progress=tick, on_start=started, fmi_hook=hook,
                    instances=instances, observers=observers)
    failure = None
    try:
        master.run()
    except StepError as e:
        failure = e
    finally:
        if bar is not None:
            bar.close()
        if trace is not None:
            trace.close()
    if master.recorder is None:  # Ctrl-C while the FMUs were being loaded
        raise CosimError("run", "interrupted before the first step", "nothing was computed")
    result = Result(master.recorder.names, master.recorder.units, master.recorder.data(), displays_for(plan),
                    master.state, out_dir)
    result.exact = {master.recorder.names[j]: col for j, col in master.recorder.exact_columns().items()}
    result.texts = master.recorder.texts()
    info = run_info(plan, master.state, cfg.path)
    info.update(compute(result, plan.metrics))
    result.metrics = info
    if out_dir is not None:
        if cfg.outputs.mat:
            from .output.results import write_mat  # scipy.io: imported only when needed

            write_mat(out_dir / MAT_NAME, result)
        if cfg.outputs.plots:
            from .output.plots import write_plots  # matplotlib: imported only when needed

            info["plots"] = write_plots(out_dir, result, cfg.plots)
            if master.state.realtime:
                from .output.realtime_plot import write_realtime_plot

                figure = write_realtime_plot(out_dir, master.state.realtime)
                if figure:
                    info["plots"].append(figure)
        if cfg.outputs.metrics:
            write_metrics(out_dir / METRICS_NAME, info)
        _write_log(out_dir / LOG_NAME, master)
    if failure is not None:
        raise failure
    return result
