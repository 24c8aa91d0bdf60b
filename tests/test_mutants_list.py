"""The deliberate faults of tests/mutants/faults.toml still apply to the code: each edit's
`old` text occurs exactly once in its file (`make mutants` refuses a fault whose text went
out of date, but make test does not run it). Checked with the runner's own apply, on
copies of the files."""
import importlib.util
import shutil

import pytest

from test_hil_support import ROOT

spec = importlib.util.spec_from_file_location("mutants_run", ROOT / "tests" / "mutants" / "run.py")
mutants = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mutants)
FAULTS = mutants.load()


@pytest.mark.parametrize("fault", FAULTS, ids=[f["id"] for f in FAULTS])
def test_each_faults_edits_apply_once(tmp_path, fault):
    for edit in fault.get("edit", []):
        (tmp_path / edit["file"]).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / edit["file"], tmp_path / edit["file"])
    mutants.apply({"id": fault["id"], "edit": fault.get("edit", [])}, tmp_path)
