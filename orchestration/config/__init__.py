"""The config files: reading them with includes and key locations, the format
(keys, types, Config), units."""
