"""Hopping in place, low speeds and hopping backwards with the paper's controllers: where
their algorithm is undefined it is guarded physically (monopod/controllers/low_speed.py),
and the model's mirror symmetry makes a negative speed set point hop backwards."""
import math

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.controllers.low_speed import CREEP_SPEED_MPS, LowSpeedGuard
from monopod.controllers.mp import MPController
from monopod.controllers.pd import FixedPDController
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import MODERATE, SOFT, STIFF, TABLE4_ROBOT

R = TABLE4_ROBOT
TERRAINS = {"soft": SOFT, "moderate": MODERATE, "stiff": STIFF}

# A hop is alive while the foot clears the ground at the apex: the leg hangs at its free
# length L below the body in flight, so the body's apex must exceed L; we ask for 5 mm of
# clearance (the apex the guard settles at: 0.3066 m on soft, 0.3142 m moderate, 0.3174 m
# stiff ground).
APEX_FLOOR_M = R.L + 0.005
GUARD_RUN_S = 10.0


def _run(name, xdot, duration=3.0, h=0.33, options=None, terrain=MODERATE, h0=None):
    controller = make_controller(name, R, Targets(h, xdot))
    start = S.flight_state(R, h if h0 is None else h0, xdot)
    return S.simulate(R, terrain, controller, start, duration, Targets(h, xdot), options=options)


@pytest.mark.parametrize("terrain", list(TERRAINS))
@pytest.mark.parametrize("xdot", [0.0, 0.05])
@pytest.mark.parametrize("name", ["xmp2", "mp"])
def test_the_paper_controllers_keep_hopping_in_place_and_at_low_speed(name, xdot, terrain):
    r = _run(name, xdot, GUARD_RUN_S, terrain=TERRAINS[terrain])
    assert r.status == "complete" and not r.events_of("fall")
    assert r.event_times("liftoff")[-1] > GUARD_RUN_S - 0.5     # hopping to the end
    late = [g for g in r.gaits[1:] if g.t_apex > 2.0]
    assert len(late) > 25
    assert min(g.apex_height for g in late) > APEX_FLOOR_M
    # the speed held at the guard's speed: ẋ_des, but no less than the creep speed a
    # constant torque's sweep needs (low_speed.CREEP_SPEED_MPS), never drifting away
    speed = LowSpeedGuard.speed_target(xdot)
    assert all(0.0 < g.apex_speed < speed + 0.01 for g in late[-10:])
    assert abs(np.mean([g.apex_speed for g in late[-10:]]) - speed) < 0.02
    assert np.all(np.abs(r.tau) <= R.tau_max + 1e-9)
    assert np.all(np.abs(r.q[:, 1]) < 0.5)       # never a leg swung to ~1 rad or −3.1 rad


@pytest.mark.parametrize("h0", [0.31, 0.36])
def test_the_guard_keeps_hopping_from_a_low_or_high_start_on_soft_ground(h0):
    r = _run("mp", 0.0, GUARD_RUN_S, terrain=SOFT, h0=h0)
    assert r.status == "complete"
    assert min(g.apex_height for g in r.gaits[1:] if g.t_apex > 2.0) > APEX_FLOOR_M


def test_xmp2_full_is_guarded_as_xmp2_is():
    r = _run("xmp2_full", 0.0, GUARD_RUN_S, terrain=SOFT)
    assert r.status == "complete"
    assert min(g.apex_height for g in r.gaits[1:] if g.t_apex > 2.0) > APEX_FLOOR_M


def test_a_step_from_speed_into_the_guard_does_not_throw_the_robot_over():
    schedule = [(0.0, Targets(0.33, 0.8)), (4.0, Targets(0.33, 0.0))]
    controller = make_controller("xmp2", R, Targets(0.33, 0.8))
    r = S.simulate(R, SOFT, controller, S.flight_state(R, 0.33, 0.8), GUARD_RUN_S, schedule)
    assert r.status == "complete"
    late = [g for g in r.gaits if g.t_apex > 8.0]   # the speed settles within 4 s
    assert min(g.apex_height for g in late) > APEX_FLOOR_M
    assert all(abs(g.apex_speed - CREEP_SPEED_MPS) < 0.02 for g in late)


@pytest.mark.parametrize("name", ["xmp2", "mp", "xmp2_robust"])
def test_a_negative_speed_hops_backwards_as_the_mirror_of_forward(name):
    # both at rtol 1e-10: the mirrored run is integrated on its own, so they agree to
    # the integration error
    tight = S.SimOptions(rtol=1e-10, atol=1e-12)
    forward, backward = _run(name, 0.8, 1.5, options=tight), _run(name, -0.8, 1.5, options=tight)
    assert not backward.events_of("fall")
    assert len(forward.gaits) == len(backward.gaits)
    for f, b in zip(forward.gaits[1:], backward.gaits[1:], strict=True):   # gait 0 has no apex
        assert b.apex_speed == pytest.approx(-f.apex_speed, abs=1e-6)
        assert b.apex_height == pytest.approx(f.apex_height, abs=1e-6)


def test_without_stance_torque_the_hop_dies_and_the_robot_tips_as_an_inverted_pendulum():
    """Why the guard must keep hopping: with a vertical leg and no stance torque the hop
    dies out, the controller is no longer called (no foot-off), and the robot stands on its
    leg with no torque: γ grows from round-off (1e-17 rad) at the rate λ of the inverted
    pendulum about the foot, I λ² + b_h λ = g (M l + m_l l / 2), I = M l² + m_l l² / 4 + I_l
    (on soft ground it fell at 8.1 s, before the guard kept the hop alive)."""
    r = S.simulate(R, MODERATE, FixedPDController(gamma_td=0.0, stance_torque=0.0),
                   S.flight_state(R, 0.33, 0.0), 10.0, Targets(0.33, 0.0))
    last_liftoff = r.event_times("liftoff")[-1]
    assert last_liftoff < 5.0
    standing = ((r.t > last_liftoff + 1.0) & (np.abs(r.q[:, 1]) > 1e-13)
                & (np.abs(r.q[:, 1]) < 1e-3))
    t, gamma, l = r.t[standing], np.abs(r.q[standing, 1]), float(np.mean(r.q[standing, 0]))
    assert t[-1] - t[0] > 3.0 and gamma[-1] / gamma[0] > 1e6
    growth = np.polyfit(t, np.log(gamma), 1)[0]
    inertia = R.M * l ** 2 + R.m_l * l ** 2 / 4.0 + R.I_l
    weight = R.g * (R.M * l + R.m_l * l / 2.0)
    expected = (-R.b_h + math.sqrt(R.b_h ** 2 + 4.0 * inertia * weight)) / (2.0 * inertia)
    assert growth == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("controller_class", [XMP2Controller, MPController])
def test_the_guard_itself_mirrors_a_negative_speed(controller_class):
    """Built directly (the registry mirrors ẋ_des < 0 before the controller sees it), the
    guard hops backwards as the mirror image of forwards: placement, stance torque and
    x-MP-II's slip compensation all change sign."""
    runs = {}
    for xdot in (0.05, -0.05):
        controller = controller_class(R)
        runs[xdot] = S.simulate(R, SOFT, controller, S.flight_state(R, 0.33, xdot), 5.0,
                                Targets(0.33, xdot))
        assert runs[xdot].status == "complete"
    forward, backward = runs[0.05], runs[-0.05]
    assert len(forward.gaits) == len(backward.gaits)
    for f, b in zip(forward.gaits[1:], backward.gaits[1:], strict=True):
        assert b.apex_speed == pytest.approx(-f.apex_speed, abs=1e-4)
        assert b.apex_height == pytest.approx(f.apex_height, abs=1e-4)
