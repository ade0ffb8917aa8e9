"""A study on a dask worker that runs two tasks at once in two threads of one process gives
the rows of 1-thread workers: the simulator keeps its integrators per thread, the warm-up
never runs beside a task (docs/ARCHITECTURE.md, "Threads and processes")."""
from __future__ import annotations

import pandas as pd
import pytest
from distributed import Client, LocalCluster

from monopod.sweep import engine, study_from_dict

# the shape of the study that failed on 2-thread workers (x-MP-II robust at 0.33 m over
# ẋ 0.4-1.1 m/s and k_g 2e5/4e5), fewer points, shorter
STUDY = {"study": {"name": "threads", "kind": "simulate", "duration": 1.5},
         "fixed": {"controller": "xmp2_robust", "h_des": 0.33},
         "grid": {"kg": [2e5, 4e5], "xdot_des": [0.4, 0.75, 1.1]}}
TIMES = ["wall_s", "cpu_s"]


def rows_on(threads: int, out) -> pd.DataFrame:
    """The study's rows on one worker process with `threads` threads, one point per task."""
    with LocalCluster(n_workers=1, processes=True, threads_per_worker=threads,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:
        outcome = engine.run_sweep(study_from_dict(STUDY), out, client=client, batch_size=1,
                                   log=lambda _: None)
    assert outcome.ran == 6
    return outcome.table.drop(columns=TIMES)


@pytest.mark.slow
def test_a_two_thread_worker_gives_the_rows_of_a_one_thread_worker(tmp_path):
    one = rows_on(1, tmp_path / "one")
    two = rows_on(2, tmp_path / "two")
    assert (one["status"] == "ok").all(), one[["kg", "xdot_des", "status", "error"]]
    pd.testing.assert_frame_equal(two, one)
