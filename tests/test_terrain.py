"""Terrain memory (Eqs. (19), (20), (22)) and terrain schedules."""
import math

import numpy as np
import pytest

from monopod import functions
from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import (
    FIG4_GROUND,
    FIG6_GROUND,
    MODERATE,
    RIGID,
    SOFT,
    STIFF,
    TABLE4_ROBOT,
    permanent_deformation,
)
from monopod.terrain import TerrainMemory, TerrainSchedule

_RD = functions.load("residual_depth")


def _memory(terrain, radius=0.005):
    return TerrainMemory(terrain, radius, lambda *a: float(_RD(*a)))


def test_fixed_lambda_residual_depth_closed_form():
    """λ_c = 1, λ_r = λ: (22) gives y_e = y_cmax (1 − λ^(−1/n))."""
    lam, n, y_c = 2.0, FIG4_GROUND.n, 0.02
    mem = _memory(FIG4_GROUND.with_(fixed_lambda=lam))
    pt = mem.point_at(0.0)
    inst = mem.max_compression(pt, mem.start_instance(pt), y_c)
    assert (inst.lambda_c, inst.lambda_r) == (1.0, lam)
    assert inst.y_e == pytest.approx(y_c * (1 - lam ** (-1 / n)), rel=1e-12)


def test_instances_chain_lambda_and_depth():
    """Recompression: λ_c^{i+1} = λ_r^i, y_e^{i} carried; λ_r^i = 1 + a(1 − e^{−iβ})
    (a=0.5, β=1)."""
    mem = _memory(FIG6_GROUND)
    pt = mem.point_at(0.0)
    i1 = mem.max_compression(pt, mem.start_instance(pt), 1e-4)
    assert i1.lambda_r == pytest.approx(1 + 0.5 * (1 - math.exp(-1)))
    i2 = mem.start_instance(pt)
    assert (i2.i, i2.lambda_c, i2.y_e_prev) == (2, i1.lambda_r, i1.y_e)
    i2 = mem.max_compression(pt, i2, 2e-4)
    assert i2.lambda_r == pytest.approx(1 + 0.5 * (1 - math.exp(-2)))
    r = (i2.lambda_c / i2.lambda_r) ** (1 / FIG6_GROUND.n)
    assert i2.y_e == pytest.approx(2e-4 * (1 - r) + i1.y_e * r, rel=1e-12)
    assert i2.y_e > i1.y_e > 0


def test_hunt_crossley_has_no_memory():
    mem = _memory(SOFT.with_(model="hunt_crossley"))
    pt = mem.point_at(0.0)
    inst = mem.max_compression(pt, mem.start_instance(pt), 0.01)
    assert (inst.lambda_c, inst.lambda_r, inst.y_e) == (1.0, 1.0, 0.0)


def test_points_found_by_position():
    mem = _memory(SOFT.with_(a=lambda i: 1.0), radius=0.005)
    p = mem.point_at(0.10)
    mem.max_compression(p, mem.start_instance(p), 0.01)
    assert mem.point_at(0.103) is p                  # lands back in its crater
    assert mem.point_at(0.2) is not p                # a fresh point further on
    assert mem.region(0.101)[2] == p.y_e > 0        # the crater's depth under x
    a, b, ye = mem.region(0.15)
    assert (a, b, ye) == (pytest.approx(0.105), pytest.approx(0.195), 0.0)


def test_overlapping_craters_split_at_their_midpoint():
    """Craters closer than two radii overlap; the nearer one covers x (crater_at), so the
    stretch of one surface depth that region() gives ends at the midpoint, where point_at
    switches craters: a foot over a crater's surface lands in that crater."""
    mem = _memory(SOFT.with_(a=lambda i: 1.0), radius=0.005)
    left = mem.point_at(0.100)
    mem.max_compression(left, mem.start_instance(left), 0.02)
    right = mem.point_at(0.1075)                     # 7.5 mm on: a crater of its own
    assert right is not left
    mem.max_compression(right, mem.start_instance(right), 0.01)
    assert left.y_e > right.y_e > 0
    assert mem.region(0.1030) == (pytest.approx(0.095), pytest.approx(0.10375), left.y_e)
    assert mem.region(0.1045) == (pytest.approx(0.10375), pytest.approx(0.1125), right.y_e)
    for x in (0.1036, 0.1037, 0.1038, 0.1039):
        a, b, depth = mem.region(x)
        assert a <= x <= b and mem.point_at(x).y_e == depth


def test_bad_terrain_input():
    with pytest.raises(ValueError, match="rigid"):
        _memory(RIGID)
    with pytest.raises(ValueError, match="contact_radius"):
        _memory(SOFT, radius=0.0)
    with pytest.raises(ValueError, match="mu_c"):
        SOFT.with_(mu_c=0.9)
    with pytest.raises(ValueError, match="fixed_lambda"):
        FIG4_GROUND.with_(fixed_lambda=0.5)
    with pytest.raises(ValueError, match="k_g"):
        SOFT.with_(k_g=float("nan"))


def test_schedule_by_time():
    sch = TerrainSchedule.of([(0.0, STIFF), (2.0, MODERATE), (4.0, SOFT)])
    assert sch.at(0.0) is STIFF and sch.at(2.0) is MODERATE and sch.at(9.0) is SOFT
    assert sch.change_times() == [2.0, 4.0]
    assert TerrainSchedule.of(SOFT).at(5.0) is SOFT
    with pytest.raises(ValueError, match="start at 0"):
        TerrainSchedule.of([(1.0, SOFT)])
    with pytest.raises(ValueError, match="increase"):
        TerrainSchedule.of([(0.0, SOFT), (0.0, STIFF)])


def test_a_foot_leaving_its_crater_below_ground_stays_in_its_hole():
    """Fixed PD (γ_td 0.1 rad, τ_s −2 Nm) on soft ground with permanent deformation (max λ
    2): the foot leaves its ~5 mm crater below y = 0 and moving sideways. It stays in the
    crater's hole until it rises above y = 0 (hole_cleared), so it does not touch down on the
    rim (before this rule: a touchdown at 2.3 mm initial penetration, a 2.7 ms contact).
    Every touchdown starts at zero penetration from the surface it lands on, the force
    rises continuously from 0, and no contact is shorter than 1 ms."""
    r = S.simulate(TABLE4_ROBOT, permanent_deformation(SOFT, 2.0),
                   FixedPDController(gamma_td=0.1, stance_torque=-2.0),
                   S.flight_state(TABLE4_ROBOT, 0.33, 0.8), 0.6, Targets(0.33, 0.8))
    off, cleared = r.events_of("foot_off")[0], r.events_of("hole_cleared")[0]
    assert off.q[3] < -1e-3 and off.qdot[2] != 0.0           # below ground, moving sideways
    assert cleared.t > off.t and cleared.q[3] == pytest.approx(0.0, abs=1e-9)
    tds = r.events_of("touchdown")
    assert not [e for e in tds if off.t < e.t < cleared.t]
    assert len(tds) >= 3
    ends = r.event_times("foot_off")
    for e in tds:
        assert -e.q[3] - e.info["y_e"] == pytest.approx(0.0, abs=1e-8)   # y_g = y_e^{i-1}
        k = np.searchsorted(r.t, e.t, side="right")                   # first contact sample
        assert 0.0 <= r.F_g[k] < 1.0                                    # N, from 0
        later = ends[ends > e.t]
        assert later.size == 0 or later[0] - e.t > 1e-3
