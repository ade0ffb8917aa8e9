"""A stance ends as Section 3 defines it: the robot as a whole leaves the ground with its CoM
moving up. On very stiff, undamped ground the foot bounces many times within a stance
while the leg spring is still compressed; those bounces stay rebounds."""
from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import TABLE4_ROBOT, Terrain

HARD = Terrain("hard", k_g=1e9, c_a=0.0, mu_s=0.8, mu_c=0.6, model="hunt_crossley")


def test_micro_bounces_on_hard_ground_are_rebounds_not_gaits():
    r = S.simulate(TABLE4_ROBOT, HARD, XMP2Controller(TABLE4_ROBOT),
                   S.flight_state(TABLE4_ROBOT, 0.33, 0.8), 1.8, Targets(0.33, 0.8))
    assert r.status == "complete"
    foot_offs = r.events_of("foot_off")
    assert len(foot_offs) > 100                    # the foot bounces a lot ...
    assert 5 <= len(r.gaits) <= 10                 # ... but a gait lasts ~0.2 s
    assert all(g.rebounds > 5 for g in r.gaits)
    # between a liftoff and the next touchdown the flight reaches its apex
    kinds = [e.kind for e in r.events if e.kind in ("liftoff", "touchdown", "apex")]
    for k, kind in enumerate(kinds[:-1]):
        if kind == "liftoff":
            assert kinds[k + 1] == "apex"
    # every foot-off is settled as exactly one of liftoff or rebound, at its own time
    settled = [e for e in r.events if e.kind in ("liftoff", "rebound")]
    assert len(settled) == len(foot_offs)
    assert [e.t for e in settled] == [e.t for e in foot_offs]
    assert sum(e.info["liftoff"] for e in foot_offs) == len(r.events_of("liftoff"))


def test_huge_friction_costs_no_more_integrator_steps_than_ordinary_friction():
    """A friction cone that is never left costs nothing extra: at μ = 1e6 the slip at
    touchdown ends within microseconds, and the integrator is not driven past it through
    the slip's exploding dynamics (it took ~10⁵ steps per stance)."""
    from monopod.params import MODERATE

    def steps(mu):
        r = S.simulate(TABLE4_ROBOT, MODERATE.with_(mu_s=mu, mu_c=0.9 * mu),
                       XMP2Controller(TABLE4_ROBOT), S.flight_state(TABLE4_ROBOT, 0.33, 0.8),
                       1.0, Targets(0.33, 0.8))
        assert r.status == "complete" and len(r.gaits) == 4
        return r.stats["integrator_steps"]

    assert steps(1e6) < 1.5 * steps(0.6)
