"""The feasibility envelope: a point's fastest stride, bracketed by a speed without one."""
import pytest

from monopod import ocp
from monopod.ocp.envelope import EnvelopePoint, cost_of_transport, speed_range
from monopod.params import MODERATE, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
SETTINGS = ocp.OcpSettings(max_iter=60, max_wall_time_s=10.0)   # the envelope mesh; fail fast
POINT = EnvelopePoint(MODERATE.k_g, 1.0, 0.33, MODERATE.mu_s, MODERATE.mu_c)


@pytest.fixture(scope="module")
def moderate_range():
    return speed_range(ROBOT, POINT, SETTINGS, step=0.25, resolution=0.25, seeds=(2.2,),
                       sides=("max",))


def test_fastest_stride_is_bracketed_by_a_speed_without_one(moderate_range):
    r = moderate_range
    top, beyond = r["xdot_max_mps"], r["xdot_max_infeasible_mps"]
    assert beyond is not None and 0 < beyond - top <= 0.25
    # both ends checked afresh: a stride exists at the top speed (from the crude guess) ...
    fastest = ocp.solve_stride(ROBOT, POINT.terrain(), 0.33, top, "effort", "crude", SETTINGS)
    assert fastest.peak_torque > 0.9 * ROBOT.tau_max               # near the torque limit
    # ... and the torque limit is what bounds it: with twice τ_max the speed beyond has one
    stronger = ROBOT.with_(tau_max=2 * ROBOT.tau_max)
    beyond_stride = ocp.solve_stride(stronger, POINT.terrain(), 0.33, beyond, "effort",
                                     fastest, SETTINGS)
    assert beyond_stride.peak_torque > ROBOT.tau_max


def test_searched_side_and_cost_of_transport(moderate_range):
    r = moderate_range
    assert r["xdot_min_mps"] is None and r["xdot_min_infeasible_mps"] is None  # not searched
    assert 0 < r["cost_of_transport_min"] < 1
    assert 2.2 <= r["cost_of_transport_speed_mps"] <= r["xdot_max_mps"]


def test_cost_of_transport_by_hand():
    s = ocp.solve_stride(ROBOT, MODERATE, 0.33, 0.8, "effort", "crude", SETTINGS)
    weight = (ROBOT.M + ROBOT.m_l) * ROBOT.g
    assert cost_of_transport(s, ROBOT) == pytest.approx(
        s.positive_work / (weight * (s.q[-1, 2] - s.q[0, 2])), rel=1e-12)


def test_envelope_point_terrain():
    assert POINT.terrain().lambda_r(1) == 1.0
    clay = EnvelopePoint(MODERATE.k_g, 2.0, 0.33).terrain()
    assert clay.lambda_r(1) > 1.0 and clay.k_g == MODERATE.k_g
