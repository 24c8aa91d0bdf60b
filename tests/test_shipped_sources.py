"""Each FMU carries its C sources: compiled by themselves, they make a binary
that runs exactly like the shipped one."""
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from support.fmu_harness import OK, Fmu, all_fmus, copy_fmu_dir

FMUS = all_fmus(test_models=True)
PLATFORM = {2: "linux64", 3: "x86_64-linux"}


def listed_sources(d, version):
    if version == 2:  # each interface lists its sources; ME and CS share them
        md = ET.parse(Path(d) / "modelDescription.xml").getroot()
        lists = {el.tag: [f.get("name") for f in el.iter("File")]
                 for el in md if el.tag in ("CoSimulation", "ModelExchange")}
        assert lists.get("ModelExchange", lists["CoSimulation"]) == lists["CoSimulation"]
        return lists["CoSimulation"]
    bd = ET.parse(Path(d) / "sources" / "buildDescription.xml").getroot()
    return [f.get("name") for f in bd.iter("SourceFile")]


def trajectory(f, n=40):
    for v in f.md.modelVariables:
        if v.causality == "input" and v.type in ("Real", "Float64"):
            f.set(v.name, 0.5)
    assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
    outs = [v.name for v in f.md.modelVariables if v.causality == "output"]
    rows = []
    for k in range(n):
        rows.append([f.value(o) for o in outs])
        assert f.do_step(k * 0.012, 0.012) == OK, f.messages()
    return rows


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_sources_compile_into_a_working_binary(path, tmp_path):
    shipped = Fmu(path)
    version, ident = shipped.version, shipped.md.coSimulation.modelIdentifier
    expected = trajectory(shipped)
    shipped.free()

    d = copy_fmu_dir(path)
    sources = Path(d) / "sources"
    listed = listed_sources(d, version)
    assert sorted(listed) == sorted(p.name for p in sources.glob("*.c"))
    binary = Path(d) / "binaries" / PLATFORM[version] / f"{ident}.so"
    binary.unlink()
    cmd = ["cc", "-std=c99", "-O2", "-shared", "-fPIC", "-I", str(sources),
           *[str(sources / s) for s in listed], "-o", str(binary), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rebuilt = Fmu(path, unzip_dir=d)
    try:
        assert trajectory(rebuilt) == expected
    finally:
        rebuilt.free()
