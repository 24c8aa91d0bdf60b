"""What a run leaves: the streamed recorder, Result with MAT and metrics.json,
metrics, plots."""
