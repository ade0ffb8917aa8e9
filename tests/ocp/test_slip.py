"""The stride OCP with slip allowed: the slide after touchdown, checked in the simulator."""
import numpy as np
import pytest

from monopod import ocp
from monopod.params import SOFT, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
SETTINGS = ocp.OcpSettings(elements=(10, 6, 6, 10), slip_elements=4)


@pytest.fixture(scope="module")
def slipping():
    return ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude",
                            settings=SETTINGS,
                            allow_slip=True)


def test_slip_allowed_solve_resimulates(slipping):
    s = slipping
    assert s.phases == ocp.SLIP_PHASES and s.status == "Solve_Succeeded"
    start, end = s.slip_interval
    assert start == pytest.approx(s.durations[0])
    assert end - start > 1e-3          # the optimum does slide (ms), not a token interval
    # the simulator, replaying the torque open loop, finds the foot sticking when the OCP
    # says it does (its own slip-to-stick guard) and lands on the same end state
    assert s.resimulation_defect < SETTINGS.max_resimulation_defect
    _, detail = ocp.resimulate(s, ROBOT, SOFT)
    sticks = [e.t for e in detail["result"].events if e.kind == "slip_to_stick"]
    assert sticks and sticks[0] == pytest.approx(end, abs=5e-4)


def test_slip_phase_obeys_coulomb_friction(slipping):
    s = slipping
    inside = (s.phase == ocp.SLIP_PHASES.index("slip")) & np.isfinite(s.F_t)
    assert inside.sum() > 0
    assert np.allclose(np.abs(s.F_t[inside]), SOFT.mu_c * s.F_g[inside], rtol=1e-9)
    stick = np.isin(s.phase, [2, 3]) & np.isfinite(s.F_t) & (s.F_g > 0)
    assert np.all(np.abs(s.F_t[stick]) <= SOFT.mu_s * s.F_g[stick] + 1e-6)
    # the foot slides one way and stops: ẋ_ft keeps its sign, 0 at the end of the slide
    foot_speed = s.qdot[s.phase == ocp.SLIP_PHASES.index("slip"), 2]
    assert np.all(foot_speed >= -1e-9) or np.all(foot_speed <= 1e-9)


def test_slip_lowers_the_optimal_effort(slipping):
    stuck = ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude",
                             settings=SETTINGS)
    assert slipping.cost < stuck.cost
