"""`cosim build-fmu DIR/NAME --out DIR`: a model folder from anywhere -> FMI 2.0 and
FMI 3.0 co-simulation FMUs, with the project's generator, FMI glue and c_src/common."""

import argparse
import sys
from pathlib import Path

from . import TOOLS


def build_tool():
    """c_src/tools/build_fmu.py as a module (it is a standalone script there)."""
    if str(TOOLS) not in sys.path:
        sys.path.insert(0, str(TOOLS))
    import build_fmu

    return build_fmu


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="cosim build-fmu", description=__doc__.split(":", 1)[1].strip(),
        epilog="In model.toml, sources written \"@common/NAME.c\" are the project's c_src/common/NAME.c; "
               "units the project's catalog lacks are declared in the model.toml itself ([unit.\"NAME\"]).")
    ap.add_argument("model_dirs", nargs="+", metavar="DIR/NAME", help="model folder(s) with a model.toml")
    ap.add_argument("--out", required=True, metavar="DIR",
                    help="writes DIR/<Name>.fmu (FMI 2.0) and DIR/fmi3/<Name>.fmu (FMI 3.0)")
    ap.add_argument("--fmi", type=int, nargs="+", default=[2, 3], choices=[2, 3])
    ap.add_argument("--platforms", nargs="+", default=["host"],
                    help="host (default), all, or platform names (cross builds need their toolchains)")
    ap.add_argument("--werror", action="store_true", help="treat compiler warnings as errors")
    ap.add_argument("--build-dir", default="build/fmu", metavar="B",
                    help="intermediate files go to B/<Name>/ (default: build/fmu/<Name>/ in the current folder)")
    args = ap.parse_args(argv)
    tool = build_tool()
    argv = [*args.model_dirs, "--out", args.out, "--fmi", *map(str, args.fmi), "--platforms", *args.platforms,
            "--build-dir", args.build_dir] + (["--werror"] if args.werror else [])
    status = tool.main(argv)
    if status == 0:
        for d in args.model_dirs:
            name = Path(d).resolve().name
            fmu = Path(args.out) / f"{name}.fmu"
            print(f"{fmu}: ready (cosim info {fmu}; cosim run CONFIG --swap COMP={fmu})")
    return 2 if status else 0
