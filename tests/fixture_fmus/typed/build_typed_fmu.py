"""Builds a hand-written test FMU: model.c compiled into a shared library,
zipped with the modelDescription.xml next to it.

    python build_typed_fmu.py SRC_DIR OUT.fmu"""

import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy

ROOT = Path(__file__).resolve().parents[3]


def build(src, out):
    md = ET.parse(src / "modelDescription.xml").getroot()
    version = md.get("fmiVersion")[0]
    ident = md.find("CoSimulation").get("modelIdentifier")
    platform = fmpy.platform if version == "2" else fmpy.platform_tuple
    with tempfile.TemporaryDirectory() as tmp:
        lib = Path(tmp) / f"{ident}{fmpy.sharedLibraryExtension}"
        subprocess.run(["cc", "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                        "-fvisibility=default", f"-I{ROOT / 'c_src' / 'fmi' / f'fmi{version}'}",
                        str(src / "model.c"), "-o", str(lib)], check=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(src / "modelDescription.xml", "modelDescription.xml")
            zf.write(lib, f"binaries/{platform}/{lib.name}")
            zf.write(src / "model.c", "sources/model.c")
    print(f"built {out}")


if __name__ == "__main__":
    build(Path(sys.argv[1]), Path(sys.argv[2]))
