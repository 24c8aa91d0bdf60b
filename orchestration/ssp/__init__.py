"""Systems as SSP 1.0 archives (System Structure and Parameterization): `cosim
export-ssp CONFIG OUT.ssp` writes a config as one, `cosim run X.ssp` runs one
(written by us or by another tool). README.md beside this file says what is
written, what is read and what is refused."""

from pathlib import Path

from ..config.schema import load_config


def load_system(path):
    """A config file or an .ssp archive -> Config."""
    if Path(path).suffix.lower() == ".ssp":
        from .importer import load_ssp

        return load_ssp(path)
    return load_config(path)
