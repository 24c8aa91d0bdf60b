"""Our plants through their model exchange interface, integrated by the
master (CVODE), in the sources' loops, against the same loops with the
co-simulation interface of the same .fmu files (the FMU's own integrator):
the thesis loop with FlexibleJoint, the paper's scenario 5.1 with the
physical AVSAPlant."""

import csv
import json

import numpy as np
import pytest

import orchestration as co
from support.cosim_helpers import ROOT, project_fmu

CONFIGS = ROOT / "orchestration" / "configs"


def with_plant_interface(tmp_path, config, interface, more=""):
    """The shipped config, its plant through the interface given."""
    path = tmp_path / f"{interface}.toml"
    path.write_text(f'include = ["{config}"]\n[components.plant]\ninterface = "{interface}"\n{more}')
    return path


def table(folder):
    with open(folder / "results.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[2:]])


def test_flexible_joint_as_me_equals_the_cs_fmu_over_the_thesis_loop(tmp_path):
    """CVODE at the tolerances of the FMU's own Dormand-Prince (rtol 1e-10,
    atol 1e-12): both angles within 1e-6 rad at every point of the 5 s loop."""
    project_fmu("FlexibleJoint")
    config = CONFIGS / "thesis_scalar_12ms.toml"
    runs = {}
    for interface, more in (("cs", ""), ("me", "rtol = 1e-10\natol = 1e-12\n")):
        out = tmp_path / interface
        res = co.run(with_plant_interface(tmp_path, config, interface, more), out=out)
        assert res.status == "completed"
        runs[interface] = table(out)
    (names, cs), (names_me, me) = runs["cs"], runs["me"]
    assert names == names_me and cs.shape == me.shape and len(cs) == 418
    for angle in ("plant.q", "plant.theta"):
        i = names.index(angle)
        assert np.max(np.abs(me[:, i] - cs[:, i])) <= 1e-6, angle


@pytest.mark.slow
def test_paper_loop_with_the_physical_avsa_plant_as_me_gives_the_cs_rmse(tmp_path):
    """CVODE at the tolerances of the FMU's own integrator (its rtol 1e-8,
    atol 1e-10 parameters); at CVODE's default rtol 1e-6 the RMSE moves by
    7.7e-3 deg (the loop's switching amplifies the difference)."""
    project_fmu("AVSAPlant")
    config = CONFIGS / "paper_5_1_gaham.toml"
    rmse = {}
    for interface, tolerances in (("cs", ""), ("me", "rtol = 1e-8\natol = 1e-10\n")):
        cfg = with_plant_interface(tmp_path, config, interface,
                                   tolerances + "[components.plant.parameters]\nmodel = \"physical\"\n")
        res = co.run(cfg, out=tmp_path / interface)
        assert res.status == "completed"
        metrics = json.loads((tmp_path / interface / "metrics.json").read_text())
        rmse[interface] = metrics["rmse"]["position"]["display_value"]
    assert abs(rmse["me"] - rmse["cs"]) <= 1e-3, rmse
