"""libcosim (its own fixed-step master, via libcosimpy, a requirement)
composing the shipped FMUs for scenario 5.1 runs the same loop as our Jacobi
master: the robustness goals measured under Jacobi hold for libcosim users."""
import libcosimpy  # noqa: F401  (requirements.txt: imported, so a missing one fails, not skips)
import numpy as np
import pytest

import orchestration as co
from orchestration.studies.reproduce import libcosim_run, robustness as R


def test_libcosim_runs_scenario_5_1_as_our_jacobi_master():
    path = R.CONFIGS / "paper_5_1_gaham.toml"
    lc = libcosim_run.run(path)
    ours = co.run(R.loop_config(path, "jacobi"), out=False)
    for name in ("signals.theta_ref", "plant.theta"):
        np.testing.assert_allclose(lc[name], np.asarray(ours[name])[1:], rtol=0, atol=1e-9)  # rad
    assert R.rmse(lc) <= R.GOAL_JACOBI  # no limit cycle (22.7 deg with the exactly tuned table)


def test_libcosim_refuses_configs_whose_enumerations_it_would_drop():
    with pytest.raises(libcosim_run.Unsupported, match="pid.scheduling"):
        libcosim_run.run(R.CONFIGS / "paper_5_1_ls.toml")
