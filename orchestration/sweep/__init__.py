"""Parameter sweeps and Monte Carlo studies of a config on Dask: `cosim sweep`
and orchestration.sweep(). spec.py reads the sweep file, points.py makes the
runs, worker.py runs them (and says how configs and FMUs reach the workers),
table.py writes the results, plots.py the figures, cluster.py opens Dask."""


def sweep(config, spec, out=None, workers=None, scheduler=None, resume=False, progress=None, timeout=10.0,
          plots=True, chunk=None, reuse=True):
    """Run a sweep (see run.sweep); imported on first use so that
    `import orchestration` does not load Dask and pyarrow."""
    from .run import sweep as run_sweep

    return run_sweep(config, spec, out=out, workers=workers, scheduler=scheduler, resume=resume,
                     progress=progress, timeout=timeout, plots=plots, chunk=chunk, reuse=reuse)


__all__ = ["sweep"]
