"""The feasibility envelope: a point's fastest stride, bracketed by a speed without one."""
import numpy as np
import pytest

from monopod import ocp
from monopod.ocp.envelope import EnvelopePoint, cost_of_transport, speed_range
from monopod.params import MODERATE, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
SETTINGS = ocp.OcpSettings(max_iter=60, max_wall_time_s=10.0)   # the envelope mesh; fail fast
POINT = EnvelopePoint(MODERATE.k_g, 1.0, 0.33, MODERATE.mu_s, MODERATE.mu_c)


@pytest.fixture(scope="module")
def moderate_range():
    return speed_range(ROBOT, POINT, settings=SETTINGS, step=0.25, resolution=0.25, seeds=(2.2,),
                       sides=("max",))


def test_fastest_stride_is_bracketed_by_a_speed_without_one(moderate_range):
    r = moderate_range
    top, beyond = r["xdot_max_mps"], r["xdot_max_infeasible_mps"]
    assert beyond is not None and 0 < beyond - top <= 0.25
    # both ends checked afresh: a stride exists at the top speed (from the crude guess) ...
    fastest = ocp.solve_stride(ROBOT, POINT.terrain(), 0.33, top, objective="effort", guess="crude",
                               settings=SETTINGS)
    assert fastest.peak_torque > 0.9 * ROBOT.tau_max               # near the torque limit
    # ... and the torque limit is what bounds it: with twice τ_max the speed beyond has one
    stronger = ROBOT.with_(tau_max=2 * ROBOT.tau_max)
    beyond_stride = ocp.solve_stride(stronger, POINT.terrain(), 0.33, beyond, objective="effort",
                                     guess=fastest, settings=SETTINGS)
    assert beyond_stride.peak_torque > ROBOT.tau_max


def test_searched_side_and_cost_of_transport(moderate_range):
    r = moderate_range
    assert r["xdot_min_mps"] is None and r["xdot_min_infeasible_mps"] is None  # not searched
    assert 0 < r["cost_of_transport_min"] < 1
    assert 2.2 <= r["cost_of_transport_speed_mps"] <= r["xdot_max_mps"]


def test_cost_of_transport_by_hand():
    s = ocp.solve_stride(ROBOT, MODERATE, 0.33, 0.8, objective="effort", guess="crude",
                         settings=SETTINGS)
    weight = (ROBOT.M + ROBOT.m_l) * ROBOT.g
    assert cost_of_transport(s, ROBOT) == pytest.approx(
        s.positive_work / (weight * (s.q[-1, 2] - s.q[0, 2])), rel=1e-12)


def test_envelope_point_terrain():
    assert POINT.terrain().lambda_r(1) == 1.0
    clay = EnvelopePoint(MODERATE.k_g, 2.0, 0.33).terrain()
    assert clay.lambda_r(1) > 1.0 and clay.k_g == MODERATE.k_g


def _table():
    node = {"mu_s": 0.6, "mu_c": 0.5, "c_a": 0.2, "n": 1.5}
    return [{"k_g": 158113.88830084377, "max_lambda": 2.0, "h_des": 0.335,
             "xdot_min_mps": 0.3, "xdot_max_mps": 1.9, **node},
            {"k_g": 5e5, "max_lambda": 3.0, "h_des": 0.31, "xdot_min_mps": None,
             "xdot_max_mps": None, **node}]


def test_contains_on_the_grid_only():
    env = ocp.Envelope(_table())
    k_g = float(np.geomspace(5e4, 5e5, 3)[1])    # the map's grid value, as it computes it
    assert env.contains(k_g, 2.0, 0.335, 0.8) is True
    assert env.contains(k_g, 2.0, 0.335, 0.3) is True       # both ends are inside
    assert env.contains(k_g, 2.0, 0.335, 1.9) is True
    assert env.contains(k_g, 2.0, 0.335, 0.2) is False
    assert env.contains(k_g, 2.0, 0.335, 2.0) is False
    assert env.contains(5e5, 3.0, 0.31, 0.8) is None        # no stride found: unknown
    assert env.contains(k_g, 2.0, 0.34, 0.8) is None        # not a node: h_des
    assert env.contains(2e5, 2.0, 0.335, 0.8) is None       # not a node: k_g
    assert env.contains(k_g, 2.0, 0.335, 0.8, mu_s=0.7) is None   # other friction


def test_envelope_table_round_trip_and_bad_file(tmp_path):
    pd = pytest.importorskip("pandas")
    rows = [{("kg" if k == "k_g" else k): v for k, v in r.items()} for r in _table()]
    path = tmp_path / "envelope.parquet"
    pd.DataFrame(rows).to_parquet(path)
    env = ocp.Envelope.load(path)
    assert env.contains(rows[0]["kg"], 2.0, 0.335, 1.0) is True
    assert env.contains(5e5, 3.0, 0.31, 0.0) is None
    with pytest.raises(ValueError, match="envelope"):
        ocp.Envelope.load(tmp_path / "missing.parquet")
    with pytest.raises(ValueError, match="lacks"):
        ocp.Envelope([{"k_g": 1.0}])


def test_envelope_point_terrain_is_the_sweeps():
    from monopod.sweep.point import point_terrain
    where = EnvelopePoint(158113.88, 3.0, 0.335)
    swept = point_terrain({"terrain": "custom", "kg": 158113.88, "mu_s": 0.6, "mu_c": 0.5,
                           "c_a": 0.2, "n": 1.5, "max_lambda": 3.0})
    mine = where.terrain()
    assert mine == swept
    assert [mine.lambda_r(i) for i in (1, 2, 5)] == [swept.lambda_r(i) for i in (1, 2, 5)]


@pytest.mark.slow
def test_stride_exists_and_a_set_point_without_one():
    yes = ocp.stride_exists(ROBOT, MODERATE, 0.33, 0.8)
    assert yes and yes.status == "Solve_Succeeded" and yes.solution.peak_torque <= ROBOT.tau_max
    # 0.7 m is inside h_des' range, but no stride has |τ| ≤ 4 Nm there: the auto route ends
    # on its budget with IPOPT's status, never a stride
    no = ocp.stride_exists(ROBOT, MODERATE, 0.7, 0.8)
    assert not no and no.solution is None and no.status != "Solve_Succeeded"


@pytest.mark.slow
def test_stiff_deforming_ground_needs_its_recompressions():
    """On k_g 5e5 with max λ 2 the leg mass rings on the ground: the stance with one impact
    instance (monotone branches of (18)) has no solution, the stride with every
    recompression of its replay modelled has one, and the simulator reproduces it with as
    many recompressions as the stance models."""
    terrain = EnvelopePoint(5e5, 2.0, 0.335).terrain()
    single = ocp.OcpSettings(max_iter=300, max_wall_time_s=600.0)
    with pytest.raises(ocp.OcpFailed):
        ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort",
                         guess=ocp.slip_guess(ROBOT, terrain, 0.335, 0.8), settings=single)
    limits = ocp.OcpSettings(max_iter=150, max_wall_time_s=600.0)   # iterations bound it
    stride = ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort", guess="crude",
                              settings=limits)
    modelled = sum(p.startswith("recompression") for p in stride.phases)
    assert modelled > 2                              # the ringing is more than one rebound
    assert stride.guess_source.endswith("replay")
    assert stride.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    events = stride.resimulation_detail["events"]
    assert events["touchdown"] == 1 and events["recompression"] == modelled


@pytest.mark.slow
def test_a_held_gait_seeds_the_stride_where_the_controller_holds_it():
    """xmp2_robust's gait on stiff deforming ground, cut at its own events, is a start
    from which the OCP finds the periodic stride (with the gait's recompressions)."""
    terrain = EnvelopePoint(5e5, 2.0, 0.335).terrain()
    guess = ocp.held_gait_guess(ROBOT, terrain, 0.335, 0.8)
    assert guess.source == "xmp2_robust"
    assert sum(p.startswith("recompression") for p in guess.phases) >= 1
    stride = ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort", guess=guess,
                              settings=ocp.OcpSettings(max_iter=150, max_wall_time_s=600.0))
    assert stride.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    assert stride.peak_torque <= ROBOT.tau_max * (1 + 1e-6)
    # a set point the controller does not hold gives no guess, never a wrong one
    with pytest.raises(ocp.WarmStartError, match="no held gait"):
        ocp.held_gait_guess(ROBOT, terrain, 0.7, 0.8)
