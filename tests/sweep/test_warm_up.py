"""The sweep's warm-up runs once per process, before any point and never beside one, even
when the worker plugin and the tasks come from several threads at once."""
from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from monopod.sweep import point

POINT = {"controller": "xmp2", "terrain": "moderate", "max_lambda": 2.0, "h_des": 0.33,
         "xdot_des": 0.8, "h0": 0.33, "xdot0": 0.8, "duration": 1.0}


class Log(list):
    """The calls; fail_warm_up: the warm-up raises too."""

    fail_warm_up = False


@pytest.fixture
def calls(monkeypatch):
    """closed_loop replaced by a slow stand-in that logs (kind, start, end) of every call:
    'warm-up' for the warm-up's duration, 'point' for a point's; the process not yet warm."""
    log = Log()

    def stand_in(controller, terrain, *, duration, **kw):
        start = time.perf_counter()
        time.sleep(0.2)
        kind = "warm-up" if duration == point.WARM_UP_DURATION_S else "point"
        log.append((kind, start, time.perf_counter()))
        if kind == "point" or log.fail_warm_up:
            raise RuntimeError(f"stand-in {kind}")   # a point becomes an 'error' row

    monkeypatch.setattr(point, "closed_loop", stand_in)
    monkeypatch.setattr(point, "_warm_up_done", threading.Event())
    return log


def test_tasks_wait_for_a_warm_up_under_way_and_it_runs_once(calls):
    with ThreadPoolExecutor(3) as pool:
        plugin = pool.submit(point.warm_up)     # the worker plugin, as the process starts
        time.sleep(0.05)
        tasks = [pool.submit(point.run_batch, "simulate", [POINT], [f"k{i}"], False)
                 for i in range(2)]
        plugin.result()
        rows = [task.result() for task in tasks]
    assert [kind for kind, *_ in calls].count("warm-up") == 1
    (_, _, warm_end), = [c for c in calls if c[0] == "warm-up"]
    points = [c for c in calls if c[0] == "point"]
    assert len(points) == 2 and all(start >= warm_end for _, start, _ in points)
    assert [row["error"] for (_, row, _), in rows] == ["RuntimeError: stand-in point"] * 2


def test_a_plugin_after_the_first_task_does_nothing(calls):
    point.run_batch("simulate", [POINT], ["k"], False)     # the task warms the process up
    point.warm_up()                                         # a reused client's plugin
    assert [kind for kind, *_ in calls] == ["warm-up", "point"]


def test_a_failed_warm_up_is_not_retried_and_the_points_record_it(calls):
    calls.fail_warm_up = True
    (_key, row, _blob), = point.run_batch("simulate", [POINT], ["k"], False)
    assert row["status"] == "error" and row["error"] == "RuntimeError: stand-in point"
    point.run_batch("simulate", [POINT], ["k2"], False)
    assert [kind for kind, *_ in calls] == ["warm-up", "point", "point"]
