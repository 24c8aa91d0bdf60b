"""cosim check --init: what a run would refuse at its start is reported by the check (a
start value out of the FMU's range, a step its metadata refuses, a binary with a missing
symbol), in one line naming the variable, the config line or the symbol; `cosim check
X.fmu` points to `cosim info`."""
import subprocess
import zipfile

import pytest

import orchestration as co
from support.cosim_helpers import ROOT, cosim, write_config
from support.own_fmu import built_template_folder


def _scenario(folder, extra, name="scenario.toml"):
    return write_config(folder, 'include = "@configs/paper_5_1_gaham.toml"\n' + extra, name=name)


def test_a_start_angle_outside_the_stops_is_refused_by_check_init(tmp_path):
    path = _scenario(tmp_path, "[components.plant.parameters]\ntheta0 = 30   # meant as degrees\n")
    assert cosim("check", path).returncode == 0  # the config alone is fine: only the FMU knows its stops
    done = cosim("check", path, "--init")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "component 'plant'" in done.stderr and "'theta0' = 30 rad: must lie within the stops" in done.stderr


def test_a_step_the_fmus_metadata_refuses_is_refused_with_its_line(tmp_path):
    path = _scenario(tmp_path, "[simulation]\nstep = 0.006\nstop = 40.008\n")
    done = cosim("check", path, "--init")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert f"{path}:3: step = 0.006 s is not a whole multiple of component" in done.stderr
    assert 'canHandleVariableCommunicationStepSize="false"' in done.stderr and "use step = 0.012" in done.stderr


def test_every_shipped_loop_without_hardware_initializes(tmp_path):
    done = cosim("check", "@configs/paper_5_1_gaham.toml", "--init")
    assert done.returncode == 0 and "initialized at t = 0 s without an error" in done.stdout


def test_a_binary_with_a_missing_symbol_is_refused_by_check_init(tmp_path, tmp_path_factory):
    """An FMU built elsewhere (without -z defs) whose model.c lacks model_check."""
    fmu = built_template_folder(tmp_path_factory) / "fmus" / "MyPD.fmu"
    src = tmp_path / "src"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(src)
    text = (src / "sources" / "model.c").read_text()
    start = text.index("FmuStatus model_check")
    (src / "sources" / "model.c").write_text(text[:start] + text[text.index("}\n", start) + 2:])
    lib = src / "binaries" / "linux64" / "MyPD.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-ffp-contract=off", *map(str, (src / "sources").glob("*.c")),
                    "-I", str(src / "sources"), "-o", str(lib), "-lm"], check=True)
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(fmu) as old, zipfile.ZipFile(broken, "w") as new:
        for item in old.namelist():
            new.writestr(item, lib.read_bytes() if item == "binaries/linux64/MyPD.so" else old.read(item))
    path = _scenario(tmp_path, "", name="broken.toml")
    assert cosim("check", path, "--swap", f"pid={broken}").returncode == 0
    done = cosim("check", path, "--swap", f"pid={broken}", "--init")
    assert done.returncode == 2 and "undefined symbol: model_check" in done.stderr, done.stderr
    assert "component 'pid'" in done.stderr


def test_check_on_an_fmu_points_to_info():
    fmu = ROOT / "fmus" / "Signals.fmu"
    done = cosim("check", fmu)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "this is an FMU, not a config" in done.stderr and f"`cosim info {fmu}`" in done.stderr


def test_set_help_shows_the_si_unit_and_the_form_with_a_unit():
    text = " ".join(cosim("run", "--help").stdout.split())
    assert "in the FMU's SI unit" in text and "{value=30, unit=\"deg\"}" in text and "--swap COMP=FMU" in text


def test_an_ssp_run_has_a_results_folder_no_config_shares(tmp_path, monkeypatch):
    from orchestration.run import default_out_dir
    from orchestration.ssp import load_system
    from orchestration.ssp.export import export_ssp

    ssp = tmp_path / "paper_5_1_gaham.ssp"
    export_ssp(co.load_config("@configs/paper_5_1_gaham.toml"), ssp)
    monkeypatch.chdir(tmp_path)
    assert default_out_dir(load_system(ssp)) == tmp_path / "results" / "ssp" / "paper_5_1_gaham"
    assert default_out_dir(load_system("@configs/paper_5_1_gaham.toml")) == tmp_path / "results" / "paper_5_1_gaham"
