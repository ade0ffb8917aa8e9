"""Multi-stride transitions: two strides from one steady stride to another, replayed."""
import numpy as np
import pytest

from monopod import ocp
from monopod.ocp.transcription import apex_body_state, load_functions
from monopod.ocp.transition import IN_CRATER_M, solve_hop_in_place, solve_transition
from monopod.params import MODERATE, SOFT, STIFF, TABLE4_ROBOT, make_terrain
from monopod.sim import flight_state

ROBOT = TABLE4_ROBOT
SETTINGS = ocp.OcpSettings(elements=(12, 8, 8, 12))


@pytest.fixture(scope="module")
def steady():
    def at(terrain, xdot):
        return ocp.solve_stride(ROBOT, terrain, 0.33, xdot, objective="effort", guess="crude",
                                settings=SETTINGS)
    return {"moderate_0.7": at(MODERATE, 0.7), "moderate_0.8": at(MODERATE, 0.8),
            "stiff_0.8": at(STIFF, 0.8), "soft_0.8": at(SOFT, 0.8)}


def test_two_stride_set_point_change(steady):
    a, b = steady["moderate_0.7"], steady["moderate_0.8"]
    tr = solve_transition(ROBOT, a, b, [MODERATE, MODERATE], settings=SETTINGS)
    assert tr.status == "Solve_Succeeded" and len(tr.strides) == 2
    # starts on the first steady stride, ends on the second, joined apex to apex
    first, last = tr.strides[0], tr.strides[-1]
    assert np.allclose(first["q"][0], a.q[0], atol=1e-8)
    assert np.allclose(last["qdot"][-1], b.qdot[0], atol=1e-7)
    assert np.allclose(first["q"][-1], last["q"][0], atol=1e-8)
    assert tr.effort == pytest.approx(sum(tr.stride_efforts), rel=1e-9)
    # the simulator, replaying both strides open loop, lands on the final state
    assert tr.resimulation_defect < SETTINGS.max_resimulation_defect
    assert tr.resimulation_events["touchdown"] == 2
    assert tr.peak_torque <= ROBOT.tau_max + 1e-6


def test_transition_between_identical_strides_beats_the_periodic_stride_twice(steady):
    """From a steady stride to itself: that stride twice is feasible, so the optimum costs
    no more; it costs less, because the middle apex is free (only ẏ = 0 there), not held at
    (h_des, ẋ_des)."""
    b = steady["moderate_0.8"]
    tr = solve_transition(ROBOT, b, b, [MODERATE, MODERATE], settings=SETTINGS)
    assert tr.effort <= 2 * b.effort * (1 + 1e-9)
    assert tr.effort > 0.9 * 2 * b.effort


def test_terrain_change_lands_on_fresh_soft_ground(steady):
    tr = solve_transition(ROBOT, steady["stiff_0.8"], steady["soft_0.8"], [SOFT, SOFT],
                          settings=SETTINGS)
    assert tr.terrains == ["soft", "soft"]
    assert tr.resimulation_defect < SETTINGS.max_resimulation_defect


def test_no_terrain_is_bad_input(steady):
    with pytest.raises(ValueError, match="terrains"):
        solve_transition(ROBOT, steady["soft_0.8"], steady["soft_0.8"], [], settings=SETTINGS)


def test_a_hop_in_place_needs_one_deforming_terrain(steady):
    with pytest.raises(ValueError, match="in_place"):
        solve_transition(ROBOT, steady["soft_0.8"], steady["soft_0.8"], [SOFT, SOFT],
                         settings=SETTINGS, in_place=True)


def test_a_hop_in_place_names_its_bad_parameter():
    from monopod.params import make_terrain
    clay = make_terrain(None, kg=5e4, max_lambda=2.0)
    with pytest.raises(ValueError, match="h_end"):
        solve_hop_in_place(ROBOT, clay, 0.33, 0.9, strides=2, settings=SETTINGS)
    with pytest.raises(ValueError, match="deform"):
        solve_hop_in_place(ROBOT, SOFT, 0.33, 0.31, strides=2, settings=SETTINGS)
    with pytest.raises(ValueError, match="strides"):
        solve_hop_in_place(ROBOT, clay, 0.33, 0.31, strides=0, settings=SETTINGS)


def test_the_crater_at_the_limit_is_fresh_ground_of_its_force_law():
    """A hop in place at the limit of the impact sequence (λ_c = λ_r = λ_r^∞ on y_e) is
    replayed on Hunt–Crossley ground of stiffness λ_r^∞ k_g and the same damping b_g, its
    surface y_e deeper: (18) gives the same force at every penetration and rate."""
    from monopod.functions import load_serialized
    from monopod.ocp.problem import IN_PLACE_INSTANCE
    from monopod.ocp.resimulation import replay_ground
    from monopod.params import make_terrain
    ground = make_terrain(None, kg=2e5, max_lambda=3.0)
    stride = type("Stride", (), {"in_place": True, "y_e": 0.004})()
    crater, depth = replay_ground(stride, ground)
    assert depth == 0.004 and crater.model == "hunt_crossley" and crater.lambda_r(7) == 1.0
    lam = ground.lambda_r(IN_PLACE_INSTANCE)
    force = load_serialized("viscoplastic_force")
    for y_g, rate in ((0.0045, 0.3), (0.006, -0.2), (0.0041, 0.0)):
        deep = float(force(y_g, rate, depth, lam, [ground.k_g, ground.b_g, ground.n]))
        fresh = float(force(y_g - depth, rate, 0.0, 1.0, [crater.k_g, crater.b_g, crater.n]))
        assert fresh == pytest.approx(deep, rel=1e-12)


def test_two_hops_in_place_land_in_the_first_crater():
    """From the apex at rest at 0.33 m on fresh soft ground with a crater memory (max λ 2),
    two hops to an apex at 0.31 m at rest: the second lands in the first's crater, which
    it deepens (Eq. (22) with λ_c = λ_r^1 > 1 on y_e^1), and the simulator, replaying the
    torque open loop with its own crater memory, lands there too and ends on the final
    state."""
    ground = make_terrain("soft", max_lambda=2.0)
    tr = solve_hop_in_place(ROBOT, ground, 0.33, 0.31, strides=2, settings=SETTINGS)
    assert tr.status == "Solve_Succeeded" and len(tr.strides) == 2
    rest = flight_state(ROBOT, 0.33, 0.0)
    first, last = tr.strides
    assert np.allclose(first["q"][0], rest.q, atol=1e-8)
    assert np.allclose(first["qdot"][0], rest.qdot, atol=1e-8)
    fn = load_functions()
    end = np.concatenate([last["q"][-1], last["qdot"][-1]])
    body_pos, body_vel = (np.asarray(v).ravel() for v in apex_body_state(fn, ROBOT, end))
    assert body_pos[1] == pytest.approx(0.31, abs=1e-7)
    assert np.allclose(body_vel, 0.0, atol=1e-7)   # an apex at rest
    # the second foothold is in the first crater, which only deepens
    in_stance = [s["q"][s["phase"] == 1, 2] for s in tr.strides]
    assert abs(in_stance[1][0] - in_stance[0][0]) <= IN_CRATER_M + 1e-6   # IPOPT's tolerance
    assert 0 < tr.crater_depths[0] < tr.crater_depths[1]
    # the replay: its first touchdown on fresh ground, its second in the crater
    assert tr.resimulation_events["touchdown"] == 2
    assert tr.resimulation_touchdown_depths[0] == 0.0
    assert tr.resimulation_touchdown_depths[1] == pytest.approx(tr.crater_depths[0], rel=1e-3)
    assert tr.resimulation_defect < SETTINGS.max_resimulation_defect
    assert tr.peak_torque <= ROBOT.tau_max + 1e-6


@pytest.mark.slow
def test_a_start_from_the_apex_a_run_starts_at(steady):
    """solve_start: from sim.flight_state (leg vertical, at rest relative to the body) to a
    steady stride, the simulator's open-loop replay landing on it."""
    end = steady["moderate_0.8"]
    start = ocp.solve_start(ROBOT, MODERATE, 0.33, 0.6, end, strides=3, settings=SETTINGS)
    first = flight_state(ROBOT, 0.33, 0.6)
    assert np.allclose(start.strides[0]["q"][0], first.q, atol=1e-8)
    assert np.allclose(start.strides[0]["qdot"][0], first.qdot, atol=1e-8)
    assert np.allclose(start.strides[-1]["qdot"][-1], end.qdot[0], atol=1e-7)
    assert start.resimulation_defect < SETTINGS.max_resimulation_defect
    assert start.resimulation_events["touchdown"] == 3
    assert start.peak_torque <= ROBOT.tau_max + 1e-6


def test_a_start_names_its_bad_parameter(steady):
    end = steady["moderate_0.8"]
    with pytest.raises(ValueError, match="h_start"):
        ocp.solve_start(ROBOT, MODERATE, 0.29, 0.6, end, settings=SETTINGS)
    with pytest.raises(ValueError, match="xdot_start"):
        ocp.solve_start(ROBOT, MODERATE, 0.33, -0.5, end, settings=SETTINGS)
    with pytest.raises(ValueError, match="strides"):
        ocp.solve_start(ROBOT, MODERATE, 0.33, 0.6, end, strides=0, settings=SETTINGS)
    with pytest.raises(ValueError, match="end"):
        ocp.solve_start(ROBOT, MODERATE, 0.33, 0.6, "stride", settings=SETTINGS)
