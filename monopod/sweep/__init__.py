"""Studies at scale: a grid of closed-loop runs or optimal strides on dask.distributed.

    from monopod import sweep
    outcome = sweep("study.toml", out="runs/soft")      # or a dict, or spec.SweepStudy
    outcome.table                                       # one row per point (pandas)

spec: study files and their checks; point: one point, run in a worker; engine: the dask
engine; store: the Parquet store and resume; plots: maps of a metric over two inputs.
A script that starts the default local cluster needs the `if __name__ == "__main__":` guard
(its worker processes are spawned and import the main module).
"""
from __future__ import annotations

from pathlib import Path

from monopod.sweep.spec import StudyError, SweepStudy, load_study, parse_study, study_from_dict


def sweep(study: SweepStudy | str | Path | dict, out: str | Path, *, client=None,
          workers: int | None = None, scheduler: str | None = None, keep_runs: bool = False,
          progress: bool | None = None):
    """Run a study's points not yet finished in `out` and return the SweepOutcome
    (engine.run_sweep: client, workers, scheduler, keep_runs and progress there).

    Raises StudyError (a ValueError) for a bad study, store.StoreError (a ValueError) for an
    unusable `out`, KeyboardInterrupt after storing what finished when interrupted.
    """
    # The engine imports dask.distributed, pandas and pyarrow (about a second): only when a
    # sweep runs, so that `import monopod` stays light.
    from monopod.sweep.engine import run_sweep
    return run_sweep(study, out, client=client, workers=workers, scheduler=scheduler,
                     keep_runs=keep_runs, progress=progress)


__all__ = ["sweep", "SweepStudy", "StudyError", "load_study", "parse_study", "study_from_dict"]
