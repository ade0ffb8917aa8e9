"""The robust x-MP-II on hard points of the controller map (k_g, max λ, h_des, ẋ_des; Table
3's moderate friction and damping, 6 s from the apex at the set point): where it fell in its
first stance on the softest ground it now settles, |τ| ≤ τ_max; hopping in place."""
from __future__ import annotations

import numpy as np
import pytest

from monopod import studies
from monopod.params import STIFF, TABLE4_ROBOT, make_terrain


@pytest.mark.parametrize("kg, max_lambda, h_des, xdot_des", [
    (5e4, 1.0, 0.31, 0.8),     # fell at 0.38 s, before its first gait
    (5e4, 1.0, 0.31, 1.2),     # fell at 0.31 s
    (1.58e5, 3.0, 0.31, 1.0),  # fell at 0.43 s, on deforming ground
])
def test_soft_ground_at_the_lowest_height_settles(kg, max_lambda, h_des, xdot_des):
    run = studies.closed_loop("xmp2_robust", make_terrain(None, kg=kg, max_lambda=max_lambda),
                              h_des=h_des, xdot_des=xdot_des, duration=6.0)
    (e,) = studies.segment_errors(run).values()
    assert not run.fell and run.error is None
    assert e["accepted"] and e["settle_gaits"] <= 8
    assert e["apex_error_m"] < 0.005 and e["speed_error_mps"] < 0.05
    assert np.max(np.abs(run.result.tau)) <= TABLE4_ROBOT.tau_max + 1e-12


def test_hops_in_place_on_stiff_ground_without_falling():
    """ẋ_des = 0 on Table 3's stiff ground, 0.31 m: no fall, the speed stays below 0.05 m/s
    (measured 0.043 m/s: a slow drift) and the apex above L."""
    run = studies.closed_loop("xmp2_robust", STIFF, h_des=0.31, xdot_des=0.0, duration=6.0)
    rows = run.gait_rows()[-10:]
    assert not run.fell and len(rows) == 10
    assert abs(np.mean([r["apex_speed_mps"] for r in rows])) < 0.05
    assert min(r["apex_height_m"] for r in rows) > TABLE4_ROBOT.L


@pytest.mark.xfail(strict=True, reason="in place the apex decays to ~0.305 m and the robot "
                   "drifts at 0.04 m/s (stiff) to 0.19 m/s (k_g 5e4): not yet met")
def test_hops_in_place_holding_the_apex_with_no_drift():
    run = studies.closed_loop("xmp2_robust", STIFF, h_des=0.31, xdot_des=0.0, duration=6.0)
    rows = run.gait_rows()[-10:]
    assert abs(np.mean([r["apex_speed_mps"] for r in rows])) < 0.02
    assert max(abs(r["apex_height_m"] - 0.31) for r in rows) < 0.005
