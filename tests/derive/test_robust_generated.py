"""The robust x-MP-II's generated functions against independent references: the touchdown
residual of (41) against an integration of (34) by scipy, the flight prediction against
scipy's integration of the compiled model, and both against the expressions the runtime
typed before they were derived (numbers kept from that version)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from monopod import functions
from monopod.params import TABLE4_ROBOT

SM_STANCE = dict(M_eq=4.0, k_eq=9000.0, b_eq=20.0, L=0.3, g=9.81, xdot_des=0.8,
                 y_apex_est=0.335, dt_stance=0.08, h_des=0.335, y_ft_lo=-0.002)


def integrated_liftoff_speed(gamma, tau, M_eq, k_eq, b_eq, L, g, xdot_des, y_apex_est,
                             dt_stance, **_):
    """ẏ(Δt_s) of (34) with the stance torque's vertical force −τ sin φ cos φ / y of (2),
    (12), from the touchdown (35), (36), by scipy."""
    def rhs(t, s):
        phi = gamma - xdot_des * t / L
        force = -tau * math.sin(phi) * math.cos(phi) / s[0]
        return [s[1], (k_eq * L * math.cos(phi) - M_eq * g - b_eq * s[1] - k_eq * s[0]
                       + force) / M_eq]
    y0 = L * math.cos(gamma)
    sol = solve_ivp(rhs, (0.0, dt_stance), [y0, -math.sqrt(2 * g * (y_apex_est - y0))],
                    rtol=1e-11, atol=1e-12)
    return float(sol.y[1, -1])


def desired_liftoff_speed(gamma, L, g, xdot_des, h_des, dt_stance, y_ft_lo, **_):
    """(40) at (39)."""
    return math.sqrt(2 * g * (h_des - y_ft_lo - L * math.cos(gamma - xdot_des * dt_stance / L)))


@pytest.mark.parametrize("gamma", [0.05, 0.1, 0.2])
def test_touchdown_residual_without_torque_is_34_integrated(gamma):
    f = functions.load("xmp2_touchdown_residual")
    got = float(f(gamma_td=gamma, **SM_STANCE, tau_s=0.0, slip_torque=0.0,
                  slip_duration=0.0)["residual"])
    expected = (integrated_liftoff_speed(gamma, 0.0, **SM_STANCE)
                - desired_liftoff_speed(gamma, **SM_STANCE))
    assert got == pytest.approx(expected, abs=1e-8)


@pytest.mark.parametrize("gamma", [0.05, 0.1, 0.2])
@pytest.mark.parametrize("tau", [-2.0, -4.0])
def test_torque_work_in_the_residual_against_an_integration_of_34(gamma, tau):
    """The torque's work enters as vertical kinetic energy at liftoff, a first-order model:
    its change of the liftoff speed has the sign of the integrated force's and, measured,
    0.7 (γ_td 0.2 rad) to 2.2 (0.05 rad) times its size; linear in τ."""
    f = functions.load("xmp2_touchdown_residual")

    def residual(t):
        return float(f(gamma_td=gamma, **SM_STANCE, tau_s=t, slip_torque=0.0,
                       slip_duration=0.0)["residual"])
    got = residual(tau) - residual(0.0)
    expected = (integrated_liftoff_speed(gamma, tau, **SM_STANCE)
                - integrated_liftoff_speed(gamma, 0.0, **SM_STANCE))
    assert got < 0.0 and expected < 0.0
    assert 0.5 < got / expected < 2.5
    assert residual(2 * tau) - residual(0.0) == pytest.approx(2 * got, rel=0.02)


def test_touchdown_residual_equals_the_former_runtime_expression():
    """Values of the expression the controller built in CasADi before (41) was derived."""
    f = functions.load("xmp2_touchdown_residual")
    former = {0.05: -0.3999906545576153, 0.1: -0.3023773798049024, 0.2: -0.113180224990301}
    for gamma, value in former.items():
        got = float(f(gamma_td=gamma, **SM_STANCE, tau_s=-2.0, slip_torque=-4.0,
                      slip_duration=0.01)["residual"])
        assert got == pytest.approx(value, rel=1e-12)


def test_flight_prediction_against_scipy():
    """dm_flight_prediction (RK4) against scipy's DOP853 on the compiled dm_terms with the
    flight PD (5) typed here, from a liftoff with the leg swinging forward."""
    robot = TABLE4_ROBOT
    params = robot.vector()
    terms = functions.load("dm_terms")
    gamma_td, kp, kd = 0.15, 150.0, 2.4

    def rate(t, x):
        H, V = (np.array(v) for v in terms(x[:4], x[4:], params))
        tau = min(robot.tau_max, max(-robot.tau_max, kp * (gamma_td - x[1]) - kd * x[5]))
        return np.concatenate([x[4:], np.linalg.solve(H, np.array([0, tau, 0, 0])
                                                      - V.ravel())])
    x0 = np.array([0.299, -0.25, 0.1, 0.001, 0.05, -1.0, 0.7, 0.5])
    f = functions.load("dm_flight_prediction")
    states, body_y = (np.array(v) for v in f(x0, [gamma_td, kp, kd], params, robot.tau_max)[:2])
    steps = states.shape[1]
    t = 5e-4 * np.arange(1, steps + 1)
    ref = solve_ivp(rate, (0.0, t[-1]), x0, method="DOP853", t_eval=t, rtol=1e-11,
                    atol=1e-12)
    l, gamma, y_ft = ref.y[0], ref.y[1], ref.y[3]
    assert np.abs(body_y.ravel() - (y_ft + l * np.cos(gamma))).max() < 1e-7     # (25)
    assert np.abs(states[:4] - ref.y[:4]).max() < 1e-6
