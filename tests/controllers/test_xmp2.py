"""x-MP-II pieces against independent references: the equivalent parameters (27), (31) from
a synthetic stance with known k and b, the closed form (42) against a numerical solution of
(34)-(41), the run-time call against the generated Function, saturation and slip (c)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from monopod.controllers import closed_forms
from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import FIG2_ROBOT, TABLE4_ROBOT
from tests.helpers.measurements import measurement
from tests.helpers.sm_reference import sm_stance


@pytest.mark.parametrize("b", [3.0, 30.0])
def test_equivalent_params_recover_k_and_b_of_a_synthetic_stance(b):
    """A vertical SM bounce without gravity is the half-sine stance (30) assumes, up to the
    damping ratio ζ = b / (2√(k m)): k' and b' must come back within O(ζ)."""
    p = FIG2_ROBOT
    s = sm_stance(p.m_b, p.L, p.k, b, 0.0, 0.0, 0.0, -0.7)
    ctrl = XMP2Controller(TABLE4_ROBOT)  # M' = M = 4 kg = m_b
    k_eq, b_eq = ctrl.equivalent_params(s["stance_time"], p.L - s["y_min"], s["damping_loss"])
    zeta = b / (2.0 * math.sqrt(p.k * p.m_b))
    assert k_eq == pytest.approx(p.k, rel=2.0 * zeta)
    assert b_eq == pytest.approx(b, rel=2.0 * zeta)


def numeric_touchdown_angle(M, k, b, L, g, xdot, h_des, dt, y_apex, y_ft_lo):
    """Solve (41) for γ_td by integrating (34) from (35)-(36) and matching (39)-(40)."""
    def miss(gamma):
        y0 = L * math.cos(gamma)                                          # (35)
        v0 = -math.sqrt(2 * g * (y_apex - y0))                            # (36)
        rhs = lambda t, s: [s[1], (k * L * math.cos(gamma - xdot * t / L) - M * g
                                   - b * s[1] - k * s[0]) / M]            # (34)
        sol = solve_ivp(rhs, (0, dt), [y0, v0], rtol=1e-11, atol=1e-12)
        y_lo = y_ft_lo + L * math.cos(gamma - xdot * dt / L)              # (39)
        return sol.y[1, -1] - math.sqrt(2 * g * (h_des - y_lo))           # (40), (41)
    return brentq(miss, 0.0, 0.5)


@pytest.mark.parametrize("k_eq, b_eq, h_des, xdot, y_apex", [
    (12000.0, 3.0, 0.33, 0.8, 0.33), (8000.0, 20.0, 0.34, 0.8, 0.325),
    (6000.0, 40.0, 0.32, 1.0, 0.33)])
def test_closed_form_42_solves_41_up_to_its_taylor_expansion(k_eq, b_eq, h_des, xdot, y_apex):
    """(42) linearises the square roots of (36), (40) about cos = 1: it must agree with the
    exact root of (41) to well under a degree at these 5°–14° angles."""
    M, L, g = 4.0, 0.3, 9.81
    dt = math.pi * math.sqrt(M / k_eq)
    ctrl = XMP2Controller(TABLE4_ROBOT)
    closed = ctrl.touchdown_angle(k_eq, b_eq, Targets(h_des, xdot), dt, y_apex, 0.0)
    exact = numeric_touchdown_angle(M, k_eq, b_eq, L, g, xdot, h_des, dt, y_apex, 0.0)
    assert closed == pytest.approx(exact, abs=math.radians(0.5))  # remainder ≲ 0.2° here


def test_runtime_call_equals_the_generated_function():
    f = closed_forms.generated("xmp2_touchdown_angle")
    args = dict(M_eq=4.0, k_eq=9000.0, b_eq=12.0, L=0.3, g=9.81, xdot_des=0.8, h_des=0.33,
                dt_stance=0.066, y_apex_est=0.328, y_ft_lo=-0.002)
    direct = float(f(*[args[f.name_in(i)] for i in range(f.n_in())])[0])
    ctrl = XMP2Controller(TABLE4_ROBOT)
    via = ctrl.touchdown_angle(9000.0, 12.0, Targets(0.33, 0.8), 0.066, 0.328, -0.002)
    assert via == direct


def test_program_saturates_at_tau_max_and_compensates_slip():
    ctrl = XMP2Controller(TABLE4_ROBOT)
    targets = Targets(0.33, 0.8)
    ctrl.initial_program(targets)
    # A large energy deficit (slow, low liftoff) asks for more than τ_max.
    m = measurement(body_vel_lo=np.array([0.3, 0.3]), slip_duration=0.006)
    prog = ctrl.on_foot_off(m, targets)
    step = ctrl.steps[-1]
    assert step.tau_unsaturated < -TABLE4_ROBOT.tau_max
    assert prog.stance_torque == -TABLE4_ROBOT.tau_max
    assert prog.slip_torque == -TABLE4_ROBOT.tau_max and prog.slip_duration == 0.006
    # An energy surplus asks for braking torque, also bounded.
    m = measurement(body_vel_lo=np.array([2.5, 1.5]), slip_duration=0.0)
    prog = ctrl.on_foot_off(m, targets)
    assert prog.stance_torque == TABLE4_ROBOT.tau_max
    assert prog.slip_duration == 0.0 and prog.slip_torque == 0.0


def test_short_contacts_keep_the_former_program():
    """(d), (51): a contact shorter than 0.5 T_n is not a stance. With the body still coming
    down it is a rebound: the foot-off is rejected (None), the stance goes on. With the body
    rising it was a graze in flight: the former program comes back unchanged, so the flight
    PD keeps working. Neither is a gait step."""
    ctrl = XMP2Controller(TABLE4_ROBOT)
    targets = Targets(0.33, 0.8)
    first = ctrl.initial_program(targets)
    assert first.stance_torque == 0.0 and 0.0 < first.gamma_td < 0.4
    falling = np.array([0.8, -0.3])
    assert ctrl.on_foot_off(measurement(t_td=0.2, t_lo=0.21, body_vel_lo=falling),
                            targets) is None
    assert ctrl.rejected == 1 and not ctrl.steps
    rising = np.array([0.8, 0.6])
    assert ctrl.on_foot_off(measurement(t_td=0.2, t_lo=0.2002, body_vel_lo=rising),
                            targets) is first
    assert ctrl.grazes == 1 and ctrl.rejected == 1 and not ctrl.steps


def test_xmp2_needs_the_detailed_model():
    with pytest.raises(ValueError, match="robot"):
        XMP2Controller(FIG2_ROBOT)


def test_energy_model_must_be_approximate_or_full():
    assert XMP2Controller(TABLE4_ROBOT).energy_model == "approximate"   # Table 2 default
    with pytest.raises(ValueError, match="energy_model"):
        XMP2Controller(TABLE4_ROBOT, energy_model="exact")
