"""Simulations in threads of one process: four closed-loop runs at once give, bit for bit,
the runs done one after the other (each thread builds its own integrators and their work
memory: monopod.functions.PerThread), and a failed event location is a typed error."""
from __future__ import annotations

import io
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from monopod import studies
from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.functions import PerThread
from monopod.params import SOFT, STIFF
from monopod.sim import SimulationError, flight_state, simulate
from monopod.sim import events as ev

# (controller, terrain, h_des m, xdot_des m/s, duration s): both controllers, both grounds,
# four set points
RUNS = (("xmp2_robust", SOFT, 0.33, 0.8, 2.5), ("xmp2", STIFF, 0.33, 0.6, 2.5),
        ("xmp2_robust", STIFF, 0.34, 1.0, 2.5), ("xmp2", SOFT, 0.32, 0.5, 2.5))
ARRAYS = ("t", "q", "qdot", "tau")


def closed_loop(run):
    name, terrain, h_des, xdot_des, duration = run
    return studies.closed_loop(name, terrain, h_des=h_des, xdot_des=xdot_des,
                               duration=duration)


def event_table(result) -> tuple[list, np.ndarray]:
    """The events as (kinds, array of time, q, qdot)."""
    return ([e.kind for e in result.events],
            np.array([np.concatenate(([e.t], e.q, e.qdot)) for e in result.events]))


def test_four_runs_in_four_threads_equal_the_serial_runs_bit_for_bit():
    serial = [closed_loop(run) for run in RUNS]
    together = threading.Barrier(len(RUNS))   # every thread starts at once

    def closed_loop_in_step(run):
        together.wait()
        return closed_loop(run)

    with ThreadPoolExecutor(len(RUNS)) as pool:
        threaded = list(pool.map(closed_loop_in_step, RUNS))
    for run, one, other in zip(RUNS, serial, threaded, strict=True):
        assert one.error is None and other.error is None, run
        assert one.result.status == other.result.status == "complete"
        assert one.result.t[-1] == pytest.approx(run[-1])
        for name in ARRAYS:
            assert np.array_equal(getattr(one.result, name), getattr(other.result, name)), \
                (run, name)
        kinds, table = event_table(one.result)
        other_kinds, other_table = event_table(other.result)
        assert kinds == other_kinds and np.array_equal(table, other_table), run
        assert one.result.stats["integrator_calls"] == other.result.stats["integrator_calls"]
        assert one.result.stats["integrator_steps"] == other.result.stats["integrator_steps"]


def test_each_thread_builds_its_own_values_once():
    cache = PerThread()
    built = []

    def value():
        built.append(threading.get_ident())
        return object()

    mine = [cache.get("key", value), cache.get("key", value)]
    with ThreadPoolExecutor(1) as pool:
        theirs = pool.submit(lambda: [cache.get("key", value), cache.get("key", value)]).result()
    assert mine[0] is mine[1] and theirs[0] is theirs[1] and mine[0] is not theirs[0]
    assert len(built) == 2 and built[0] != built[1]
    cache.clear()   # every thread's values are forgotten
    assert cache.get("key", value) is not mine[0] and len(built) == 3


def test_locate_without_a_guard_is_a_typed_error():
    with pytest.raises(ev.EventLocationError, match="no guard to locate") as info:
        ev.locate(lambda s: None, [], 1e-3, np.ones(1), -np.ones(1), 1e-9,
                  origin=(0.25, np.zeros(2)))
    assert info.value.t == 0.25 and np.array_equal(info.value.x, np.zeros(2))
    assert isinstance(info.value, RuntimeError)


def test_a_failed_event_location_stops_the_run_with_its_partial_result(monkeypatch):
    """The hybrid loop turns an EventLocationError into a SimulationError that carries the
    state and the partial result (as it does an integrator failure)."""
    def no_root(dae, p, t, X, Z, k, before, guard_idx, active, tol):
        raise ev.EventLocationError("no active guard falls", float(t[k - 1]), X[:, k - 1],
                                    ["g_td"])

    monkeypatch.setattr(ev, "locate_in_chunk", no_root)
    robot = studies.robot_for(SOFT)
    controller = make_controller("xmp2", robot, Targets(0.33, 0.8))
    with pytest.raises(SimulationError, match=r"event location from t = .* no active guard") \
            as info:
        simulate(robot, SOFT, controller, flight_state(robot, 0.33, 0.8), 1.0,
                 Targets(0.33, 0.8))
    error = info.value
    assert isinstance(error.__cause__, ev.EventLocationError)
    assert error.mode == "flight" and error.t < 1.0
    assert error.result is not None and len(error.result.t) > 1
    assert error.result.status.startswith("error: event location")


def test_the_main_threads_stderr_capture_passes_other_threads_writes_on():
    """While the main thread keeps SUNDIALS' messages of its integrator call, a message
    another thread writes meanwhile reaches the stream, not the main thread's error."""
    kept, printed = io.StringIO(), io.StringIO()
    capture = ev._MainThreadKept(kept, printed)
    capture.write("main thread's message\n")
    other = threading.Thread(target=capture.write, args=("other thread's message\n",))
    other.start()
    other.join()
    assert kept.getvalue() == "main thread's message\n"
    assert printed.getvalue() == "other thread's message\n"
