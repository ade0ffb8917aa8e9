"""The speed a stride is held to: the stride's mean forward speed (apex-to-apex distance over
the period, the default, the speed the closed-loop acceptance judges) or the body's forward
speed at the apex (the paper's ẋ_des)."""
import math

import pytest

from monopod.functions import load
from monopod.ocp import solve_stride
from monopod.ocp.problem import StrideProblem
from monopod.params import SOFT, TABLE4_ROBOT

H_DES, XDOT_DES = 0.33, 0.8


def _apex_body_speed(solution) -> float:
    """The body's forward speed (m/s) at the stride's first sample, its apex, from the
    generated body kinematics (Eqs. (24)-(25))."""
    points = load("dm_points")
    body_vel = points(solution.q[0], solution.qdot[0], TABLE4_ROBOT.vector())[1]
    return float(body_vel[0])


@pytest.fixture(scope="module")
def strides():
    """solve_stride without `speed` (the default) and with speed='apex'."""
    return {"default": solve_stride(TABLE4_ROBOT, SOFT, H_DES, XDOT_DES, guess="xmp2"),
            "apex": solve_stride(TABLE4_ROBOT, SOFT, H_DES, XDOT_DES, guess="xmp2",
                                 speed="apex")}


def test_by_default_a_stride_advances_xdot_des_per_second(strides):
    mean = strides["default"]
    assert mean.status == "Solve_Succeeded" and mean.speed == "mean"
    assert mean.mean_speed == pytest.approx(XDOT_DES, rel=1e-6)
    assert mean.stride_length == pytest.approx(XDOT_DES * mean.period, rel=1e-6)


def test_speed_apex_holds_the_apex_speed(strides):
    apex = strides["apex"]
    assert apex.status == "Solve_Succeeded" and apex.speed == "apex"
    assert _apex_body_speed(apex) == pytest.approx(XDOT_DES, abs=1e-6)


def test_the_two_speeds_are_different_strides(strides):
    """With the leg swinging through the apex, the apex speed is not the mean speed: the
    apex-speed stride misses the mean speed and the mean-speed stride the apex speed."""
    apex, mean = strides["apex"], strides["default"]
    assert abs(apex.mean_speed - XDOT_DES) > 1e-3
    assert abs(_apex_body_speed(mean) - XDOT_DES) > 1e-3
    assert math.isfinite(mean.resimulation_defect)


def test_apex_speed_is_the_body_speed_at_the_first_sample(strides):
    for stride in strides.values():
        assert stride.apex_speed == pytest.approx(_apex_body_speed(stride), abs=1e-12)


def test_an_unknown_speed_is_refused_naming_it():
    with pytest.raises(ValueError, match="speed = 'average'"):
        StrideProblem(TABLE4_ROBOT, SOFT, H_DES, XDOT_DES, speed="average")
