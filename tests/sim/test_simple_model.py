"""The Simple Model path on rigid ground (Section 2)."""
import math

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import FIG2_ROBOT, RIGID, SOFT


def test_sm_touchdown_stance_and_liftoff():
    gamma = 0.08
    h0, xd0 = 0.32, 1.0
    ctrl = FixedPDController(gamma_td=gamma, stance_torque=-1.0)
    r = S.simulate(FIG2_ROBOT, RIGID, ctrl, S.flight_state(FIG2_ROBOT, h0, xd0), 0.5,
                   Targets(0.33, 0.8), options=S.SimOptions(max_gaits=1, rtol=1e-10, atol=1e-10))
    L, g = FIG2_ROBOT.L, FIG2_ROBOT.g
    td = r.events_of("touchdown")[0]
    # ballistic flight until the body is at L cos γ_td, Eqs. (3)-(4)
    assert td.t == pytest.approx(math.sqrt(2 * (h0 - L * math.cos(gamma)) / g), abs=1e-9)
    assert td.info["x"] == pytest.approx(xd0 * td.t + L * math.sin(gamma), abs=1e-9)
    lo = r.events_of("liftoff")[0]
    assert lo.q[0] == pytest.approx(L, abs=1e-9)           # leg back at its free length
    assert lo.q[1] < 0 < td.q[1]                           # the leg swept past vertical
    stance = (r.t > td.t) & (r.t < lo.t)
    foot = r.body_pos[stance] + r.q[stance, 0:1] * np.c_[np.sin(r.q[stance, 1]),
                                                         -np.cos(r.q[stance, 1])]
    assert np.allclose(foot[:, 0], td.info["x"], atol=1e-9)   # the foot is a fixed pivot
    assert np.allclose(foot[:, 1], 0.0, atol=1e-9)
    m = ctrl.calls[0]
    assert m.stance_time == pytest.approx(lo.t - td.t) and m.actuator_work_stance > 0


def test_sm_bad_input():
    ctrl = FixedPDController(0.1)
    with pytest.raises(ValueError, match="rigid"):
        S.simulate(FIG2_ROBOT, SOFT, ctrl, S.flight_state(FIG2_ROBOT, 0.35, 0.0), 1.0,
                   Targets(0.33, 0.8))
    with pytest.raises(ValueError, match="below the ground"):
        S.simulate(FIG2_ROBOT, RIGID, ctrl, S.SMState((0.0, 0.2, 0.0, 0.0)), 1.0,
                   Targets(0.33, 0.8))
