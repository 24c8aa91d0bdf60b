"""The Modelica Association's Reference FMUs as co-simulation components:
those built from the pinned copy of their sources (c_src/thirdparty,
`make reference-fmus`, both interfaces as released), or, with
COSIM_REFERENCE_FMUS set, a folder with fmi2/ and fmi3/ holding .fmu files
built elsewhere (e.g. a release's)."""

import os
from pathlib import Path

import fmpy
import numpy as np
import pytest

import orchestration as co
from support.cosim_helpers import write_config
from support.reference_fmus import reference_fmu

BASE = os.environ.get("COSIM_REFERENCE_FMUS")


def ref(version, name):
    if not BASE:
        return reference_fmu(version, name, "both")
    path = Path(BASE) / f"fmi{version}" / f"{name}.fmu"
    if not path.is_file():
        pytest.skip(f"{path} not built")
    return path


@pytest.mark.parametrize("version", [2, 3])
def test_feedthrough_every_type_runs(tmp_path, version):
    cfg = write_config(tmp_path, """
        [simulation]
        step = 0.1
        [components.m]
        fmu = "{FMU}"
        """, FMU=ref(version, "Feedthrough"))
    res = co.run(cfg, out=tmp_path / "out")
    assert res.status == "completed"
    assert res["m.String_output"][0] == "Set me!"


@pytest.mark.parametrize("version, t_end", [(2, 9.0), (3, 9.0)])
def test_stair_terminates(tmp_path, version, t_end):
    cfg = write_config(tmp_path, """
        [simulation]
        [components.m]
        fmu = "{FMU}"
        """, FMU=ref(version, "Stair"))
    res = co.run(cfg, out=False)
    assert res.status == "terminated" and res.t_end == pytest.approx(t_end)
    assert res.time[-1] == pytest.approx(t_end)  # the row of the completed last step is kept


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", ["Dahlquist", "VanDerPol", "BouncingBall"])
def test_equal_to_fmpy(tmp_path, version, name):
    path = ref(version, name)
    cfg = write_config(tmp_path, """
        [simulation]
        [components.m]
        fmu = "{FMU}"
        """, FMU=path)
    res = co.run(cfg, out=False)
    de = co.check(co.load_config(cfg)).config.simulation
    out = [n.partition(".")[2] for n in res.names[1:]]
    r = fmpy.simulate_fmu(str(path), start_time=de.start, stop_time=de.stop, step_size=de.step,
                          output_interval=de.step, output=out)
    assert len(res.time) == len(r), f"{len(res.time)} rows against fmpy's {len(r)}: a run cut short"
    for name_ in out:
        np.testing.assert_allclose(res[f"m.{name_}"], r[name_], rtol=0, atol=1e-12)
