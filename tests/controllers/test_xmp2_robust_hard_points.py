"""The robust x-MP-II on hard points of the controller map (k_g, max λ, h_des, ẋ_des; Table
3's moderate friction and damping, 6 s from the apex at the set point): where it fell in its
first stance on the softest ground it now settles, |τ| ≤ τ_max; hopping in place."""
from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from monopod import studies
from monopod.controllers.xmp2_robust import RobustParts
from monopod.params import STIFF, TABLE4_ROBOT, make_terrain
from monopod.sweep.point import unreachable_tail


@cache
def _run(kg: float, max_lambda: float, h_des: float, xdot_des: float):
    """xmp2_robust for 6 s from the apex at the set point (each point run once)."""
    return studies.closed_loop("xmp2_robust", make_terrain(None, kg=kg, max_lambda=max_lambda),
                               h_des=h_des, xdot_des=xdot_des, duration=6.0)


LOWEST = [
    (5e4, 1.0, 0.31, 0.8),     # fell at 0.38 s, before its first gait
    (5e4, 1.0, 0.31, 1.2),     # fell at 0.31 s
    (1.58e5, 3.0, 0.31, 1.0),  # fell at 0.43 s, on deforming ground
]


@pytest.mark.parametrize("kg, max_lambda, h_des, xdot_des", LOWEST)
def test_soft_ground_at_the_lowest_height_meets_the_acceptance(kg, max_lambda, h_des,
                                                               xdot_des):
    """1 cm above the leg length the leg swings through the apex and the stride's mean speed
    is not its apex speed: the controller aims at the apex speed that gives the mean speed."""
    run = _run(kg, max_lambda, h_des, xdot_des)
    (e,) = studies.segment_errors(run).values()
    assert not run.fell and run.error is None
    assert e["accepted"] and e["settle_gaits"] <= 8
    assert e["apex_error_m"] < 0.005 and e["speed_error_mps"] < 0.05
    assert e["apex_speed_error_mps"] > 0.05      # the apex speed is not the mean speed
    assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12
    assert unreachable_tail(run) == 0


def test_in_place_on_stiff_ground_holds_the_apex_at_0_31_m():
    """ẋ_des = 0 on Table 3's stiff ground, 0.31 m: no fall; the apex held within 3 mm
    (measured 0.3086-0.3104 m), the speed below 0.2 m/s (measured 0.006-0.137 m/s, a slow
    oscillation about a mean of 0.07 m/s): the stance torque can put energy in only over a
    sweep, which needs speed (the OCP envelope: no stride at ẋ = 0 at 0.32 m on k_g 8e4)."""
    run = studies.closed_loop("xmp2_robust", STIFF, h_des=0.31, xdot_des=0.0, duration=6.0)
    rows = run.gait_rows()[-10:]
    assert not run.fell and len(rows) == 10
    assert max(abs(r["apex_height_m"] - 0.31) for r in rows) < 0.003
    assert max(abs(r["apex_speed_mps"]) for r in rows) < 0.2


def test_in_place_higher_the_apex_is_shaped_and_flagged():
    """At 0.33 m in place the actuator cannot hold the apex: the target is lowered (measured
    steady apex 0.314 m), the gaits flagged unreachable, no fall."""
    run = studies.closed_loop("xmp2_robust", STIFF, h_des=0.33, xdot_des=0.0, duration=6.0)
    rows = run.gait_rows()
    assert not run.fell and rows[-1]["unreachable"] is True
    assert TABLE4_ROBOT.L + 0.01 < rows[-1]["apex_height_m"] < 0.33
    assert unreachable_tail(run) == studies.TAIL_GAITS   # the sweep's unreachable_gaits


@pytest.mark.xfail(strict=True, reason="in place it moves at up to 0.14 m/s to put energy in: "
                   "hopping in place without drift is not met")
def test_hops_in_place_with_no_drift():
    run = studies.closed_loop("xmp2_robust", STIFF, h_des=0.31, xdot_des=0.0, duration=6.0)
    rows = run.gait_rows()[-10:]
    assert max(abs(r["apex_speed_mps"]) for r in rows) < 0.05


@pytest.mark.parametrize("kg, max_lambda, h_des, xdot_des", [
    (1.58e5, 2.0, 0.335, 0.2),  # fell at 2.28 s with the stance torque bounded at low speed
    (1.58e5, 3.0, 0.31, 0.1),   # fell at 0.75 s
    (5e4, 2.0, 0.335, 0.0),     # fell at 1.64 s
])
def test_low_speed_on_deforming_ground_never_falls(kg, max_lambda, h_des, xdot_des):
    """Set points the actuator cannot hold (the ground takes more per stance than τ_max
    gives over the short sweep of low speed): no fall, |τ| ≤ τ_max."""
    run = studies.closed_loop("xmp2_robust", make_terrain(None, kg=kg, max_lambda=max_lambda),
                              h_des=h_des, xdot_des=xdot_des, duration=6.0)
    assert not run.fell and run.error is None and len(run.gait_rows()) >= 20
    assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12


INSIDE = [
    # with a passive first stance, settled in 9, 18 and 9 gaits
    (1.58e5, 2.0, 0.335, 1.1),
    (1.58e5, 2.0, 0.335, 0.6),
    (5e4, 1.0, 0.335, 1.2),
    # with (41)'s sweep rate at ẋ_des, in 9, 10 and 25
    (5e4, 2.0, 0.31, 1.1),
    (5e4, 2.0, 0.31, 1.2),
    (5e5, 2.0, 0.31, 1.1),
]


@pytest.mark.parametrize("kg, max_lambda, h_des, xdot_des", INSIDE)
def test_settles_within_8_gaits_inside_the_envelope(kg, max_lambda, h_des, xdot_des):
    """Inside the OCP envelope, where a passive first stance lost a gait's worth of the
    ground's loss that the actuator repaid over 9-18 gaits, or the angle for ẋ_des during
    the first gaits' speed loss delayed the settling past 8 gaits: judged by the acceptance
    (the mean speed)."""
    run = _run(kg, max_lambda, h_des, xdot_des)
    (e,) = studies.segment_errors(run).values()
    assert not run.fell and run.error is None
    assert e["accepted"] and e["settle_gaits"] <= 8
    assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12


def test_a_lossy_start_does_not_run_the_speed_down():
    """k_g 5e4, max λ 1, 0.36 m, 1.0 m/s: the first stances lose speed (0.95 m/s at the first
    apex, 0.78 at the second) and the torque saturates. With (41)'s sweep rate at ẋ_des the
    angle was too steep for the speed the robot had: every stance braked and the speed ran
    down to about 0.44 m/s. At the stance's mean speed the speed comes back; the apex stays
    shaped below h_des (a constant stance torque within τ_max cannot hold 0.36 m here)."""
    terrain = make_terrain(None, kg=5e4, max_lambda=1.0)
    runs = {on: studies.closed_loop("xmp2_robust", terrain, h_des=0.36, xdot_des=1.0,
                                    duration=6.0, parts=RobustParts(stance_speed=on))
            for on in (False, True)}
    for run in runs.values():
        assert not run.fell and run.error is None
        assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12
    before = runs[False].gait_rows()[-5:]
    assert np.mean([r["apex_speed_mps"] for r in before]) < 0.5
    after = runs[True].gait_rows()[-5:]
    assert max(abs(r["apex_speed_mps"] - 1.0) for r in after) < 0.05
    assert all(r["unreachable"] and r["apex_height_m"] < 0.36 for r in after)


@pytest.mark.slow
@pytest.mark.parametrize("ground", ["stiff", "moderate", "soft"])
@pytest.mark.parametrize("max_lambda", [1.0, 2.0, 3.0])
def test_from_an_apex_at_rest_in_place_it_never_falls(ground, max_lambda):
    """ẋ_des = 0 from an apex at rest on Table 3's grounds with max λ 1-3 at 0.36 m, the
    map's highest set point (the map's `rest_starts` covers its three heights): no fall,
    |τ| ≤ τ_max, and it keeps hopping."""
    terrain = make_terrain(ground, max_lambda=max_lambda)
    run = studies.closed_loop("xmp2_robust", terrain, h_des=0.36, xdot_des=0.0, duration=6.0)
    assert not run.fell and run.error is None and len(run.gait_rows()) >= 20
    assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12
