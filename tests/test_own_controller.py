"""docs/own-controller.md: its five commands, run as written in an empty folder outside
the project, take a new user from nothing to their own controller FMU closing the loop of
scenario 5.1 against the shipped plant."""
import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from support.cosim_helpers import cosim

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "docs" / "own-controller.md"


def guide_commands(marker="commands"):
    """The lines of the guide's marked command block, comments and blank lines left out."""
    text = GUIDE.read_text(encoding="utf-8")
    block = text.split(f"<!-- own-controller:{marker} -->", 1)[1].split("<!-- own-controller:end -->", 1)[0]
    body = re.search(r"```sh\n(.*?)```", block, re.S).group(1)
    return [line for line in body.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def test_the_guides_commands_run_as_written_outside_the_project(tmp_path):
    commands = guide_commands()
    assert len(commands) <= 5, commands
    assert ROOT not in tmp_path.resolve().parents
    # WERROR=1: `make test` builds fmus/ with it, so the guide's `make fmus` finds them up to date
    env = {**os.environ, "VSA": str(ROOT), "WERROR": "1"}
    env.pop("MAKEFLAGS", None)
    env.pop("MAKELEVEL", None)
    script = "set -e\n" + "\n".join(commands) + "\n"
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "MyPD" / "model.c").is_file()
    assert (tmp_path / "fmus" / "MyPD.fmu").is_file() and (tmp_path / "fmus" / "fmi3" / "MyPD.fmu").is_file()
    metrics = json.loads((tmp_path / "results" / "paper_5_1_gaham.pid-MyPD" / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["steps"] == 3334
    # the template's default gains track the square references (measured 3.15 deg; the guide's table)
    assert metrics["rmse"]["position"]["value"] < math.radians(3.5), metrics["rmse"]
    warnings = [line for line in done.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "pid.scheduling" in warnings[0] and "gains.png" in warnings[0], done.stderr


def test_the_guides_hil_build_lines_make_the_target_proxy_and_firmware(tmp_path):
    """The HIL block's two build lines, as written (the line that starts the target needs a
    fixed UDP port and is left out)."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("the firmware needs gcc-arm-none-eabi and libnewlib-arm-none-eabi (Debian, .ci/apt)")
    builds = [line for line in guide_commands("hil") if "build_hil.py" in line or "build_firmware.py" in line]
    assert len(builds) == 2
    assert cosim("new-fmu", "MyPD", cwd=tmp_path).returncode == 0
    done = subprocess.run(["bash", "-c", "set -e\n" + "\n".join(builds)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, env={**os.environ, "VSA": str(ROOT)})
    assert done.returncode == 0, done.stdout + done.stderr
    for made in ("fmus/hil/MyPDProxy.fmu", "fmus/hil/fmi3/MyPDProxy.fmu", "hil/hil-target-MyPD",
                 "firmware/MyPD-due.bin", "firmware/MyPD-qemu.elf"):
        assert (tmp_path / made).is_file(), made
