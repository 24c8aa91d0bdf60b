"""The same co-simulation configs run by libcosim (its fixed-step master, via
libcosimpy from requirements-bench.txt) instead of ours: the FMUs, parameters
and connections of the checked plan, recorded with a last-value observer after
every step. Used by the robustness report when libcosimpy is installed."""

import numpy as np

import orchestration as co


def available():
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return False
    return True


class Unsupported(Exception):
    pass


def run(config, record=("signals.theta_ref", "plant.theta")):
    """{name: array over the steps after t0} for the recorded Real outputs.
    Raises Unsupported for a config that sets an Enumeration away from its
    start value: libcosimpy's integer initial value does not reach FMI 2
    enumerations (measured: LS ran as GAHAM, a sine reference as a square)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    plan = co.check(config)
    sim = plan.config.simulation
    for name, comp in plan.components.items():
        for var, value in comp.settings:
            if var.family == "Enumeration" and str(value) != str(var.start):
                raise Unsupported(f"{name}.{var.name} = {value} (an enumeration; start {var.start})")
    ex = CosimExecution.from_step_size(int(round(sim.step * 1e9)))
    index = {}
    for name, comp in plan.components.items():
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(comp.info.path), instance_name=name))
        for var, value in comp.settings:
            if var.family == "Real":
                ex.real_initial_value(index[name], var.vr, float(value))
            elif var.family == "Boolean":
                ex.boolean_initial_value(index[name], var.vr, bool(value))
            elif var.family == "String":
                ex.string_initial_value(index[name], var.vr, str(value))
            else:
                ex.integer_initial_value(index[name], var.vr, int(value))
    for c in plan.connections:
        if c.delay or not c.identity:
            raise ValueError(f"{c.loc}: libcosim run supports plain connections only")
        ex.connect_real_variables(index[c.src_comp], c.src.vr, index[c.dst_comp], c.dst.vr)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    where = [(n, n.split(".")[0], plan.components[n.split(".")[0]].var(n.split(".")[1]).vr) for n in record]
    out = {n: np.empty(sim.n_steps) for n in record}
    for k in range(sim.n_steps):
        ex.step(1)
        for n, comp, vr in where:
            out[n][k] = obs.last_real_values(index[comp], [vr])[0]
    return out
