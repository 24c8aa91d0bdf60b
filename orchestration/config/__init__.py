"""The config files: reading them with includes and key locations, the format
(keys, types, Config), units."""

from .schema import Config, load_config

__all__ = ["Config", "load_config"]
