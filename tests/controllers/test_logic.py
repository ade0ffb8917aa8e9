"""Controller logic on synthetic measurements (no simulator): Raibert (6)-(9), the shared
gait quantities of Section 4, rebound rejection (51); the controller registry."""
from __future__ import annotations

import math

import pytest

from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Targets
from monopod.controllers.gait import (
    RobotConstants,
    apex_estimate,
    gait_damping,
    ground_dissipation,
    is_rebound,
)
from monopod.controllers.raibert import RaibertController
from monopod.controllers.symmetry import MirroredBackward
from monopod.params import FIG2_ROBOT, SOFT, TABLE4_ROBOT
from tests.helpers.measurements import measurement
from tests.helpers.sm_reference import sm_stance


def test_robot_constants_and_natural_period():
    r = RobotConstants.of(TABLE4_ROBOT)
    assert r.mass == 4.0 and r.b == 3.0 and r.tau_max == 4.0
    assert r.natural_period == pytest.approx(2 * math.pi * math.sqrt(4.0 / 12000.0))
    assert RobotConstants.of(FIG2_ROBOT).tau_max == math.inf
    with pytest.raises(ValueError, match="robot"):
        RobotConstants.of("dm")


def test_rebound_threshold_is_half_the_natural_period():
    r = RobotConstants.of(TABLE4_ROBOT)
    half = 0.5 * r.natural_period  # ≈ 0.0544 s
    assert is_rebound(measurement(t_td=0.1, t_lo=0.1 + 0.99 * half), r)
    assert not is_rebound(measurement(t_td=0.1, t_lo=0.1 + 1.01 * half), r)


def test_gait_quantities():
    m = measurement()
    # (37): a ballistic rise of 0.6 m/s from 0.29 m peaks 0.36/19.62 m higher.
    assert apex_estimate(m, 9.81) == pytest.approx(0.29 + 0.36 / 19.62)
    assert ground_dissipation(m) == pytest.approx(0.06)          # (32) absolute values
    assert gait_damping(m) == pytest.approx(0.06)                 # (49) stance + flight


def test_raibert_neutral_point_gives_a_nearly_symmetric_sm_stance():
    """(6)-(9) with k_x = 0 at ẋ = ẋ_des: the lossless SM leaves with about the speed it
    landed with; a speed excess (k_x > 0) places the foot further forward and decelerates."""
    p = FIG2_ROBOT
    ctrl = RaibertController(p, k_x=0.0, stance_torque=0.0)
    vx, vy = 0.8, -0.6
    stance_time = 0.5 * ctrl.robot.natural_period
    for _ in range(4):  # fixed point: the neutral point of this very stance
        gamma = ctrl.touchdown_angle(vx, stance_time, vx)
        s = sm_stance(p.m_b, p.L, p.k, 0.0, p.g, gamma, vx, vy)
        stance_time = s["stance_time"]
    assert s["xdot"][-1] == pytest.approx(vx, rel=0.03)
    fast = RaibertController(p, k_x=0.03, stance_torque=0.0)
    gamma_fast = fast.touchdown_angle(vx, stance_time, xdot_des=0.6)
    assert gamma_fast > gamma
    s_fast = sm_stance(p.m_b, p.L, p.k, 0.0, p.g, gamma_fast, vx, vy)
    assert s_fast["xdot"][-1] < s["xdot"][-1] - 0.02


def test_raibert_program_and_bad_input():
    ctrl = RaibertController(TABLE4_ROBOT)
    prog = ctrl.on_foot_off(measurement(), Targets(0.33, 0.8))
    assert prog.stance_torque == ctrl.stance_torque
    assert 0.0 < prog.gamma_td < 0.3
    assert 0.0 < ctrl.initial_program(Targets(0.33, 0.8)).gamma_td < 0.3
    with pytest.raises(ValueError, match="k_x"):
        RaibertController(TABLE4_ROBOT, k_x=-1.0)
    with pytest.raises(ValueError, match="stance_torque"):
        RaibertController(TABLE4_ROBOT, stance_torque=-5.0)


def test_the_registry_builds_each_controller_with_its_options_and_refuses_others():
    """Every entry builds an instance of its class for the Table-4 robot; pd's defaults are
    the steady gait at the set points, given options win; a name or an option the registry
    does not know is refused naming it."""
    for name, entry in CONTROLLERS.items():
        controller = make_controller(name, TABLE4_ROBOT, Targets(0.33, 0.8), terrain=SOFT)
        if entry.mirrored_backward:     # forward controllers hop backwards by symmetry
            assert isinstance(controller, MirroredBackward)
            controller = controller.inner
        assert isinstance(controller, entry.cls) and entry.description
    assert make_controller("xmp2", TABLE4_ROBOT).energy_model == "approximate"
    assert make_controller("xmp2_full", TABLE4_ROBOT).energy_model == "full"
    pd = make_controller("pd", TABLE4_ROBOT, Targets(0.33, 0.8), gamma_td=0.1)
    assert pd.program.gamma_td == 0.1 and pd.program.stance_torque == -1.65
    assert make_controller("raibert", FIG2_ROBOT, k_x=0.1).k_x == 0.1
    with pytest.raises(ValueError, match="lqr"):
        make_controller("lqr", TABLE4_ROBOT)
    with pytest.raises(ValueError, match="k_x"):
        make_controller("mp", TABLE4_ROBOT, k_x=0.1)
    with pytest.raises(ValueError, match="set_points"):
        make_controller("pd", TABLE4_ROBOT)
