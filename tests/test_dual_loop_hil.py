"""The DualLoopController on a HIL target: scenario 5.1 on the physical rig with the
controller swapped for its proxy (one line of the config) over UDP loopback gives the
in-process trajectories to the last bit."""
import textwrap

import numpy as np

import orchestration as co
from test_hil_support import HIL_FMUS, ROOT, build_hil, targets  # noqa: F401

CONFIG = ROOT / "orchestration" / "configs" / "rig_5_1.toml"


def test_rig_5_1_swap_is_bit_identical(tmp_path, targets):  # noqa: F811
    paths = build_hil(ROOT / "c_src" / "models" / "DualLoopController", out=HIL_FMUS)
    reference = co.run(CONFIG, out=False, stop=12.0)
    target = targets(paths["target"], udp=True)
    cfg = tmp_path / "hil_rig_5_1.toml"
    cfg.write_text(textwrap.dedent(f"""\
        include = "{CONFIG}"
        [components.ctl]
        fmu = "{HIL_FMUS / 'DualLoopControllerProxy.fmu'}"
        [components.ctl.parameters]
        port = {target.port}
        deadline = 1.0
        """))
    swapped = co.run(cfg, out=False, stop=12.0)
    assert swapped.status == reference.status == "completed"
    for name in reference.names:
        a, b = np.asarray(reference[name]), np.asarray(swapped[name])
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    assert np.ptp(np.asarray(swapped["plant.stiffness"])) > 20.0, "the stiffness steps were followed"
