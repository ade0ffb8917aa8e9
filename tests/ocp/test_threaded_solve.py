"""Stride solves in threads of one process: each thread builds its own NLP (an Opti holds its
initial values and parameters) and IPOPT solves take turns (solver.IPOPT_LOCK: MUMPS is not
thread-safe; without the lock four such solves at once end in a segmentation fault), so two
solves at once give the serial answers bit for bit."""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from monopod import ocp
from monopod.ocp import solver
from monopod.params import SOFT, TABLE4_ROBOT

COARSE = ocp.OcpSettings(elements=(10, 6, 6, 10))
SET_POINTS = ((0.33, 0.8), (0.34, 0.7))   # (h_des m, xdot_des m/s)
ARRAYS = ("t", "q", "qdot", "tau", "F_t", "F_g", "torque", "durations")


@pytest.fixture(scope="module")
def guess():
    """x-MP-II's steady stride on soft ground at (0.33 m, 0.8 m/s)."""
    return ocp.xmp2_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8).guess


@pytest.mark.slow
def test_two_solves_in_two_threads_equal_the_serial_solves(guess, monkeypatch):
    solvers = []   # the thread of every solve that went through the lock
    real_lock = solver.IPOPT_LOCK

    class WatchedLock:
        """IPOPT_LOCK, noting the thread of every solve under it."""

        def __enter__(self):
            real_lock.acquire()
            solvers.append(threading.get_ident())

        def __exit__(self, *exc):
            real_lock.release()

    monkeypatch.setattr(solver, "IPOPT_LOCK", WatchedLock())

    def solve(set_point):
        h_des, xdot_des = set_point
        problem = ocp.StrideProblem(TABLE4_ROBOT, SOFT, h_des, xdot_des, objective="effort",
                                      settings=COARSE)
        return ocp.DirectCollocation(problem).solve(guess)

    serial = [solve(s) for s in SET_POINTS]
    together = threading.Barrier(2)   # both threads start at once

    def solve_in_step(set_point):
        together.wait()
        return solve(set_point)

    with ThreadPoolExecutor(2) as pool:
        threaded = list(pool.map(solve_in_step, SET_POINTS))
    assert len(solvers) == 4 and len(set(solvers[2:])) == 2   # every solve under the lock
    for one, other in zip(serial, threaded, strict=True):
        assert one.status == other.status == "Solve_Succeeded"
        assert one.iterations == other.iterations and one.cost == other.cost
        for name in ARRAYS:
            assert np.array_equal(getattr(one, name), getattr(other, name), equal_nan=True), \
                name   # F_t, F_g are NaN at the stance nodes by design
