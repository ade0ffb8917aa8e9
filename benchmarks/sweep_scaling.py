"""The sweep engine's scaling: one 40-point study run by the same 2 warm worker processes,
once on one of them and once on both, as interleaved pairs (1 worker, 2 workers, 1, 2, ...).

One LocalCluster of 2 workers is started for the whole benchmark; before any timing every
worker loads the generated functions (the engine's WarmUp) and runs one point of the study.
A side is restricted to its workers by a dask annotation (both sides are, so that the
scheduler treats their tasks alike), and both sides run the same tasks (the 2-worker batch
size). Prints, per side, the median run: wall time from the first submission to the last
result (run_sweep's run_s), mean point wall and CPU time, and the per-task overhead, the
workers' time not spent inside points, (wall time × workers − Σ point wall times) / tasks;
then the scheduler's round trip (no-op tasks), CPU time per point on each side, the load
average and, last, `sweep scaling (2 workers vs 1): X.XX (median of n interleaved pairs,
min–max A–B)`, the pair ratios being the 1-worker wall time over the 2-worker one. A
point's wall time well above its CPU time means that other processes had the cores.
"""
from __future__ import annotations

import os
import statistics
import tempfile
import time

import dask
from distributed import Client, LocalCluster, as_completed

from benchmarks._pairs import REPEATS, describe, standalone
from monopod.sweep.engine import WarmUp, points_per_task, run_sweep
from monopod.sweep.point import run_batch
from monopod.sweep.spec import study_from_dict

STUDY = {"study": {"name": "bench", "kind": "simulate", "duration": 3.0},
         "grid": {"controller": ["xmp2", "xmp2_full"], "kg": [2.8e5, 5e5],
                  "h_des": [0.31, 0.335], "xdot_des": [0.4, 0.6, 0.8, 1.0, 1.2]}}
"""40 points of 3 s on stiffer ground, where x-MP-II does not fall (full-length runs)."""
WORKERS = 2
SHARED_CORE = 0.8
"""Below this CPU time over wall time of the points, the cores were shared (a note says so)."""


def _noop() -> None:
    """A task that does nothing: its round trip is the scheduler's cost per task."""


def round_trip_s(client: Client, tasks: int = 400) -> float:
    """Wall time per no-op task (s) on the client's cluster."""
    client.gather([client.submit(_noop, pure=False) for _ in range(20)])  # warm
    started = time.perf_counter()
    for _ in as_completed([client.submit(_noop, pure=False) for _ in range(tasks)]):
        pass
    return (time.perf_counter() - started) / tasks


def warm_every_worker(client: Client) -> list[str]:
    """Load the generated functions on every worker and run the study's first point on
    each; the workers' addresses."""
    client.register_plugin(WarmUp())
    addresses = sorted(client.scheduler_info()["workers"])
    study = study_from_dict(STUDY)
    client.gather([client.submit(run_batch, study.kind, [study.points[0]], [study.keys[0]],
                                 False, workers=[a], pure=False) for a in addresses])
    return addresses


def timed_sweep(client: Client, workers: list[str], batch_size: int):
    """The study run on `workers` only (a fresh output folder): run_sweep's SweepOutcome."""
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as out, \
            dask.annotate(workers=workers, allow_other_workers=False):
        return run_sweep(STUDY, out, client=client, batch_size=batch_size, progress=False,
                         log=lambda _: None)


def _side_row(workers: int, runs: list) -> str:
    """The printed row of one side: its median run, and every run's wall time."""
    median_run = statistics.median_low(o.run_s for o in runs)
    outcome = next(o for o in runs if o.run_s == median_run)
    point_s = outcome.table["wall_s"]
    overhead = (outcome.run_s * workers - point_s.sum()) / outcome.tasks
    size = len(outcome.table) / outcome.tasks
    return (f"{workers} worker(s): {len(outcome.table)} points in {outcome.tasks} tasks "
            f"({size:.1f} points per task), {outcome.run_s:.2f} s (median run; runs "
            f"{', '.join(f'{o.run_s:.2f}' for o in runs)} s); mean point "
            f"{point_s.mean():.3f} s wall, {outcome.table['cpu_s'].mean():.3f} s CPU; "
            f"per-task overhead {1e3 * overhead:.1f} ms = "
            f"{overhead / point_s.mean():.3f} of the mean point time "
            f"({overhead / (size * point_s.mean()):.3f} of a task's work)")


def main(repeats: int = REPEATS) -> None:
    study = study_from_dict(STUDY)
    batch_size = points_per_task(study.kind, [p["duration"] for p in study.points],
                                 len(study.points), WORKERS)
    with LocalCluster(n_workers=WORKERS, processes=True, threads_per_worker=1,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:
        addresses = warm_every_worker(client)
        sides = {1: addresses[:1], WORKERS: addresses}
        runs = {n: [] for n in sides}
        for _ in range(repeats):            # interleaved pairs: 1 worker, then 2 workers
            for n, workers in sides.items():
                runs[n].append(timed_sweep(client, workers, batch_size))
        trip = round_trip_s(client)
    for n, outcomes in runs.items():
        print(_side_row(n, outcomes))
    mean_point = statistics.median(o.table["wall_s"].mean() for o in runs[WORKERS])
    print(f"scheduler round trip per task (no-op tasks, {WORKERS} workers): {1e3 * trip:.2f} "
          f"ms = {trip / mean_point:.4f} of the mean point time")
    cpu = {n: statistics.median(o.table["cpu_s"].mean() for o in outcomes)
           for n, outcomes in runs.items()}
    print(f"CPU time per point, 1 vs {WORKERS} workers (median over the runs): {cpu[1]:.3f} "
          f"vs {cpu[WORKERS]:.3f} s (if each worker had a core to itself, {WORKERS} workers "
          f"would go {WORKERS * cpu[1] / cpu[WORKERS]:.2f}x as fast, before the parent's "
          "share and the last tasks' imbalance)")
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"load average during the runs: {load} on {os.cpu_count()} cores (other processes "
          "compete with the workers: the ratio is only meaningful on an idle machine)")
    pairs = list(zip(runs[1], runs[WORKERS], strict=True))
    ratios = [one.run_s / two.run_s for one, two in pairs]
    print(f"pairs (1 worker / {WORKERS} workers): " + "; ".join(
        f"{one.run_s:.2f}/{two.run_s:.2f} s = {one.run_s / two.run_s:.2f}, mean point "
        f"{one.table['wall_s'].mean():.3f}/{two.table['wall_s'].mean():.3f} s wall, "
        f"{one.table['cpu_s'].mean():.3f}/{two.table['cpu_s'].mean():.3f} s CPU"
        for one, two in pairs))
    # The ratio cannot exceed the worker count: both sides run the same points, so with the
    # same work per point (wall time w_i) one worker takes T1 = Σ w_i plus its idle time
    # between tasks (a scheduler round trip, ~ms, per task), running them one after
    # another, and WORKERS workers, each running at most one point at a time, take
    # T2 >= Σ w_i / WORKERS; hence T1 / T2 <= WORKERS, up to those round trips. A pair above
    # it means that its points took longer on the 1-worker side (other processes' load
    # while it ran, or cold workers or caches): the pair did not measure scaling. The pairs
    # line shows each side's mean point wall and CPU time, whether the work per point or
    # only the cores' availability changed.
    core_share = {n: statistics.median(o.table["cpu_s"].sum() / o.table["wall_s"].sum()
                                       for o in outcomes) for n, outcomes in runs.items()}
    if min(core_share.values()) < SHARED_CORE:
        print("the points ran at " + " and ".join(
            f"{share:.0%} of a core with {n} worker(s)" for n, share in core_share.items())
            + " (CPU over wall time): other processes had the cores, so the ratio measures "
            "the machine's load more than the engine")
    above = [r for r in ratios if r > WORKERS]
    if above:
        print(f"MEASUREMENT PROBLEM: {len(above)} of {len(ratios)} pair ratios exceed "
              f"{WORKERS}, the most {WORKERS} workers can give "
              f"({', '.join(f'{r:.2f}' for r in above)}): its points took longer on the "
              "1-worker side (see the pairs' mean point times), not the same work under the "
              "same conditions")
    print(f"sweep scaling ({WORKERS} workers vs 1): {describe(ratios)}")


if __name__ == "__main__":
    standalone(main, __doc__.splitlines()[0])
