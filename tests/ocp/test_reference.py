"""The tracking controller's reference (monopod.ocp.reference): the LQR against an
independent Riccati solver, the cache's keys, that a set point is solved once, and that its
stride is a function of its inputs, not of what the cache holds (the chain in speed)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.controllers.tracking import TrackingController
from monopod.ocp import reference
from monopod.params import MODERATE, SOFT, TABLE4_ROBOT, permanent_deformation


def augmented(A, B):
    a = np.block([[A, np.zeros((2, 2))], [np.eye(2), np.eye(2)]])
    return a, np.vstack([B, np.zeros((2, 2))])


@pytest.mark.parametrize("A, B", [
    (np.array([[0.6, 0.1], [0.2, 0.9]]), np.array([[0.05, 0.002], [-0.8, 0.03]])),
    (np.array([[1.2, 0.0], [0.3, 1.05]]), np.array([[0.01, 0.004], [0.5, 0.02]])),
])
def test_the_lqr_gain_is_scipys_and_stabilises_the_map(A, B):
    a, b = augmented(A, B)
    q = np.diag(1.0 / np.square(reference.LQR_STATE_SCALES))
    r = np.diag(1.0 / np.square(reference.LQR_INPUT_SCALES))
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    expected = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    gain = reference.lqr_gain(A, B)
    assert gain == pytest.approx(expected, rel=1e-6, abs=1e-9)
    assert np.max(np.abs(np.linalg.eigvals(a - b @ gain))) < 1.0


def test_an_unstabilisable_map_is_refused():
    with pytest.raises(reference.NoReference, match="Riccati"):
        reference.lqr_gain(np.diag([2.0, 2.0]), np.zeros((2, 2)))


def test_the_cache_is_keyed_by_the_ground_not_its_name(tmp_path):
    same = replace(SOFT, name="another name")
    assert (reference.node_folder(TABLE4_ROBOT, SOFT, 0.33, tmp_path)
            == reference.node_folder(TABLE4_ROBOT, same, 0.33, tmp_path))
    others = [reference.node_folder(TABLE4_ROBOT, t, h, tmp_path)
              for t, h in ((SOFT, 0.34), (MODERATE, 0.33), (permanent_deformation(SOFT, 2.0), 0.33),
                           (replace(SOFT, mu_s=0.6, mu_c=0.5), 0.33))]
    stiffer = replace(TABLE4_ROBOT, k=1.1 * TABLE4_ROBOT.k)
    others.append(reference.node_folder(stiffer, SOFT, 0.33, tmp_path))
    assert len({reference.node_folder(TABLE4_ROBOT, SOFT, 0.33, tmp_path), *others}) == 6


class NotFound:
    exists, solution, status = False, None, "Infeasible_Problem_Detected"

    def __bool__(self):
        return False


def test_without_a_stride_the_failure_is_cached(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(reference, "stride_exists", lambda *a, **k: calls.append(a) or NotFound())
    for _ in range(2):
        with pytest.raises(reference.NoReference, match="no stride found"):
            reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, cache=tmp_path)
    # 0.8 m/s, then the chain's speeds 0.9, 1.0 and the anchor 1.1 m/s, each once
    assert [a[3] for a in calls] == [0.8, 0.9, 1.0, 1.1]


def test_the_verdict_is_cached_with_the_stride_the_planner_then_reads(tmp_path, monkeypatch):
    """stride_verdict and planned_stride at one set point solve it once between them, and
    the planned stride is the one planned from an empty cache."""
    calls, real = [], reference.stride_exists
    monkeypatch.setattr(reference, "stride_exists",
                        lambda *a, **k: calls.append(a[3]) or real(*a, **k))
    verdict = reference.stride_verdict(TABLE4_ROBOT, SOFT, 0.34, 0.8, cache=tmp_path / "a")
    assert verdict == (True, "Solve_Succeeded")
    planned = reference.planned_stride(TABLE4_ROBOT, SOFT, 0.34, 0.8, cache=tmp_path / "a")
    assert reference.stride_verdict(TABLE4_ROBOT, SOFT, 0.34, 0.8, cache=tmp_path / "a") == verdict
    assert calls == [0.8]
    alone = reference.planned_stride(TABLE4_ROBOT, SOFT, 0.34, 0.8, cache=tmp_path / "b")
    for key in ("t", "q", "torque", "effort"):
        np.testing.assert_array_equal(planned[key], alone[key], err_msg=key)


def test_a_verdict_without_a_stride_is_cached_too(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(reference, "stride_exists", lambda *a, **k: calls.append(a) or NotFound())
    for _ in range(2):
        assert reference.stride_verdict(TABLE4_ROBOT, SOFT, 0.33, 0.8, cache=tmp_path) == (
            False, "Infeasible_Problem_Detected")
    assert len(calls) == 1


@pytest.mark.parametrize("xdot, expected", [
    (0.0, 0.1), (0.7, 0.8), (0.75, 0.8), (1.0, 1.1), (1.05, 1.1), (1.2, 1.1), (1.25, 1.2),
    (1.3, 1.2), (2.5, 2.4)])
def test_the_chain_steps_towards_the_anchor_on_the_map_speeds(xdot, expected):
    assert reference.CHAIN_ANCHOR_MPS == 1.1 and reference.CHAIN_STEP_MPS == 0.1
    assert reference.chain_speed(xdot) == pytest.approx(expected, abs=1e-12)
    assert reference.chain_speed(reference.CHAIN_ANCHOR_MPS) is None


class Stride:
    """A stand-in for a StrideSolution: saves its speed and where it started from."""

    def __init__(self, xdot, start):
        self.xdot, self.start = xdot, start

    def save(self, file):
        np.savez(file, phases=np.array(["flight_down", "compression"]),
                 xdot=self.xdot, start=self.start)


def fake_solver(monkeypatch, direct_speeds):
    """stride_exists solves only at direct_speeds; a warm start records its start's speed."""
    calls = []

    class Found:
        exists, status = True, "Solve_Succeeded"

        def __init__(self, xdot):
            self.solution = Stride(xdot, "direct")

        def __bool__(self):
            return True

    def exists(robot, terrain, h, xdot):
        calls.append(("direct", xdot))
        return Found(xdot) if any(abs(xdot - v) < 1e-9 for v in direct_speeds) else NotFound()

    def warm(robot, terrain, h, xdot, path):
        with np.load(path) as data:
            start = float(data["xdot"])
        calls.append(("warm", xdot, start))
        return Stride(xdot, f"warm from {start:g}")

    monkeypatch.setattr(reference, "stride_exists", exists)
    monkeypatch.setattr(reference, "_warm_started", warm)
    return calls


def test_the_stride_does_not_depend_on_what_the_cache_holds(tmp_path, monkeypatch):
    """0.7 m/s has no direct stride: from an empty cache and from one that already holds
    the strides of 0.6 and 0.8 m/s (a neighbour each side, solved first), it is the warm
    start from the chain's 0.8 m/s, itself the warm start from 0.9 m/s."""
    fake_solver(monkeypatch, direct_speeds=(0.6, 0.9))
    empty = reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, 0.7, cache=tmp_path / "a")
    for neighbour in (0.6, 0.8):
        reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, neighbour, cache=tmp_path / "b")
    filled = reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, 0.7, cache=tmp_path / "b")
    assert str(empty["start"]) == str(filled["start"]) == "warm from 0.8"
    chain = reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, cache=tmp_path / "a")
    assert str(chain["start"]) == "warm from 0.9"


@pytest.mark.slow
def test_a_set_point_is_solved_once_and_its_gains_cached(tmp_path, monkeypatch):
    first = reference.plan(TABLE4_ROBOT, SOFT, Targets(0.33, 0.8), cache=tmp_path)
    assert first.h_des == 0.33 and first.xdot_des == 0.8 and first.effort > 0.0

    def no_solve(*args, **kwargs):
        raise AssertionError("solved again")

    monkeypatch.setattr(reference, "stride_exists", no_solve)
    monkeypatch.setattr(reference, "linearised_map", no_solve)
    again = reference.plan(TABLE4_ROBOT, SOFT, Targets(0.33, 0.8), cache=tmp_path)
    assert again.gain == pytest.approx(first.gain) and again.effort == first.effort
    # the registry's builder plans with the same cache, lazily
    built = reference.build(TABLE4_ROBOT, terrain=SOFT, cache=tmp_path)
    assert isinstance(built, TrackingController)
    program = built.initial_program(Targets(0.33, 0.8))
    assert program.gamma_ref is not None and program.stance_torque_ff is not None


@pytest.mark.slow
def test_the_same_stride_from_an_empty_cache_and_one_with_its_neighbours(tmp_path):
    """A real set point: planned alone, and planned after its neighbours 0.1 m/s either
    side are in the cache, the stride is the same to the last bit."""
    terrain, h = SOFT, 0.34
    alone = reference.planned_stride(TABLE4_ROBOT, terrain, h, 0.8, cache=tmp_path / "empty")
    for neighbour in (0.7, 0.9):
        reference.planned_stride(TABLE4_ROBOT, terrain, h, neighbour, cache=tmp_path / "full")
    after = reference.planned_stride(TABLE4_ROBOT, terrain, h, 0.8, cache=tmp_path / "full")
    for key in ("t", "q", "qdot", "torque_t", "torque", "durations", "effort"):
        np.testing.assert_array_equal(alone[key], after[key], err_msg=key)


def test_the_registry_builds_tracking_through_the_registered_builder():
    built = make_controller("tracking", TABLE4_ROBOT, Targets(0.33, 0.8), terrain=SOFT)
    assert isinstance(built, TrackingController)
    with pytest.raises(ValueError, match="Detailed Model"):
        reference.build(object(), terrain=SOFT)
