"""Energy books: E(t) − E(0) = actuator + ground works − damping, on every terrain."""
import pytest

from monopod import simulate as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import (FIG2_ROBOT, MODERATE, RIGID, SOFT, STIFF, TABLE4_ROBOT,
                            permanent_deformation)

TERRAINS = {"soft": SOFT, "moderate": MODERATE, "stiff": STIFF,
            "soft_max_lambda_2": permanent_deformation(SOFT, 2.0),
            "stiff_hunt_crossley": STIFF.with_(model="hunt_crossley")}
OPTIONS = S.SimOptions(rtol=1e-8, atol=1e-10, max_gaits=2)


@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_books_close_on_every_terrain(name):
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8, slip_torque=-4.0,
                             slip_duration=0.01)
    r = S.simulate(TABLE4_ROBOT, TERRAINS[name], ctrl, ini, 1.0, Targets(0.33, 0.8), OPTIONS)
    assert len(r.gaits) == 2
    for g in r.gaits:
        assert abs(g.balance_residual) <= 1e-6 * g.energy_start
        assert g.leg_damping > 0 and g.hip_damping > 0
        assert g.ground_work_normal < 0            # the ground dissipates (c_a > 0)
        assert g.ground_work_tangential <= 0       # friction never adds energy
    assert abs(r.balance_residual()).max() <= 1e-6 * r.mechanical_energy[0]
    # books are cumulative integrals of non-negative losses
    assert (r.book("leg_damping")[1:] >= r.book("leg_damping")[:-1] - 1e-12).all()


def test_books_close_on_rigid_ground_sm():
    ini = S.flight_state(FIG2_ROBOT, 0.32, 1.0)
    ctrl = FixedPDController(gamma_td=0.08, stance_torque=-1.0)
    r = S.simulate(FIG2_ROBOT, RIGID, ctrl, ini, 1.0, Targets(0.33, 0.8),
                   S.SimOptions(rtol=1e-8, atol=1e-10, max_gaits=3))
    assert len(r.gaits) == 3
    for g in r.gaits:
        assert abs(g.balance_residual) <= 1e-6 * g.energy_start
        assert g.actuator_work_stance > 0          # τ < 0 while γ decreases: work done
