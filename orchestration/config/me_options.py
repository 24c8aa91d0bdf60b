"""A model exchange component's integration settings (keys of its
[components.name] table): which solver integrates it between communication
points and how closely. Only for components with interface = "me"."""

from dataclasses import dataclass

from ..errors import CosimError

# solver name -> what integrates: SUNDIALS CVODE as fmpy bundles it (fmpy.sundials)
SOLVERS = {
    "cvode-bdf": "CVODE, variable-order BDF with Newton iteration and a dense linear solver (stiff systems)",
    "cvode-adams": "CVODE, variable-order Adams-Moulton (non-stiff systems; fails on stiff ones)",
}
JACOBIANS = {"difference": "CVODE's difference quotients of the derivatives",
             "fmu": "the FMU's directional derivatives (needs providesDirectionalDerivative)"}
ME_KEYS = ("solver", "rtol", "atol", "max_step", "max_event_iterations", "jacobian")


@dataclass
class MeOptions:
    solver: str = "cvode-bdf"
    rtol: float = 1e-6  # relative tolerance
    atol: float | None = None  # absolute tolerance per state; None: rtol x the state's nominal
    max_step: float | None = None  # the solver's largest internal step, None: the communication step
    max_event_iterations: int = 100  # event iterations at one time before the run ends as an event storm
    jacobian: str = "difference"  # how the Newton iteration's Jacobian is formed (JACOBIANS)
    given: tuple = ()  # the keys the config wrote


def parse_me_options(table, loc_of, name):
    """MeOptions from a component table; loc_of(key) locates a key."""
    opts, given = MeOptions(), []
    for key in ME_KEYS:
        if key not in table:
            continue
        given.append(key)
        value, loc = table[key], loc_of(key)
        if key == "solver":
            if value not in SOLVERS:
                raise CosimError(str(loc), f"unknown solver {value!r} for component '{name}'",
                                 "use one of: " + ", ".join(SOLVERS))
            opts.solver = value
        elif key == "jacobian":
            if value not in JACOBIANS:
                raise CosimError(str(loc), f"unknown jacobian {value!r} for component '{name}'",
                                 "use one of: " + ", ".join(JACOBIANS))
            opts.jacobian = value
        elif key == "max_event_iterations":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise CosimError(str(loc), f"'max_event_iterations' must be a whole number >= 1, not {value!r}",
                                 "write e.g. max_event_iterations = 100")
            opts.max_event_iterations = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or value == float("inf"):
                raise CosimError(str(loc), f"'{key}' must be a positive number, not {value!r}",
                                 f"write e.g. {key} = {MeOptions.__dataclass_fields__[key].default or 1e-8}")
            setattr(opts, key, float(value))
    opts.given = tuple(given)
    return opts
