"""Swap one component's FMU for another and keep the connections (`--swap COMP=FMU`,
or a config's [swap] table over an included scenario).

What the old FMU had and the new one lacks is dropped: parameters and start values,
recorded variables, metrics and plot lines that name the component's variables. The
values the swapping file itself gives (and every --set) are never dropped: they are
meant for the new FMU, so a name it lacks stays an error."""

import fnmatch
from dataclasses import dataclass
from pathlib import Path

from ..errors import CosimError
from ..system.fmu_info import load_fmu_info
from .files import Loc


@dataclass
class Swap:
    component: str
    old: Path
    new: Path
    dropped: list  # (kind, name, Loc): ("record", "pid.P", paper_loop.toml:40)
    in_config: bool = False  # asked by the config's own [swap] table, not on the command line

    def warning(self):
        """One line listing the drops, grouped by kind and place; None when nothing was dropped."""
        if not self.dropped:
            return None
        groups = {}
        for kind, name, loc in self.dropped:
            groups.setdefault((kind, str(loc)), []).append(name)
        listed = "; ".join(f"{kind} {', '.join(names)} ({loc})" for (kind, loc), names in groups.items())
        return (f"component '{self.component}' is now {self.new.name} (was {self.old.name}), which lacks what the "
                f"config gave the old one; dropped: {listed}")


def _is_wild(pattern):
    return any(ch in pattern for ch in "*?[")


def _names(comp, variables, pattern):
    """Does pattern ("comp.var", wildcards allowed) name a variable of comp the new FMU lacks?
    None: it does not concern comp's variables at all."""
    cname, dot, vpat = pattern.partition(".")
    if not dot or not fnmatch.fnmatchcase(comp, cname) or (cname != comp and _is_wild(cname)):
        return None
    if _is_wild(vpat):
        return not any(fnmatch.fnmatchcase(v, vpat) for v in variables)
    return vpat not in variables


def swap_component(cfg, comp, fmu, where, keep_file=None):
    """Point cfg's component comp at fmu and drop what the new FMU lacks (but not what
    keep_file, the file that asks for the swap, gives). Returns the Swap."""
    loc = where if isinstance(where, Loc) else Loc(str(where))
    if comp not in cfg.components:
        raise CosimError(str(loc), f"no component '{comp}' to swap", f"components are: {', '.join(cfg.components)}")
    fmu = Path(fmu)
    variables = load_fmu_info(fmu, loc).variables
    cc = cfg.components[comp]
    swap = Swap(comp, cc.fmu, fmu, [], keep_file is not None)
    cc.fmu, cc.fmu_loc = fmu, loc

    def kept(loc):
        return keep_file is not None and loc.file == keep_file

    for table in ("parameters", "start"):
        values = getattr(cc, table)
        for name in [n for n, s in values.items() if n not in variables and not kept(s.loc)]:
            swap.dropped.append((table, f"{comp}.{name}", values.pop(name).loc))
    rec = cfg.record
    if rec.variables is not None:
        pairs = [(p, loc) for p, loc in zip(rec.variables, rec.variable_locs)]
        gone = [(p, loc) for p, loc in pairs if _names(comp, variables, p) and not kept(loc)]
        for p, loc in gone:
            swap.dropped.append(("record", p, loc))
        rec.variables = [p for p, loc in pairs if (p, loc) not in gone]
        rec.variable_locs = [loc for p, loc in pairs if (p, loc) not in gone]
    m = cfg.metrics
    for key in [k for k, (ref, act, loc) in m.rmse.items()
                if (_names(comp, variables, ref) or _names(comp, variables, act)) and not kept(loc)]:
        swap.dropped.append(("metric", f"rmse.{key}", m.rmse.pop(key)[2]))
    for key in [k for k, (var, loc) in m.max_abs.items() if _names(comp, variables, var) and not kept(loc)]:
        swap.dropped.append(("metric", f"max_abs.{key}", m.max_abs.pop(key)[1]))
    plots = []
    for p in cfg.plots:
        lost = [v for v in p.variables if _names(comp, variables, v)]
        if lost and not kept(p.loc):
            p.variables = [v for v in p.variables if v not in lost]
            swap.dropped.append(("plot", p.file if not p.variables else f"{p.file} [{', '.join(lost)}]", p.loc))
        if p.variables:
            plots.append(p)
    cfg.plots = plots
    cfg.swaps.append(swap)
    return swap


def swap_options(cfg, items, warn):
    """--swap COMP=FMU options (after the config's own [swap]); warn(text) gets the
    warning of every swap that dropped something."""
    for item in items:
        comp, eq, fmu = item.partition("=")
        if not eq or not comp.strip() or not fmu.strip():
            raise CosimError(f"--swap {item}", "expected COMP=FMU", "write e.g. --swap pid=fmus/MyPD.fmu")
        swap_component(cfg, comp.strip(), fmu.strip(), f"--swap {item}")
    for swap in cfg.swaps:
        if swap.warning():
            warn(swap.warning())
