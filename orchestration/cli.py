"""The `cosim` command: run, check, info."""

import argparse
import sys

from .config.schema import load_config
from .config.swap import swap_options
from .errors import CosimError, StepError
from .execution.algorithms import ALGORITHMS
from .system.fmu_info import load_fmu_info
from .run import default_out_dir, run_config
from .ssp import load_system
from .system.plan import build_plan

EXIT_CONFIG, EXIT_RUN, EXIT_INTERRUPTED = 2, 1, 130
SET_HELP = ("set a parameter or start value (repeatable), in the FMU's SI unit (cosim info shows it): "
            "--set plant.theta0=0.5 is 0.5 rad; with a unit: --set 'plant.theta0={value=30, unit=\"deg\"}'; "
            "simulation.KEY=VALUE works too")
SWAP_HELP = ("replace component COMP's FMU (repeatable), keeping its connections; parameters, records, metrics "
             "and plots the new FMU lacks are dropped with one warning. e.g. --swap pid=fmus/MyPD.fmu")


def _parser():
    p = argparse.ArgumentParser(prog="cosim", description="Co-simulate FMUs described by a TOML config.")
    p.add_argument("--version", action=_Version, nargs=0,
                   help="show the version and the environment (for bug reports) and exit")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a co-simulation and write its results")
    r.add_argument("config", help="the TOML config file, or an SSP 1.0 archive (.ssp)")
    r.add_argument("--out", metavar="DIR", help="output folder (default: results/<config name>/)")
    r.add_argument("--stop", metavar="T", type=float, help="stop time in s (overrides the config)")
    r.add_argument("--set", metavar="COMP.VAR=VALUE", action="append", default=[], dest="sets",
                   help=SET_HELP)
    r.add_argument("--swap", metavar="COMP=FMU", action="append", default=[], dest="swaps", help=SWAP_HELP)
    r.add_argument("--realtime", action="store_true",
                   help="pace the run to wall-clock time (needed with a HIL target); lateness goes to metrics.json")
    r.add_argument("--rt-priority", metavar="N", type=int,
                   help="with --realtime: step at SCHED_FIFO priority N (1-99; needs root or CAP_SYS_NICE)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--live", metavar="PORT", nargs="?", const=0, type=int,
                   help="serve live plots on http://127.0.0.1:PORT/ while it runs (0 or none: any free port)")
    r.add_argument("--trace-fmi", metavar="FILE",
                   help="write every FMI call (arguments, status, duration) into FILE, for debugging an FMU")
    c = sub.add_parser("check", help="check a config and its FMUs without running")
    c.add_argument("config", help="the TOML config file, or an SSP 1.0 archive (.ssp)")
    c.add_argument("--set", metavar="COMP.VAR=VALUE", action="append", default=[], dest="sets", help=SET_HELP)
    c.add_argument("--swap", metavar="COMP=FMU", action="append", default=[], dest="swaps", help=SWAP_HELP)
    c.add_argument("--init", action="store_true",
                   help="also instantiate and initialize every component (no step): what the FMUs refuse at the "
                        "start (values out of range, a missing symbol) is reported here, not by the run")
    i = sub.add_parser("info", help="list the variables of an FMU")
    i.add_argument("fmu")
    for name, text in TOOLS.items():  # parsed by the tool itself, see main()
        sub.add_parser(name, help=text[1], add_help=False)
    return p


# Offline tools reachable as `cosim NAME ...`: (module with main(argv), help).
TOOLS = {
    "tune": ("orchestration.studies.tuning.main", "regenerate the 45 GAHAM gain sets (genetic tuning); --help for options"),
    "reproduce": ("orchestration.studies.reproduce.__main__", "run the sources' scenarios and write the reproduction report"),
    "export-ssp": ("orchestration.ssp.export", "write a config as an SSP 1.0 archive (CONFIG OUT.ssp); --help"),
    "identify": ("orchestration.studies.identify.main", "stiffness map and PRBS identification on the virtual rig or a rig's logs"),
    "sweep": ("orchestration.sweep.main", "run a parameter sweep or Monte Carlo study on Dask; --help for options"),
    "new-fmu": ("orchestration.own_fmu.new", "write a minimal controller model folder (DIR/NAME) that builds as it stands"),
    "build-fmu": ("orchestration.own_fmu.build", "build a model folder from anywhere into FMI 2 and 3 FMUs (--out DIR)"),
    "view": ("orchestration.live.view", "serve the plots of a finished run or a sweep folder in the browser; --help"),
}


class _Version(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())  # as written: argparse's version action would re-wrap the block
        parser.exit()


def version_text():
    """The version, and the environment block a bug report needs."""
    import platform
    from importlib import metadata

    def version(dist):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    lines = [f"cosim (vsa-cosim) {version('vsa-cosim')}", "", "Environment:",
             f"  python    {platform.python_version()} ({platform.python_implementation()}, {sys.executable})"]
    lines += [f"  {dist:<9} {version(dist)}" for dist in ("fmpy", "numpy", "scipy", "matplotlib", "control")]
    lines.append(f"  platform  {platform.platform()} ({platform.machine()})")
    from .execution.c_loop import describe

    lines.append(f"  step loop {describe()}")
    return "\n".join(lines)


def _load(args):
    if str(args.config).lower().endswith(".fmu"):
        raise CosimError(args.config, "this is an FMU, not a config",
                         f"`cosim info {args.config}` lists its variables; `cosim check` takes a config (.toml or .ssp)")
    cfg = load_system(args.config)  # a TOML config or an .ssp archive
    swap_options(cfg, getattr(args, "swaps", []), lambda text: print(f"cosim: warning: {text}", file=sys.stderr))
    for item in args.sets:
        target, eq, value = item.partition("=")
        if not eq:
            raise CosimError(f"--set {item}", "expected COMP.VAR=VALUE", "write e.g. --set plant.k=2.5")
        cfg.set(target.strip(), value.strip(), where=f"--set {item}")
    if getattr(args, "stop", None) is not None:
        cfg.set("simulation.stop", args.stop, where="--stop")
    if getattr(args, "realtime", False):
        cfg.set("simulation.realtime", True, where="--realtime")
    if getattr(args, "rt_priority", None) is not None:
        cfg.set("simulation.realtime_priority", args.rt_priority, where="--rt-priority")
    return cfg


def _summary(res):
    m = res.metrics
    sps = m.get("steps_per_second")
    lines = [f"{res.status}: {m['steps']} steps to t = {m['t_end']:.6g} s in {m['run_time_s']:.3g} s"
             + (f" ({sps:,.0f} steps/s)" if sps else "")]
    if res.status == "terminated":
        lines.append(f"  {res.message}")
    for key, e in m.get("rmse", {}).items():
        shown = f"{e['display_value']:.4g} {e['display_unit']}" if "display_value" in e else \
            f"{e['value']:.4g} {e['unit']}"
        lines.append(f"  RMSE {key}: {shown}")
    for key, e in m.get("max_abs", {}).items():
        lines.append(f"  max |{key}|: {e['value']:.4g} {e['unit']}")
    rt = m.get("realtime")
    if rt and "lateness_s" in rt:
        lines.append(f"  real time: {rt['overruns']} overruns, lateness p99 {rt['lateness_s']['p99'] * 1e3:.3g} ms, "
                     f"max {rt['lateness_s']['max'] * 1e3:.3g} ms ({rt.get('scheduling', 'default')} scheduling)")
    if res.out_dir is not None:
        lines.append(f"results in {res.out_dir}/")
    return "\n".join(lines)


def cmd_run(args):
    cfg = _load(args)
    out = args.out if args.out is not None else default_out_dir(cfg)
    from .live.observer import scheduling_note, start_live  # before the run: a port in use stops it here

    live, observers = start_live(args.live)
    if live is not None and (note := scheduling_note(cfg.simulation.realtime, cfg.simulation.realtime_priority)):
        print(note, file=sys.stderr, flush=True)
    try:
        res = run_config(cfg, out=out, progress=not args.no_progress, trace_fmi=args.trace_fmi, observers=observers)
    except StepError as e:
        print(f"cosim: run stopped: {e.text()}", file=sys.stderr)
        print(f"results up to the failure are in {out}/", file=sys.stderr)
        return EXIT_RUN
    finally:
        if live is not None:
            live.close()
    print(_summary(res))
    if res.status == "interrupted":
        print(f"cosim: {res.message}; results marked interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def cmd_check(args):
    plan = build_plan(_load(args))
    if args.init:
        from .execution.init_check import check_initialization

        check_initialization(plan)
    sim = plan.config.simulation
    print(f"{plan.config.path}: ok")
    for name, comp in plan.components.items():
        print(f"  {name}: {comp.info.path} (FMI {comp.info.fmi}, {len(comp.settings)} values set)")
        if comp.me is not None:
            print(f"    {model_exchange_text(comp.info, comp.me)}")
    for c in plan.connections:
        extra = "" if c.identity else f" (gain {c.gain:g}, offset {c.offset:g})"
        extra += " (delay 1 step)" if c.delay else ""
        print(f"  {c.src_comp}.{c.src_var} -> {c.dst_comp}.{c.dst_var}{extra}")
    for c in plan.text_connections:
        print(f"  {c.src_comp}.{c.src_var} -> {c.dst_comp}.{c.dst_var} ({c.src.family}: passed after the numeric "
              "values of each point)")
    print(f"  {sim.algorithm}, step order: {', '.join(plan.order)}")
    for name, algo in ALGORITHMS.items():  # the configured one first
        if name == sim.algorithm:
            print(f"  at each point ({name}): {algo().plan(plan).describe()}")
    for name, algo in ALGORITHMS.items():
        if name != sim.algorithm:
            print(f"  with algorithm = \"{name}\" it would be: {algo().plan(plan).describe()}")
    print(f"  {sim.n_steps} steps of {sim.step:g} s from {sim.start:g} to {sim.stop:g} s; "
          f"{len(plan.record)} variables recorded every {plan.record_every} step(s)")
    if args.init:
        print(f"  every component instantiated and initialized at t = {sim.start:g} s without an error")
    return 0


def model_exchange_text(info, opts):
    """How the master integrates a model exchange component."""
    from .config.me_options import SOLVERS

    md = info.md
    atol = f"{opts.atol:g}" if opts.atol is not None else "rtol x each state's nominal"
    step = f"{opts.max_step:g} s" if opts.max_step is not None else "unlimited"
    return (f"model exchange, integrated by the master: {md.numberOfContinuousStates} states, "
            f"{md.numberOfEventIndicators} event indicators; solver {opts.solver} ({SOLVERS[opts.solver]}), "
            f"rtol {opts.rtol:g}, atol {atol}, max_step {step}, at most {opts.max_event_iterations} event "
            "iterations at one time")


def _bound_text(x):
    """min/max as the FMU gives it: integers exactly, reals with %g."""
    return "" if x is None else (str(x) if isinstance(x, int) else f"{x:g}")


def cmd_info(args):
    info = load_fmu_info(args.fmu, args.fmu)
    md = info.md
    kinds = " and ".join("co-simulation" if k == "cs" else "model exchange" for k in info.interfaces)
    print(f"{info.path.name}: {md.modelName}, FMI {md.fmiVersion} {kinds}"
          + (f" - {md.description}" if md.description else ""))
    if "me" in info.interfaces:
        print(f"  model exchange: {md.numberOfContinuousStates} continuous states, {md.numberOfEventIndicators} "
              "event indicators; the master integrates it with the component's solver (interface = \"me\""
              + (", the default here)" if info.interfaces == ["me"] else ")"))
    de = info.default_experiment
    if de:
        shown = ", ".join(f"{k} = {de[k]:g} s" for k in ("start", "stop", "step") if k in de)
        print(f"  DefaultExperiment: {shown} (used where a config gives no [simulation] value)")
    rows = [("name", "causality", "variability", "type", "unit", "start", "min", "max", "depends on", "description")]
    for v in info.variables.values():
        unit = (v.unit or "") + (f" ({v.display_unit})" if v.display_unit and v.display_unit != v.unit else "")
        deps = info.feedthrough.get(v.name)
        start = v.start or ""
        if v.items and start and start.lstrip("-").isdigit() and int(start) in v.item_values:
            start = v.items[v.item_values.index(int(start))]
        fmi_type = v.fmi_type + ("[" + ", ".join(str(n) if n is not None else f"vr {r}" for n, r in v.dimensions) + "]"
                                 if v.is_array else "")
        rows.append((v.name, v.causality, v.variability, fmi_type, unit, start,
                     _bound_text(v.min), _bound_text(v.max),
                     "" if deps is None else (" ".join(sorted(deps)) or "-"),
                     v.description + (f" [{', '.join(v.items)}]" if v.items else "")))
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  " + "  ".join(str(x).ljust(w) for x, w in zip(r, widths)) + "  " + r[-1])
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in TOOLS:
        import importlib
        return importlib.import_module(TOOLS[argv[0]][0]).main(argv[1:])
    args = _parser().parse_args(argv)
    try:
        return {"run": cmd_run, "check": cmd_check, "info": cmd_info}[args.command](args)
    except CosimError as e:
        print(f"cosim: error: {e.text()}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `cosim info X.fmu | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
