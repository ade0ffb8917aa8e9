"""The tracking controller's reference (monopod.ocp.reference): the LQR against an
independent Riccati solver, the cache's keys, and that a set point is solved once."""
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


def test_without_a_stride_the_failure_is_cached(tmp_path, monkeypatch):
    class NotFound:
        exists, solution = False, None

        def __bool__(self):
            return False

    calls = []
    monkeypatch.setattr(reference, "stride_exists", lambda *a, **k: calls.append(a) or NotFound())
    for _ in range(2):
        with pytest.raises(reference.NoReference, match="no stride found"):
            reference.planned_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, cache=tmp_path)
    assert len(calls) == 1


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


def test_the_registry_builds_tracking_through_the_registered_builder():
    built = make_controller("tracking", TABLE4_ROBOT, Targets(0.33, 0.8), terrain=SOFT)
    assert isinstance(built, TrackingController)
    with pytest.raises(ValueError, match="Detailed Model"):
        reference.build(object(), terrain=SOFT)
