"""Studies at scale: a grid of closed-loop runs or optimal strides on dask.distributed.

    from monopod import sweep
    outcome = sweep("study.toml", out="runs/soft")      # or a dict, or spec.SweepStudy
    outcome.table                                       # one row per point (pandas)

spec: study files and their checks (keys: what a point may set; draws: the [random] table);
point: one point, run in a worker; engine: the dask engine; store: the Parquet store and
resume; plots: maps of a metric over two inputs.
A script that starts the default local cluster needs the `if __name__ == "__main__":` guard
(its worker processes are spawned and import the main module).
"""
from __future__ import annotations

from pathlib import Path

from monopod.sweep.keys import StudyError
from monopod.sweep.spec import SweepStudy, load_study, parse_study, study_from_dict


def sweep(study: SweepStudy | str | Path | dict, out: str | Path, *, client=None,
          workers: int | None = None, scheduler: str | None = None, keep_runs: bool = False,
          progress: bool | None = None, overwrite: bool = False):
    """Run a study's points not yet finished in `out`.

    Parameters
    ----------
    study : SweepStudy, str, Path or dict
        The study: checked, a TOML file's path, or a dict of its sections.
    out : str or Path
        The output folder (results.parquet; see monopod.sweep.store).
    client : distributed.Client, optional
        An existing client (not closed here); else `scheduler`, else a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    scheduler : str, optional
        An existing scheduler's address, e.g. tcp://host:8786 (default: the environment's
        DASK_SCHEDULER_ADDRESS).
    keep_runs : bool
        Also keep each point's full result as out/runs/<key>.npz.
    progress : bool, optional
        A progress bar (True) or a line per ~5 % (False); default: the bar on a terminal.
    overwrite : bool
        `out` holds the results of another study (its recorded hash differs): delete them
        and run this one. Without it such a folder is refused; the same study resumes.

    Returns
    -------
    engine.SweepOutcome
        Its `table` (pandas) holds the study's rows. Raises StudyError (a ValueError) for a
        bad study, store.StoreError (a ValueError) for an unusable `out` (a file, in use by
        another sweep, another study's), and
        KeyboardInterrupt, after storing what finished, when interrupted.
    """
    # The engine imports dask.distributed, pandas and pyarrow (about a second): only when a
    # sweep runs, so that `import monopod` stays light.
    from monopod.sweep.engine import run_sweep
    return run_sweep(study, out, client=client, workers=workers, scheduler=scheduler,
                     keep_runs=keep_runs, progress=progress, overwrite=overwrite)


__all__ = ["sweep", "SweepStudy", "StudyError", "load_study", "parse_study", "study_from_dict"]
