"""`cosim new-fmu DIR/NAME`: a minimal controller model folder that builds as it stands."""

import argparse
import re
import sys
from pathlib import Path

TEMPLATE = Path(__file__).resolve().parent / "template"
FILES = ("model.toml", "model.h", "model.c")


def write_template(folder):
    """Write the template into folder (its last part is the model name); returns the files."""
    folder = Path(folder)
    name = folder.name
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"{folder}: the folder's name {name!r} is the model's name and must be a C identifier "
                         "(letters, digits, _; not starting with a digit)")
    taken = [folder / f for f in FILES if (folder / f).exists()]
    if taken:
        raise ValueError(f"{taken[0]} exists already: choose a new folder (nothing was written)")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for f in FILES:
        (folder / f).write_text((TEMPLATE / f).read_text(encoding="utf-8").replace("{NAME}", name), encoding="utf-8")
        written.append(folder / f)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(prog="cosim new-fmu", description=__doc__.split(":", 1)[1].strip())
    ap.add_argument("folder", metavar="DIR/NAME",
                    help="the model folder to write (any place); NAME is the model and FMU name")
    args = ap.parse_args(argv)
    try:
        written = write_template(args.folder)
    except (ValueError, OSError) as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return 2
    for f in written:
        print(f"wrote {f}")
    name = Path(args.folder).name
    print(f"next: cosim build-fmu {args.folder} --out fmus   (writes fmus/{name}.fmu and fmus/fmi3/{name}.fmu)")
    return 0
