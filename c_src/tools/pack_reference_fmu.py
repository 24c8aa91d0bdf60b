"""Packs one Modelica Reference FMU, compiled by c_src/thirdparty/reference.mk,
into an .fmu with the interfaces asked for: both as the sources declare them,
model exchange only, or co-simulation only (the other interface's element
removed from modelDescription.xml, the binary the same).

    pack_reference_fmu.py --fmi 2 --model BouncingBall --lib X.so --interface me --out Y.fmu"""

import argparse
import platform
import re
import zipfile
from pathlib import Path

SOURCES = Path(__file__).resolve().parent.parent / "thirdparty" / "reference-fmus"
ELEMENT = {"me": "ModelExchange", "cs": "CoSimulation"}
# this host's binaries folder (FMI 2 name, FMI 3 tuple) and library suffix, as fmpy names them
# (not imported here: its import costs more than packing)
SYSTEM = {"Linux": ("linux", "linux", ".so"), "Darwin": ("darwin", "darwin", ".dylib"),
          "Windows": ("win", "windows", ".dll")}[platform.system()]
MACHINE = {"x86_64": "x86_64", "AMD64": "x86_64", "aarch64": "aarch64", "arm64": "aarch64"}[platform.machine()]


def model_description(fmi, folder, model, interface):
    xml = (folder / f"FMI{fmi}.xml").read_text()
    for kind, tag in ELEMENT.items():
        if interface not in ("both", kind):  # drop the interface not wanted
            xml, n = re.subn(rf"\s*<{tag}\b([^>]*/>|.*?</{tag}>)", "", xml, count=1, flags=re.S)
            if not n:
                raise SystemExit(f"{model}/FMI{fmi}.xml has no <{tag}> element")
    return xml


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmi", type=int, choices=(2, 3), required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--lib", type=Path, required=True)
    ap.add_argument("--folder", type=Path, help="the model's folder (default: the vendored Reference FMUs' one)")
    ap.add_argument("--interface", choices=("both", "me", "cs"), default="both")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    folder = f"{SYSTEM[0]}64" if args.fmi == 2 else f"{MACHINE}-{SYSTEM[1]}"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(args.out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", model_description(args.fmi, args.folder or SOURCES / args.model, args.model, args.interface))
        zf.write(args.lib, f"binaries/{folder}/{args.model}{SYSTEM[2]}")
        zf.write(SOURCES / "LICENSE.txt", "documentation/LICENSE.txt")


if __name__ == "__main__":
    main()
