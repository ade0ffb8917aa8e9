"""The sweep engine's scaling: one 40-point study on a local cluster of 1 and of 2 worker
processes, side by side (each twice, alternating, the faster kept: the machine is shared).

Prints `sweep scaling (2 workers vs 1): X.XX` (the 1-worker wall time over the 2-worker
one, from the first submission to the last result, cluster start-up excluded) and the
per-task overhead: the workers' time not spent inside points,
(wall time × workers − Σ point wall times) / tasks, as a fraction of the mean point time.
A point's wall time well above its CPU time means that other processes had the cores.
"""
from __future__ import annotations

import os
import tempfile
import time

from distributed import Client, LocalCluster, as_completed

from monopod.sweep.engine import run_sweep

STUDY = {"study": {"name": "bench", "kind": "simulate", "duration": 3.0},
         "grid": {"controller": ["xmp2", "xmp2_full"], "kg": [2.8e5, 5e5],
                  "h_des": [0.31, 0.335], "xdot_des": [0.4, 0.6, 0.8, 1.0, 1.2]}}
"""40 points of 3 s on stiffer ground, where x-MP-II does not fall (full-length runs)."""
REPEATS = 2


def _timed(workers: int):
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as out:
        return run_sweep(STUDY, out, workers=workers, progress=False, log=lambda _: None)


def _noop() -> None:
    """A task that does nothing: its round trip is the scheduler's cost per task."""


def round_trip_s(workers: int = 2, tasks: int = 400) -> float:
    """Wall time per no-op task (s) on a local cluster like the sweep's."""
    with LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:
        client.gather([client.submit(_noop, pure=False) for _ in range(20)])  # warm
        started = time.perf_counter()
        for _ in as_completed([client.submit(_noop, pure=False) for _ in range(tasks)]):
            pass
        return (time.perf_counter() - started) / tasks


def main() -> None:
    runs = {1: [], 2: []}
    for _ in range(REPEATS):
        for workers in (1, 2):
            runs[workers].append(_timed(workers))
    best = {w: min(outcomes, key=lambda o: o.run_s) for w, outcomes in runs.items()}
    for workers, outcome in best.items():
        point_s = outcome.table["wall_s"]
        overhead = (outcome.run_s * workers - point_s.sum()) / outcome.tasks
        size = len(outcome.table) / outcome.tasks
        print(f"{workers} worker(s): {len(outcome.table)} points in {outcome.tasks} tasks "
              f"({size:.1f} points per task), {outcome.run_s:.2f} s; mean point "
              f"{point_s.mean():.3f} s wall, {outcome.table['cpu_s'].mean():.3f} s CPU; "
              f"per-task overhead {1e3 * overhead:.1f} ms = "
              f"{overhead / point_s.mean():.3f} of the mean point time "
              f"({overhead / (size * point_s.mean()):.3f} of a task's work)")
    trip = round_trip_s()
    mean_point = best[2].table["wall_s"].mean()
    print(f"scheduler round trip per task (no-op tasks, 2 workers): {1e3 * trip:.2f} ms = "
          f"{trip / mean_point:.4f} of the mean point time")
    cpu = {w: o.table["cpu_s"].mean() for w, o in best.items()}
    print(f"CPU time per point, 1 vs 2 workers: {cpu[1]:.3f} vs {cpu[2]:.3f} s (if each "
          f"worker had a core to itself, 2 workers would go {2 * cpu[1] / cpu[2]:.2f}x as "
          "fast, before the parent's share and the last tasks' imbalance)")
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"load average during the runs: {load} on {os.cpu_count()} cores (other processes "
          "compete with the workers: the ratio is only meaningful on an idle machine)")
    print(f"sweep scaling (2 workers vs 1): {best[1].run_s / best[2].run_s:.2f}")


if __name__ == "__main__":
    main()
