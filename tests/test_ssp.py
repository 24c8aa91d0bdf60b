"""SSP 1.0: `cosim export-ssp` writes the paper and thesis loops as archives valid
per the SSP 1.0 schemas; libcosim (libcosimpy, in a subprocess) runs them to the
same numbers as our master with Jacobi; `cosim run X.ssp` repeats the original
config's run bit for bit; SSPs written by another tool run, and what cannot run is
refused by name."""
import json
import subprocess
import zipfile
from pathlib import Path

import libcosimpy  # noqa: F401  (requirements.txt; libcosim_run.py imports it in its own process)
import numpy as np
import pytest
import xmlschema
from lxml import etree

from support.compat.record import record
from support.cosim_helpers import PYTHON, cosim
from support.fmu_harness import FMU_DIR, REPO

from orchestration.config.schema import load_config
from orchestration.errors import CosimError
from orchestration.run import run_config
from orchestration.ssp import load_system
from orchestration.ssp.export import export_ssp
from orchestration.ssp.names import SSV

SCHEMAS = Path(__file__).parent / "ssp_schema"
CONFIGS = REPO / "orchestration" / "configs"
LIBCOSIM_RUN = Path(__file__).parent / "support" / "compat" / "libcosim_run.py"
# libcosim cannot set FMI 2 Enumeration parameters, so the AdaptiveController runs its
# defaults there: the thesis loop with them is the one-step-ahead config (its other
# enumerations are the defaults too), compared over its first 0.3 s.
LOOPS = {"paper": ("paper_loop.toml", 3334), "thesis": ("thesis_polynomial_12ms_one_step_ahead.toml", 25)}


def _config(loop, **sets):
    name, steps = LOOPS[loop]
    cfg = load_config(CONFIGS / name)
    cfg.set("simulation.stop", round(steps * 0.012, 9))
    for key, value in sets.items():
        cfg.set(key, value)
    return cfg


def _export(loop, folder, **sets):
    out = Path(folder) / f"{loop}.ssp"
    warnings = export_ssp(_config(loop, **sets), out)
    return out, warnings


def _ssd(path):
    with zipfile.ZipFile(path) as z:
        return z.read("SystemStructure.ssd")


def libcosim(ssp, steps):
    """Every Real output after each step, from libcosim in its own process."""
    r = subprocess.run([PYTHON, str(LIBCOSIM_RUN), str(ssp), str(steps)], capture_output=True, text=True,
                       timeout=600)
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    return r, rows


@pytest.mark.parametrize("loop", LOOPS)
def test_export_is_valid_ssp_1_0(loop, tmp_path):
    ssp, _ = _export(loop, tmp_path)
    ssd = _ssd(ssp)
    xmlschema.XMLSchema10(str(SCHEMAS / "SystemStructureDescription.xsd")).validate(ssd.decode())
    # inline parameter sets are 'lax' content for the SSD schema: checked against their own
    values = xmlschema.XMLSchema10(str(SCHEMAS / "SystemStructureParameterValues.xsd"))
    sets = list(etree.fromstring(ssd).iter(f"{{{SSV}}}ParameterSet"))
    assert sets
    for ps in sets:
        values.validate(etree.tostring(ps).decode())
    with zipfile.ZipFile(ssp) as z:
        fmus = sorted(n for n in z.namelist() if n.endswith(".fmu"))
    cfg = _config(loop)
    assert fmus == sorted({f"resources/{c.fmu.name}" for c in cfg.components.values()})
    # fmpy's own SSP reader validates against its copy of the schemas, too
    from fmpy.ssp.ssd import read_ssd
    read_ssd(str(ssp), validate=True)


def test_export_writes_units_transformations_and_the_step(tmp_path):
    cfg = _config("paper")
    cfg.connections[0].gain, cfg.connections[0].offset = 2.0, 0.25
    ssp = tmp_path / "t.ssp"
    export_ssp(cfg, ssp)
    root = etree.fromstring(_ssd(ssp))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    lin = root.findall(".//ssd:Connection/ssc:LinearTransformation", ns)
    assert [(x.get("factor"), x.get("offset")) for x in lin] == [("2.0", "0.25")]
    assert root.find(".//osp:FixedStepAlgorithm", ns).get("baseStepSize") == "0.012"
    assert root.find("ssd:DefaultExperiment", ns).get("stopTime") == "40.008"
    units = {u.get("name") for u in root.findall("ssd:Units/ssc:Unit", ns)}
    assert {"rad", "V", "N.m/rad"} <= units


def _max_diff(ours, theirs, steps):
    worst, where = 0.0, None
    for k in range(1, steps + 1):  # libcosim's observer holds no values before the first step
        row = theirs[k]
        assert abs(row["t"] - ours.time[k]) < 1e-9
        for name, value in row["values"].items():
            if name not in ours:
                continue
            d = abs(value - ours[name][k]) / max(1.0, abs(ours[name][k]))
            if d > worst or where is None:
                worst, where = max(d, worst), (k, name) if d >= worst else where
    return worst, where


@pytest.mark.parametrize("loop", LOOPS)
def test_libcosim_runs_the_export_to_the_numbers_of_our_jacobi_master(loop, tmp_path):
    ssp, _ = _export(loop, tmp_path, **{"simulation.algorithm": "jacobi"})
    steps = LOOPS[loop][1]
    r, rows = libcosim(ssp, steps)
    assert r.returncode == 0 and len(rows) == steps + 1, r.stderr[-3000:]
    cfg = load_system(ssp)
    cfg.set("simulation.time_points", "decimal")  # libcosim's communication points
    ours = run_config(cfg, out=False)
    assert ours.status == "completed" and ours.steps == steps
    worst, where = _max_diff(ours, rows, steps)
    names = sorted(load_config(CONFIGS / LOOPS[loop][0]).components)
    # With time_points = "decimal" both masters hand the FMUs the same communication
    # points (the double nearest to k * 12 ms, h = t_k+1 - t_k): every value agrees to
    # the last bit. With the default "product" (fmpy's t0 + k h) the paper loop carries
    # the last bit of t to 4e-10 relative after 40 s.
    record("libcosim (libcosimpy 0.0.6) via cosim export-ssp", f"{loop} loop", "2", worst == 0.0,
           f"from_ssp_file runs {steps} steps of {', '.join(names)}; every Real output at every step: "
           f"max relative difference to cosim run (Jacobi) {worst:.1e}",
           "ignores FMI 2 Enumeration variables: enumeration parameters cannot be set")
    assert worst == 0.0, f"libcosim and our master differ by {worst:.3g} at step {where}"


@pytest.mark.parametrize("loop", LOOPS)
def test_export_import_round_trip_repeats_the_run_bit_for_bit(loop, tmp_path):
    cfg = _config(loop)
    original = run_config(cfg, out=False)
    ssp, _ = _export(loop, tmp_path)
    again = run_config(load_system(ssp), out=False)
    assert again.status == original.status == "completed"
    common = [n for n in original.names if n in again and n != "time"]
    assert len(common) >= 10
    for name in ["time"] + common:
        assert np.array_equal(original[name] if name != "time" else original.time,
                              again[name] if name != "time" else again.time), name
    record("cosim run X.ssp (our export)", f"{loop} loop", "2", True,
           f"round trip config -> SSP -> run: {len(common)} recorded variables bit-identical, "
           f"{cfg.simulation.algorithm}")


def test_enumeration_parameters_in_libcosim(tmp_path):
    """The limitation the export warns about, shown: libcosim runs the paper loop
    with the plant's start value (hammerstein) whatever the SSP binds, and aborts on
    the SSP-standard ssv:Enumeration form, which `cosim run` applies."""
    steps = 100
    ssp, warnings = _export("paper", tmp_path, **{"simulation.algorithm": "jacobi", "plant.model": "linear",
                                                  "simulation.stop": steps * 0.012})
    assert any("plant.model = 'linear'" in w and "libcosim runs with the FMU's start value 'hammerstein'" in w
               for w in warnings), warnings
    r, rows = libcosim(ssp, steps)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "No such variable: plant:model" in r.stdout + r.stderr
    default = run_config(load_system(_export("paper", tmp_path / "d", **{"simulation.algorithm": "jacobi",
                                                                       "simulation.stop": steps * 0.012})[0]),
                         out=False)
    linear = run_config(load_system(ssp), out=False)
    assert _max_diff(default, rows, steps)[0] <= 1e-12  # libcosim: hammerstein
    assert _max_diff(linear, rows, steps)[0] > 1e-3  # ours applied linear
    # the standard form: libcosim's SSP parser aborts the process ("Don't know how...")
    ssd = _ssd(ssp).replace(b'<ssv:Integer value="2"/>', b'<ssv:Enumeration value="linear"/>', 1)
    assert b"ssv:Enumeration" in ssd
    std = tmp_path / "standard.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(std, "w") as dst:
        for item in src.namelist():
            dst.writestr(item, ssd if item == "SystemStructure.ssd" else src.read(item))
    r2, _ = libcosim(std, 1)
    assert r2.returncode != 0
    ours = run_config(load_system(std), out=False)
    assert np.array_equal(ours["plant.theta"], linear["plant.theta"])
    record("libcosim (libcosimpy 0.0.6) via cosim export-ssp", "enumeration parameters", "2", False,
           "binding as ssv:Integer: ignored with a warning ('No such variable'); as ssv:Enumeration: the "
           "process aborts. `cosim run` applies both",
           "libcosim does not support FMI 2 Enumeration variables")


ANOTHER_TOOL_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<SystemStructureDescription xmlns="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:c="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="Handmade">
  <!-- written as another tool would: default namespace, an .ssv file, deg units, no step annotation -->
  <System name="Root">
    <Elements>
      <Component name="sig" source="resources/sig.fmu" type="application/x-fmu-sharedlibrary">
        <Connectors>
          <Connector name="theta_ref" kind="output"><c:Real unit="rad"/></Connector>
        </Connectors>
        <ParameterBindings>
          <ParameterBinding source="resources/sig.ssv"/>
        </ParameterBindings>
      </Component>
      <Component name="sig2" source="resources/sig.fmu">
        <ParameterBindings>
          <ParameterBinding prefix="p_">
            <ParameterValues>
              <ParameterSet xmlns="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
                  version="1.0" name="p"><Parameters>
                <Parameter name="p_position_waveform"><Enumeration value="constant"/></Parameter>
                <Parameter name="p_position_offset"><Real value="10" unit="deg"/></Parameter>
              </Parameters></ParameterSet>
            </ParameterValues>
          </ParameterBinding>
        </ParameterBindings>
      </Component>
    </Elements>
  </System>
  <DefaultExperiment startTime="0" stopTime="0.6"/>
</SystemStructureDescription>
"""
ANOTHER_TOOL_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0"
    name="sig"><ssv:Parameters>
  <ssv:Parameter name="position_waveform"><ssv:Enumeration value="step"/></ssv:Parameter>
  <ssv:Parameter name="position_amplitude"><ssv:Real value="30" unit="deg"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>
"""


def _archive(path, ssd, extra=()):
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(FMU_DIR / "Signals.fmu", "resources/sig.fmu")
        for name, text in extra:
            z.writestr(name, text)
    return path


def test_cosim_runs_an_ssp_written_by_another_tool(tmp_path):
    ssp = _archive(tmp_path / "other.ssp", ANOTHER_TOOL_SSD, [("resources/sig.ssv", ANOTHER_TOOL_SSV)])
    xmlschema.XMLSchema10(str(SCHEMAS / "SystemStructureDescription.xsd")).validate(ANOTHER_TOOL_SSD)
    cfg = load_system(ssp)
    assert cfg.simulation.step == 0.012  # the FMU's DefaultExperiment stepSize
    res = run_config(cfg, out=False)
    assert res.steps == 50
    theta, constant = res["sig.theta_ref"], res["sig2.theta_ref"]
    assert theta.max() == pytest.approx(np.radians(30.0), rel=1e-9)  # the step, in deg from the .ssv
    assert np.allclose(constant, np.radians(10.0 + 30.0), rtol=1e-12)  # offset + the default amplitude
    record("cosim run X.ssp (another tool's)", "Signals", "2", True,
           "default namespace, external .ssv, prefix, ssv:Enumeration, deg units, FMU's own step")


BAD = {
    "nested system": ('<Elements>', '<Elements><System name="inner"/>', "<System> is not supported"),
    "signal dictionary": ('<Elements>', '<Elements><SignalDictionaryReference name="d" dictionary="x"/>',
                          "<SignalDictionaryReference> is not supported"),
    "parameter mapping": ('<ParameterBinding source="resources/sig.ssv"/>',
                          '<ParameterBinding source="resources/sig.ssv"><ParameterMapping/></ParameterBinding>',
                          "<ParameterMapping> is not supported"),
    "system connector": ('</Elements>', '</Elements><Connections><Connection startElement="sig" '
                         'startConnector="theta_ref" endConnector="out"/></Connections>',
                         "<Connection> is not supported by cosim run (connections to the system's own"),
    "mapping transformation": ('</Elements>', '</Elements><Connections><Connection startElement="sig" '
                               'startConnector="theta_ref" endElement="sig2" endConnector="x">'
                               '<c:BooleanMappingTransformation/></Connection></Connections>',
                               "<BooleanMappingTransformation> is not supported"),
}


@pytest.mark.parametrize("case", BAD)
def test_unsupported_elements_are_refused_by_name_and_line(case, tmp_path):
    old, new, words = BAD[case]
    assert old in ANOTHER_TOOL_SSD
    ssp = _archive(tmp_path / "bad.ssp", ANOTHER_TOOL_SSD.replace(old, new, 1),
                   [("resources/sig.ssv", ANOTHER_TOOL_SSV)])
    r = cosim("run", ssp, "--out", tmp_path / "out", "--no-progress")
    assert r.returncode == 2, r.stdout + r.stderr
    assert words in r.stderr and f"{ssp}!SystemStructure.ssd:" in r.stderr, r.stderr


def test_export_ssp_command(tmp_path):
    out = tmp_path / "paper.ssp"
    r = cosim("export-ssp", CONFIGS / "paper_loop.toml", out, "--set", "simulation.algorithm=jacobi")
    assert r.returncode == 0, r.stderr
    assert "libcosim" not in r.stderr and out.is_file()  # notes for libcosim users: only with --verbose
    r = cosim("export-ssp", CONFIGS / "paper_loop.toml", out, "--set", "simulation.algorithm=jacobi", "--verbose")
    assert r.returncode == 0, r.stderr
    assert "libcosim note: pid.scheduling = 'interpolated'" in r.stderr and out.is_file()
    r = cosim("export-ssp", CONFIGS / "paper_loop.toml", tmp_path / "paper.zip")
    assert r.returncode == 2 and "must end in .ssp" in r.stderr
    r = cosim("check", out)
    assert r.returncode == 0 and "jacobi" in r.stdout, r.stderr


def test_fmpy_simulate_ssp_reads_and_runs_our_export(tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    ssp, _ = _export("paper", tmp_path)
    result = simulate_ssp(str(ssp), stop_time=1.2, step_size=0.012)
    assert len(result) == 100 and np.isfinite(result["plant.theta"]).all()
    assert np.ptp(result["plant.theta"]) > 0.1  # the loop moved the link
    record("fmpy simulate_ssp", "paper loop", "2", True,
           "reads (schema-validated) and runs our export; numbers not compared",
           "fmpy's SSP loop starts inputs at 0 and applies no LinearTransformation")


def test_load_ssp_errors_name_the_file(tmp_path):
    with pytest.raises(CosimError, match="not an SSP archive"):
        bad = tmp_path / "x.ssp"
        bad.write_text("no zip")
        load_system(bad)
    with pytest.raises(CosimError, match="no SystemStructure.ssd"):
        empty = tmp_path / "e.ssp"
        with zipfile.ZipFile(empty, "w") as z:
            z.writestr("other.txt", "")
        load_system(empty)


CONTAINER_PORTS = {"signals.theta_ref": "signals.theta_ref", "signals.stiffness_ref": "signals.stiffness_ref",
                   "avsaplant.theta": "plant.theta", "pidscheduler.V1": "pid.V1"}


def test_fmutool_container_of_the_export_equals_our_jacobi_master(tmp_path):
    """fmu_manipulation_toolbox's fmucontainer reads our SSP and makes one FMU of the
    loop (its default, parallel, mode: Jacobi); fmpy runs it with its own defaults
    but for stop time and step."""
    from fmpy import simulate_fmu
    ssp, _ = _export("paper", tmp_path, **{"simulation.algorithm": "jacobi"})
    exe = Path(PYTHON).parent / "fmucontainer"
    r = subprocess.run([str(exe), "-container", f"{ssp.name}:0.012", "-fmu-directory", str(tmp_path)],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    container = tmp_path / "paper.fmu"
    assert r.returncode == 0 and container.is_file(), r.stdout[-2000:] + r.stderr[-2000:]
    got = simulate_fmu(str(container), stop_time=40.008, step_size=0.012, output_interval=0.012)
    ours = run_config(load_system(ssp), out=False)
    assert len(got) == ours.steps + 1 == 3335
    assert np.array_equal(got["time"], ours.time)
    differ = {port: int((got[port] != ours[name]).sum()) for port, name in CONTAINER_PORTS.items()}
    record("fmutool fmucontainer (from our SSP) in fmpy", "paper loop", "2", not any(differ.values()),
           f"3334 steps; the {len(differ)} outputs the container exposes ({', '.join(CONTAINER_PORTS)}) "
           "bit-identical to cosim run (Jacobi) at every step")
    assert not any(differ.values()), differ
