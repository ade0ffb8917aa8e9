"""The sweep engine: a study's points as tasks on dask.distributed, each result stored as it
arrives.

The default cluster is a LocalCluster with one worker process per core (processes, one thread
each: CasADi objects do not pickle, and IPOPT runs one solve at a time per process);
`scheduler` (or the environment's DASK_SCHEDULER_ADDRESS) runs the same study on an existing
cluster, whose workers need monopod installed and may run several threads each (the
simulator keeps its integrators per thread, IPOPT solves take turns under a process-wide
lock: docs/ARCHITECTURE.md, "Threads and processes"). Tasks carry plain parameters only
(point.run_batch); every worker process warms up once, before its first point and never
beside one (WarmUp, point.warm_up). Short points go several to
a task (points_per_task), so that the scheduler's ~1 ms per task stays well under 5 % of the
work. Results arrive through `as_completed` and go to the store one batch at a time
(store.ResultStore): Ctrl-C, a killed worker or a crash loses no finished point.
"""
from __future__ import annotations

import logging
import math
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from distributed import Client, KilledWorker, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin
from tqdm import tqdm

from monopod import stopping
from monopod.sweep.point import STATUSES, run_batch, warm_up
from monopod.sweep.spec import SweepStudy, load_study, study_from_dict
from monopod.sweep.store import ResultStore

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
CONNECT_TIMEOUT_S = 20.0
"""How long to wait for an existing scheduler (s)."""
TARGET_TASK_S = 1.0
"""Work per task (s) that batching aims at: ~1000 times the scheduler's per-task cost."""
WALL_PER_SIMULATED_S = 0.06
"""Wall time per simulated second of a closed-loop Detailed Model run (s/s; ~0.3-0.4 s for a
6 s x-MP-II run on this kind of machine): the batch-size estimate."""
TASKS_PER_WORKER = 8
"""At least this many tasks per worker, so that the last ones balance the load."""


class WarmUp(WorkerPlugin):
    """Compiles and loads the generated functions when a worker process starts
    (point.warm_up: once per process, never beside a task; a task that arrives first warms
    up itself and this then does nothing)."""

    name = "monopod-warm-up"

    def setup(self, worker) -> None:
        """Warm the worker process up (point.warm_up) when it starts."""
        warm_up()


@dataclass(kw_only=True)
class SweepOutcome:
    """What a sweep did.

    study; out: the output folder; table: the study's rows (results.parquet, in the study's
    order, points not finished missing); skipped: points already finished before this run;
    ran: points finished by this run; tasks: tasks submitted; run_s: wall time from the
    first submission to the last result (s); workers: worker processes used; counts: the
    table's points per status (point.STATUSES).
    """

    study: SweepStudy
    out: Path
    table: pd.DataFrame
    skipped: int
    ran: int
    tasks: int = 0
    run_s: float = 0.0
    workers: int = 0
    counts: dict = field(init=False)

    def __post_init__(self) -> None:
        self.counts = {s: int((self.table["status"] == s).sum()) for s in STATUSES}


def points_per_task(kind: str, durations: list[float], n_points: int, n_workers: int) -> int:
    """Points per task.

    Parameters
    ----------
    kind : str
        'simulate', 'optimize' or 'envelope'.
    durations : list of float
        Simulated time of each point to run (s).
    n_points, n_workers : int

    Returns
    -------
    int
        About TARGET_TASK_S of estimated work for closed-loop runs (one for optimisations
        and envelope points, ~1 s or more each), and at least TASKS_PER_WORKER tasks per worker.
    """
    if kind != "simulate" or not durations:
        return 1
    estimate = WALL_PER_SIMULATED_S * sum(durations) / len(durations)
    size = max(1, round(TARGET_TASK_S / estimate))
    return max(1, min(size, math.ceil(n_points / (TASKS_PER_WORKER * max(n_workers, 1)))))


def run_sweep(study: SweepStudy | str | Path | dict, out: str | Path, *,
              client: Client | None = None, workers: int | None = None,
              scheduler: str | None = None, keep_runs: bool = False,
              batch_size: int | None = None, progress: bool | None = None,
              overwrite: bool = False, on_batch=None, log=print) -> SweepOutcome:
    """Run every point of `study` not yet finished in `out`.

    Parameters
    ----------
    study : a SweepStudy, a study file's path or a dict of its sections.
    out : the output folder (store.ResultStore; StoreError if unusable, in use, or holding
        another study's results).
    client : an existing dask Client to use (not closed here); else `scheduler` (an address
        such as tcp://host:8786, default the environment's DASK_SCHEDULER_ADDRESS) is
        connected to, else a LocalCluster of `workers` processes (default: one per core) is
        started and closed at the end.
    keep_runs : also store each point's full result as out/runs/<key>.npz.
    batch_size : points per task (default points_per_task).
    progress : a tqdm bar (True), a line per ~5 % of the points (False); default: the bar
        when stdout is a terminal.
    overwrite : `out` holds another study's results: delete them and run this study.
    on_batch : called with the stored (key, point, row, npz) list after every batch.
    log : where the one-line messages go.

    Returns
    -------
    SweepOutcome. Ctrl-C (KeyboardInterrupt; SIGTERM in a command) stops the sweep after
    storing what finished and is raised again. sweep.json says how many of the study's
    points are stored ("points_done") and whether all are ("complete").
    """
    if isinstance(study, (str, Path)):
        study = load_study(study)
    elif isinstance(study, dict):
        study = study_from_dict(study)
    with ResultStore(out, study, overwrite=overwrite, log=log) as store:
        finished = store.finished_keys()
        todo = [(k, p) for k, p in zip(study.keys, study.points, strict=True) if k not in finished]
        skipped = len(study.points) - len(todo)
        log(f"sweep {study.name!r}: {len(study.points)} points, {skipped} already finished "
            f"in {store.out} (skipped), {len(todo)} to run")
        tasks, run_s, n_workers = 0, 0.0, 0
        try:
            if todo:
                with connect(client, workers, scheduler) as active:
                    n_workers = len(active.scheduler_info()["workers"]) or (workers or 1)
                    size = batch_size or points_per_task(
                        study.kind, [p.get("duration", 0.0) for _, p in todo], len(todo),
                        n_workers)
                    tasks, run_s = _run(active, study, store, todo, size, keep_runs,
                                        progress, on_batch, log)
            stopping.check()   # a signal while the cluster closed: the sweep is stopped
            stopping.finish()
        except KeyboardInterrupt:
            store.compact()
            done = len(_study_rows(store.read(), study))
            store.mark(done=done, complete=done == len(study.points))
            log(f"sweep {study.name!r}: interrupted with {done} of {len(study.points)} "
                f"points stored in {store.results_path}; a rerun goes on from there")
            raise
        finally:
            store.compact()
        table = _study_rows(store.read(), study)
        store.mark(done=len(table), complete=len(table) == len(study.points))
    outcome = SweepOutcome(study=study, out=Path(out), table=table, skipped=skipped,
                           ran=len(table) - skipped, tasks=tasks, run_s=run_s, workers=n_workers)
    log(f"sweep {study.name!r}: {len(table)} of {len(study.points)} points in "
        f"{store.results_path} (" + ", ".join(f"{s} {n}" for s, n in outcome.counts.items())
        + ")")
    return outcome


def _study_rows(table: pd.DataFrame, study: SweepStudy) -> pd.DataFrame:
    order = {k: i for i, k in enumerate(study.keys)}
    mine = table[table["key"].isin(order)]
    return mine.iloc[mine["key"].map(order).argsort()].reset_index(drop=True)


@contextmanager
def connect(client: Client | None = None, workers: int | None = None,
            scheduler: str | None = None):
    """The dask client to use, as run_sweep chooses it (`client`, else `scheduler` or the
    environment's DASK_SCHEDULER_ADDRESS, else a LocalCluster of `workers` single-threaded
    processes), its workers warmed up; one this function made is closed (with its
    cluster) at the end. A context manager, for work that runs beside a sweep on the same
    workers."""
    if client is not None:
        _warm_up_workers(client)
        yield client
        return
    address = scheduler or os.environ.get(SCHEDULER_ENV)
    if address:
        try:
            made = Client(address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"scheduler = {address!r}: cannot connect ({exc})") from None
        cluster = None
    else:
        cluster = None
        try:
            # dashboard_address ":0": any free port, no clash. The workers' own logs are
            # silenced but for CRITICAL: what they log as errors is the shutdown of a stopped
            # sweep (heartbeats to a scheduler that is closing); a point that fails is an
            # 'error' row with its message, and a lost worker's points run again elsewhere
            with _workers_ignore_ctrl_c():
                cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                       processes=True, threads_per_worker=1,
                                       dashboard_address=":0", silence_logs=logging.CRITICAL)
        except KeyboardInterrupt:   # a stop that came while the workers started
            if cluster is not None:
                cluster.close()
            raise
        made = Client(cluster)
    try:
        _warm_up_workers(made)
        yield made
    finally:
        made.close()
        if cluster is not None:
            cluster.close()


def _warm_up_workers(client: Client) -> None:
    """Register WarmUp on every worker, present and future. It only saves the first point's
    load time, so a worker that cannot be reached now (restarting, or busy finishing a task
    cancelled by an interrupted sweep) is left to load the functions on its first task."""
    try:
        client.register_plugin(WarmUp())
    except OSError:  # distributed's CommClosedError is an OSError
        pass


@contextmanager
def _workers_ignore_ctrl_c():
    """Start worker processes with SIGINT ignored (they inherit it): Ctrl-C at a terminal
    reaches the whole process group, and only this process should handle it, by storing what
    finished and closing the cluster. A Ctrl-C in the second or two while the workers start
    is therefore not seen (nothing is stored yet; the sweep goes on and says so as it
    finishes); a SIGTERM then is held back and raised again once they run."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = []
    previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    previous_term = signal.signal(signal.SIGTERM, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous_int)
        signal.signal(signal.SIGTERM, previous_term)
        if held:
            signal.raise_signal(held[0])


def _run(client: Client, study: SweepStudy, store: ResultStore, todo: list, size: int,
         keep_runs: bool, progress: bool | None, on_batch, log) -> tuple[int, float]:
    """Submit the batches, store each as it arrives; (tasks submitted, wall time s)."""
    points = dict(todo)

    def submit(keys: list[str]):
        return client.submit(run_batch, study.kind, [points[k] for k in keys], keys, keep_runs,
                             pure=False)

    batches = {}
    started = time.perf_counter()
    for i in range(0, len(todo), size):
        keys = [k for k, _ in todo[i:i + size]]
        batches[submit(keys)] = keys
    tasks = len(batches)
    meter = Progress(len(todo), study.name, bar=sys.stdout.isatty() if progress is None
                     else progress, log=log)
    queue = as_completed(list(batches))
    try:
        for future in queue:
            keys = batches.pop(future)
            try:
                results = future.result()
            except KilledWorker as exc:
                if len(keys) > 1:  # find the point that kills its worker: one per task
                    for key in keys:
                        retry = submit([key])
                        batches[retry] = [key]
                        queue.add(retry)
                    tasks += len(keys)
                    continue
                results = [(keys[0], {"status": "error", "wall_s": math.nan, "cpu_s": math.nan,
                                      "error": f"the worker process died running this "
                                               f"point ({type(exc).__name__}: {exc})"}, None)]
            stored = [(key, points[key], row, blob) for key, row, blob in results]
            store.append(stored)
            meter.update([row["status"] for _, _, row, _ in stored])
            if on_batch is not None:
                on_batch(stored)
    except BaseException:
        for future in batches:
            future.cancel()
        raise
    finally:
        meter.close()
    return tasks, time.perf_counter() - started


class Progress:
    """Points done and failed (fell, stopped, error), rate and ETA: a tqdm bar on a terminal,
    else a plain line every ~5 % of the points."""

    LINES = 20

    def __init__(self, total: int, name: str, *, bar: bool, log=print):
        self.total, self.name, self.log = total, name, log
        self.counts = dict.fromkeys(STATUSES, 0)
        self.done = 0
        self.every = max(1, math.ceil(total / self.LINES))
        self.started = time.perf_counter()
        self.bar = tqdm(total=total, desc=name, unit="pt") if bar else None

    def update(self, statuses: list[str]) -> None:
        """Count finished points by status (point.STATUSES) and refresh the bar or log a line."""
        before = self.done
        for status in statuses:
            self.counts[status] += 1
        self.done += len(statuses)
        failed = self.done - self.counts["ok"]
        if self.bar is not None:
            self.bar.set_postfix(failed=failed, refresh=False)
            self.bar.update(len(statuses))
        elif self.done // self.every > before // self.every or self.done == self.total:
            elapsed = time.perf_counter() - self.started
            rate = self.done / elapsed if elapsed > 0 else math.inf
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            self.log(f"{self.name}: {self.done}/{self.total} points ("
                     + ", ".join(f"{s} {n}" for s, n in self.counts.items())
                     + f"), {rate:.2f} points/s, ETA {eta:.0f} s")

    def close(self) -> None:
        """Close the tqdm bar, if any."""
        if self.bar is not None:
            self.bar.close()
