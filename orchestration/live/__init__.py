"""The live view: `cosim run --live` and `cosim view` (README.md)."""
