"""@configs/NAME.toml names a shipped config from any folder: as a config, in an include
and as a sweep file's config."""
from pathlib import Path

import orchestration as co
from orchestration.sweep.spec import load_spec
from support.cosim_helpers import write_config

CONFIGS = Path(__file__).resolve().parents[1] / "orchestration" / "configs"


def test_at_configs_names_the_shipped_config_everywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert co.load_config("@configs/paper_5_1_gaham.toml").path == CONFIGS / "paper_5_1_gaham.toml"
    mine = write_config(tmp_path, 'include = "@configs/paper_5_1_gaham.toml"\n[simulation]\nstop = 1.2\n')
    cfg = co.load_config(mine)
    assert cfg.simulation.stop == 1.2 and cfg.components["pid"].fmu.resolve() == \
        (CONFIGS.parent.parent / "fmus" / "PIDScheduler.fmu").resolve()
    sweep = write_config(tmp_path, 'config = "@configs/paper_5_1_gaham.toml"\n[grid]\n"pid.V_limit" = [10, 12]\n',
                         name="sweep.toml")
    assert load_spec(sweep).config == CONFIGS / "paper_5_1_gaham.toml"
