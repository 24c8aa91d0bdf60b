"""Every legal master order of a closed loop, and a sample of latency: what the tests
and benchmarks that judge a loop in each order share."""
import orchestration as co

# (algorithm, who steps first in the sequential one, one sample of latency); a delay has no
# meaning in the sequential algorithm (the master refuses it)
ORDERS = [("gauss-seidel", None, False), ("jacobi", None, False), ("sequential", "controller first", False),
          ("sequential", "plant first", False), ("gauss-seidel", None, True), ("jacobi", None, True)]
ORDER_IDS = [f"{a}{' ' + f if f else ''}{' one sample late' if lat else ''}" for a, f, lat in ORDERS]

# each shipped HIL loop's controller component and the commands a sample of latency delays
_RIG = ["ctl.drive1 -> plant.drive1", "ctl.drive2 -> plant.drive2"]
COMMANDS = {"paper_5_1_gaham.toml": ("pid", ["pid.V1 -> plant.V1", "pid.V2 -> plant.V2"]),
            "thesis_scalar_12ms.toml": ("controller", ["controller.tau -> plant.tau"]),
            "rig_5_1.toml": ("ctl", _RIG)}
COMMANDS["rig_5_1_gaham.toml"] = COMMANDS["paper_5_1_gaham.toml"]  # the PIDScheduler on the rig


def turns(first, controller, plant="plant", signals="signals"):
    """The components' order for the sequential algorithm's 'controller first' or 'plant
    first' (None: the config's own)."""
    return {"controller first": [controller, plant, signals],
            "plant first": [signals, plant, controller]}.get(first)


def in_order(config, algorithm, order=None):
    """A config (a path or a loaded one, not changed) run by the algorithm, its components
    stepped in order (None: as the config lists them)."""
    cfg = config.copy() if isinstance(config, co.Config) else co.load_config(config)
    if order:
        cfg.components = {n: cfg.components[n] for n in order}
    cfg.simulation.algorithm = algorithm
    return cfg


def loop_in_order(folder, config, order):
    """A shipped HIL loop (the path of a config COMMANDS names) in one of ORDERS: (the
    config, with its sample of latency written into folder when the order has one, the
    algorithm, the sequential turns)."""
    from pathlib import Path
    algorithm, first, late = order
    controller, commands = COMMANDS[Path(config).name]
    return (latency_config(folder, config, commands) if late else config, algorithm,
            turns(first, controller))


def latency_config(folder, config, connections):
    """The config with one sample of latency on each of the connections ('a.x -> b.y'),
    written into folder."""
    if isinstance(connections, str):
        connections = [connections]
    path = folder / "latency.toml"
    items = ", ".join(f'{{ connect = "{c}", delay = 1 }}' for c in connections)
    path.write_text(f'include = ["{config}"]\nconnections = [{items}]\n')
    return path
