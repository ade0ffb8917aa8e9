"""Energy books: E(t) − E(0) = actuator + ground works − damping, on every terrain.

The books are judged against the stride energy (GaitSummary.stride_energy: the sum of the
absolute values of the gait's works and losses), which does not depend on where the
potential energy's zero lies; they must close to 1e-6 of it."""
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import (
    FIG2_ROBOT,
    MODERATE,
    RIGID,
    SOFT,
    STIFF,
    TABLE4_ROBOT,
    permanent_deformation,
)

TERRAINS = {"soft": SOFT, "moderate": MODERATE, "stiff": STIFF,
            "soft_max_lambda_2": permanent_deformation(SOFT, 2.0),
            "stiff_hunt_crossley": STIFF.with_(model="hunt_crossley")}


def _two_gaits(terrain, rtol=1e-8, atol=1e-10):
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8, slip_torque=-4.0,
                             slip_duration=0.01)
    return S.simulate(TABLE4_ROBOT, terrain, ctrl, ini, 1.0, Targets(0.33, 0.8),
                      options=S.SimOptions(rtol=rtol, atol=atol, max_gaits=2))


@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_books_close_on_every_terrain(name):
    r = _two_gaits(TERRAINS[name])
    assert len(r.gaits) == 2
    for g in r.gaits:
        # at rtol 1e-8 the residual is <= 8e-8 of the stride energy (0.5-1.2 J here)
        assert abs(g.balance_residual) <= 1e-6 * g.stride_energy
        assert g.leg_damping > 0 and g.hip_damping > 0
        assert g.ground_work_normal < 0            # the ground dissipates (c_a > 0)
        assert g.ground_work_tangential <= 0       # friction never adds energy
    # the run ends at the second liftoff: its samples are the two gaits
    assert r.t[-1] == pytest.approx(r.gaits[-1].t_lo)
    run_scale = sum(g.stride_energy for g in r.gaits)
    assert abs(r.balance_residual()).max() <= 1e-6 * run_scale
    # books are cumulative integrals of non-negative losses
    assert (r.book("leg_damping")[1:] >= r.book("leg_damping")[:-1] - 1e-12).all()


def test_book_residual_is_integration_error():
    """The residual falls with the integrator tolerance (no model or bookkeeping error
    floor): from rtol 1e-8 to 1e-10 the worst gait's residual drops more than tenfold on
    the moderate ground. (Per gait the error of a variable-step BDF run does not scale
    smoothly: a gait whose coarse residual happens to be small may drop less.)"""
    coarse, fine = (_two_gaits(MODERATE, rtol, rtol * 1e-2) for rtol in (1e-8, 1e-10))
    assert len(coarse.gaits) == len(fine.gaits) == 2
    worst = [max(abs(g.balance_residual) for g in r.gaits) for r in (coarse, fine)]
    assert worst[1] < 0.1 * worst[0]
    for b in fine.gaits:
        assert abs(b.balance_residual) <= 1e-8 * b.stride_energy


def test_books_close_on_rigid_ground_sm():
    ini = S.flight_state(FIG2_ROBOT, 0.32, 1.0)
    ctrl = FixedPDController(gamma_td=0.08, stance_torque=-1.0)
    r = S.simulate(FIG2_ROBOT, RIGID, ctrl, ini, 1.0, Targets(0.33, 0.8),
                   options=S.SimOptions(rtol=1e-8, atol=1e-10, max_gaits=3))
    assert len(r.gaits) == 3
    for g in r.gaits:
        assert abs(g.balance_residual) <= 1e-6 * g.stride_energy
        assert g.actuator_work_stance > 0          # τ < 0 while γ decreases: work done
