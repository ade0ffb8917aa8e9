"""The stride-tracking controller's logic on a synthetic reference and synthetic
measurements (no optimiser, no simulator): its profiles, the LQR's inputs, memory,
re-planning and the registry's terrain hook."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Targets
from monopod.controllers.tracking import (
    ANGLE_LIMIT_RAD,
    LEVEL_LIMIT_FRACTION,
    STEP_HEIGHT_M,
    STEP_SPEED_MPS,
    TrackingController,
    TrackingReference,
)
from monopod.params import MODERATE, SOFT, STIFF, TABLE4_ROBOT
from tests.helpers.measurements import measurement

G = 9.81


def reference(h_des=0.33, xdot_des=0.8, gain=None) -> TrackingReference:
    """A stride on 7 elements: flight 0-0.1 s, stance 0.1-0.2 s, flight 0.2-0.35 s."""
    knots = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35])
    return TrackingReference(
        h_des=h_des, xdot_des=xdot_des, terrain="test", knots=knots,
        gamma=np.array([0.0, 0.05, 0.1, 0.0, -0.1, -0.05, 0.0, 0.0]),
        gamma_dot=np.array([1.0, 1.0, 0.0, -2.0, 0.0, 1.0, 0.5, 1.0]),
        torque=np.array([0.1, 0.2, 1.0, 1.5, -0.3, -0.2, 0.05]), t_td=0.1, t_lo=0.2,
        apex_at_liftoff=np.array([0.33, 0.8]),
        gain=np.array([[1.0, 0.1, 0.2, 0.01], [-50.0, -5.0, -10.0, -1.0]]) if gain is None
        else gain, effort=1.0, liftoff_rise_mps=0.6)


class Planner:
    """Returns reference(...) for the set point asked; records its calls."""

    def __init__(self):
        self.calls = []

    def __call__(self, terrain, targets):
        self.calls.append((terrain.name, targets.h_des, targets.xdot_des))
        return reference(targets.h_des, targets.xdot_des)


def test_the_flight_reference_follows_the_stride_from_liftoff_and_lands_shifted():
    ref = reference()
    gamma_ref, ff = ref.flight_reference(0.02, from_apex=False)
    # s = 0 at liftoff (t = 0.2 s): the stride's angle, no shift yet
    assert gamma_ref(0.0) == pytest.approx(-0.1)
    assert gamma_ref.rate(0.0) == pytest.approx(0.0)
    # the apex (t = 0.35 = 0, s = 0.15): shifted in full; touchdown (t = 0.1, s = 0.25)
    assert gamma_ref(0.15) == pytest.approx(0.0 + 0.02)
    assert gamma_ref(0.25) == pytest.approx(0.1 + 0.02)
    assert gamma_ref(0.2) == pytest.approx(0.05 + 0.02)
    # the stride's torque per element, liftoff first; no feed-forward after touchdown
    assert [ff(s) for s in (0.01, 0.06, 0.11, 0.16, 0.21)] == pytest.approx(
        [-0.3, -0.2, 0.05, 0.1, 0.2])
    assert ff(0.3) == 0.0
    # after the nominal touchdown, on at the touchdown rate (0), then held
    assert gamma_ref(0.3) == pytest.approx(0.12)


def test_the_rise_is_stretched_to_the_predicted_one():
    ref = reference()
    assert ref.rise_factor(0.72) == pytest.approx(1.2)
    assert ref.rise_factor(10.0) == pytest.approx(1.3) and ref.rise_factor(-1.0) == 0.7
    gamma_ref, ff = ref.flight_reference(0.0, from_apex=False, rise=1.2)
    assert gamma_ref(0.18) == pytest.approx(0.0)           # the apex, 1.2 × 0.15 s
    assert gamma_ref(0.18 + 0.1) == pytest.approx(0.1)     # the touchdown, fall unchanged
    assert gamma_ref.rate(0.06) == pytest.approx(1.0 / 1.2)
    assert ff(0.07) == pytest.approx(-0.2)


def test_the_first_program_starts_at_the_apex_and_the_stance_profile_is_the_strides():
    ref = reference()
    gamma_ref, ff = ref.flight_reference(0.0, from_apex=True)
    assert gamma_ref(0.0) == pytest.approx(0.0) and gamma_ref(0.1) == pytest.approx(0.1)
    assert ff(0.07) == pytest.approx(0.2)
    stance = ref.stance_torque_profile()
    assert stance.breakpoints == pytest.approx((0.0, 0.05, 0.1))
    assert [stance(0.01), stance(0.06)] == pytest.approx([1.0, 1.5])
    assert ref.touchdown_angle() == pytest.approx(0.1)


@pytest.mark.parametrize("change", [{"knots": np.array([0.0, 0.2, 0.1, 0.35])},
                                    {"gamma": np.zeros(3)}, {"t_td": 0.3},
                                    {"gain": np.zeros((2, 2))}, {"liftoff_rise_mps": 0.0}])
def test_a_reference_out_of_shape_is_refused(change):
    ref = reference()
    fields = {k: getattr(ref, k) for k in ("h_des", "xdot_des", "terrain", "knots", "gamma",
                                           "gamma_dot", "torque", "t_td", "t_lo",
                                           "apex_at_liftoff", "gain", "effort",
                                           "liftoff_rise_mps")}
    with pytest.raises(ValueError, match="TrackingReference"):
        TrackingReference(**{**fields, **change})


def test_the_lqr_acts_on_the_predicted_apex_and_its_running_sum():
    planner = Planner()
    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT, planner=planner)
    targets = Targets(0.33, 0.8)
    first = ctrl.initial_program(targets)
    assert first.stance_torque == 0.0 and first.gamma_ref(0.0) == pytest.approx(0.0)
    m = measurement(body_pos_lo=np.array([0.0, 0.30]), body_vel_lo=np.array([0.81, 0.6]))
    error = np.array([0.30 + 0.6 ** 2 / (2 * G) - 0.33, 0.81 - 0.8])
    program = ctrl.on_foot_off(m, targets)
    shift, level = -reference().gain @ np.concatenate([error, np.zeros(2)])
    assert program.gamma_td == pytest.approx(0.1 + shift)
    assert program.stance_torque == pytest.approx(level)
    assert program.gamma_ref(0.15) == pytest.approx(shift)   # at the nominal apex
    assert ctrl.memory() == pytest.approx(error)
    # the second gait feeds back the running sum too
    program = ctrl.on_foot_off(m, targets)
    shift, level = -reference().gain @ np.concatenate([error, error])
    assert program.stance_torque == pytest.approx(level)
    assert ctrl.memory() == pytest.approx(2 * error)
    assert planner.calls == [("soft", 0.33, 0.8)]


def test_the_inputs_are_clipped_and_the_torque_level_stays_within_tau_max():
    big = np.array([[100.0, 0, 0, 0], [1e4, 0, 0, 0]])
    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT,
                              planner=lambda t, x: reference(gain=big))
    targets = Targets(0.33, 0.8)
    ctrl.initial_program(targets)
    program = ctrl.on_foot_off(measurement(body_pos_lo=np.array([0.0, 0.4]),
                                           body_vel_lo=np.array([0.8, 0.0])), targets)
    assert program.gamma_td == pytest.approx(0.1 - ANGLE_LIMIT_RAD)
    assert program.stance_torque == pytest.approx(-LEVEL_LIMIT_FRACTION * TABLE4_ROBOT.tau_max)
    program.check_torques(TABLE4_ROBOT.tau_max, "tracking")


def test_memory_round_trips_through_a_copy():
    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT, planner=Planner())
    ctrl.initial_program(Targets(0.33, 0.8))
    ctrl.set_memory([0.001, -0.01])
    twin = copy.deepcopy(ctrl)
    assert twin.memory() == [0.001, -0.01]
    m = measurement()
    assert twin.on_foot_off(m, Targets(0.33, 0.8)) == ctrl.on_foot_off(m, Targets(0.33, 0.8))
    assert twin.planner.calls == [("soft", 0.33, 0.8)]   # the copy does not plan again


def test_it_replans_for_the_terrain_of_the_coming_apex():
    planner = Planner()
    ctrl = TrackingController(TABLE4_ROBOT, terrain=[(0.0, STIFF), (1.0, MODERATE)],
                              planner=planner)
    targets = Targets(0.33, 0.8)
    ctrl.initial_program(targets)
    # liftoff at 0.95 s rising at 0.6 m/s: the apex at 0.95 + 0.6 / g > 1 s, on moderate
    ctrl.on_foot_off(measurement(t_td=0.88, t_lo=0.95), targets)
    assert ctrl.steps[-1]["replanned"]
    assert planner.calls == [("stiff", 0.33, 0.8), ("moderate", 0.33, 0.8)]
    # the integral restarts with the new stride: this gait's deviation only
    assert ctrl.memory() == pytest.approx([0.29 + 0.6 ** 2 / (2 * G) - 0.33, 0.0])


def test_a_new_set_point_is_walked_to_one_step_per_gait():
    planner = Planner()
    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT, planner=planner)
    ctrl.initial_program(Targets(0.34, 1.0))
    far = Targets(0.32, 0.7)
    aims = []
    for _ in range(5):
        ctrl.on_foot_off(measurement(), far)
        aims.append((ctrl.gait_log[-1].h_aim, ctrl.gait_log[-1].xdot_aim))
    assert np.array(aims) == pytest.approx(np.array(
        [(0.34 - STEP_HEIGHT_M, 1.0 - STEP_SPEED_MPS), (0.33, 0.8), (0.325, 0.7), (0.32, 0.7),
         (0.32, 0.7)]))


def test_where_no_stride_is_found_the_former_is_kept_and_flagged():
    def planner(terrain, targets):
        if targets.xdot_des > 0.85:
            raise ValueError("no stride found")
        return reference(targets.h_des, targets.xdot_des)

    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT, planner=planner)
    ctrl.initial_program(Targets(0.33, 0.8))
    ctrl.on_foot_off(measurement(), Targets(0.33, 0.9))
    assert ctrl.gait_log[-1].unreachable and ctrl.reference.xdot_des == 0.8


@pytest.mark.parametrize("terrain", [None, "soft", [(0.0, "soft")]])
def test_tracking_must_be_told_a_terrain(terrain):
    with pytest.raises(ValueError, match="terrain"):
        make_controller("tracking", TABLE4_ROBOT, Targets(0.33, 0.8), terrain=terrain)


def test_only_tracking_is_told_the_terrain():
    assert [n for n, e in CONTROLLERS.items() if e.told_terrain] == ["tracking"]
    # the others take the keyword and ignore it
    assert make_controller("xmp2", TABLE4_ROBOT, terrain=SOFT).name == "xmp2"
    built = make_controller("tracking", TABLE4_ROBOT, Targets(0.33, 0.8), terrain=SOFT)
    assert isinstance(built, TrackingController) and built.reference is None   # planned lazily


def test_tracking_refuses_a_backward_set_point():
    ctrl = TrackingController(TABLE4_ROBOT, terrain=SOFT, planner=Planner())
    with pytest.raises(ValueError, match="xdot_des"):
        ctrl.initial_program(Targets(0.33, -0.5))
