"""Hopping in place, low speeds and hopping backwards with the paper's controllers: where
their algorithm is undefined it is guarded physically, and the model's mirror symmetry
makes a negative speed set point hop backwards."""
import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.params import MODERATE, TABLE4_ROBOT
from monopod.results import MODE_CODE

R = TABLE4_ROBOT


def _run(name, xdot, duration=3.0, h=0.33, options=None):
    controller = make_controller(name, R, Targets(h, xdot))
    return S.simulate(R, MODERATE, controller, S.flight_state(R, h, xdot), duration,
                      Targets(h, xdot), options)


@pytest.mark.parametrize("name", ["xmp2", "xmp2_full", "mp"])
@pytest.mark.parametrize("xdot", [0.0, 0.05])
def test_the_paper_controllers_do_not_fall_hopping_in_place_or_at_low_speed(name, xdot):
    r = _run(name, xdot)
    assert not r.events_of("fall") and r.status == "complete"
    assert all(abs(g.apex_speed - xdot) < 0.5 for g in r.gaits[-3:])
    assert np.all(np.abs(r.tau) <= R.tau_max + 1e-9)
    assert np.all(np.abs(r.q[:, 1]) < 0.5)       # never a leg swung to ~1 rad or −3.1 rad


@pytest.mark.parametrize("name", ["xmp2", "mp", "xmp2_robust"])
def test_a_negative_speed_hops_backwards_as_the_mirror_of_forward(name):
    # both at rtol 1e-10: the mirrored run is integrated on its own, so they agree to
    # the integration error
    tight = S.SimOptions(rtol=1e-10, atol=1e-12)
    forward, backward = _run(name, 0.8, 1.5, options=tight), _run(name, -0.8, 1.5, options=tight)
    assert not backward.events_of("fall")
    assert len(forward.gaits) == len(backward.gaits)
    for f, b in zip(forward.gaits[1:], backward.gaits[1:]):   # gait 0 has no apex
        assert b.apex_speed == pytest.approx(-f.apex_speed, abs=1e-6)
        assert b.apex_height == pytest.approx(f.apex_height, abs=1e-6)


@pytest.mark.parametrize("name", ["xmp2", "mp"])
def test_hopping_in_place_the_guarded_controllers_only_lose_energy(name):
    """The low-speed guard applies no stance torque and the leg stays vertical, so nothing
    feeds the losses back: the apex falls gait after gait until the foot no longer leaves
    the ground (README, the controllers: moderate ground, 18 gaits, hopping ends at 3.6 s)."""
    r = _run(name, 0.0, duration=5.0)
    apexes = [g.apex_height for g in r.gaits[1:]]
    assert len(apexes) > 10 and np.all(np.diff(apexes) < 0.0)
    assert R.L < apexes[-1] < R.L + 0.002
    assert r.event_times("liftoff")[-1] < 4.0
    assert np.all(r.tau[r.mode != MODE_CODE["flight"]] == 0.0)     # no torque in contact
