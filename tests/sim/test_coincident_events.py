"""Coincident guards: in a vertical hop F_t = 0, so the friction-cone guards μ_s F_g ∓ F_t
reach zero at the same instant as the separation guard. The foot must leave the ground
(no skipped event), against an independent reference (scipy Radau at rtol 1e-10)."""
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import SOFT, TABLE4_ROBOT, permanent_deformation
from tests.helpers.dm_vertical_reference import vertical_hops

# rtol 1e-10, atol 1e-12: tight tolerances work (IDAS weighs the algebraic unknowns q̈, F_t
# with an absolute tolerance of at least 1e-9, sim.events.ALGEBRAIC_ATOL_FLOOR)
OPTIONS = S.SimOptions(rtol=1e-10, atol=1e-12, event_tol=1e-10)
BODY_HEIGHT_M = 0.40
KINDS = ("touchdown", "max_compression", "foot_off", "apex")


def _monopod_events(terrain):
    result = S.simulate(TABLE4_ROBOT, terrain, FixedPDController(gamma_td=0.0, stance_torque=0.0),
                        S.flight_state(TABLE4_ROBOT, BODY_HEIGHT_M, 0.0), 0.62,
                        Targets(0.33, 0.0), options=OPTIONS)
    return [e for e in result.events if e.kind in KINDS], result


@pytest.mark.parametrize("max_lambda", [1.0, 2.0], ids=["hunt_crossley", "deforming"])
def test_a_vertical_hop_leaves_the_ground_and_lands_again(max_lambda):
    terrain = SOFT if max_lambda == 1.0 else permanent_deformation(SOFT, max_lambda)
    a = max_lambda - 1.0
    reference = vertical_hops(TABLE4_ROBOT, terrain.k_g, terrain.b_g, terrain.n, a, 1.0,
                              BODY_HEIGHT_M, contacts=2)
    ours, result = _monopod_events(terrain)
    ours = ours[:len(reference)]
    assert [e.kind for e in ours] == [kind for _, kind, _ in reference]
    # two contacts, each ending in a foot-off with the CoM rising, an apex between them
    assert [kind for _, kind, _ in reference].count("touchdown") == 2
    for event, (t_ref, kind, value) in zip(ours, reference, strict=True):
        assert abs(event.t - t_ref) < 1e-8, (kind, event.t, t_ref)
        if kind == "foot_off":
            assert event.info["liftoff"] and value > 0.0
        if kind == "max_compression":
            assert abs(event.info["y_e"] - value) < 1e-9, (event.info["y_e"], value)
    assert len(result.gaits) >= 1 and result.gaits[0].stance_time > 0.0
