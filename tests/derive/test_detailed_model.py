"""Detailed Model physics: the mass matrix is the kinetic-energy metric, symmetric positive
definite; energy is conserved in undamped force-free flight; damping dissipates b_l l̇² + b_h γ̇²."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from monopod import functions
from monopod.params import TABLE4_ROBOT as TABLE4


def test_mass_matrix_symmetric_positive_definite_and_kinetic_metric():
    terms, energy = functions.load("dm_terms"), functions.load("dm_energy")
    rng = np.random.default_rng(1)
    p = TABLE4.vector()
    for _ in range(20):
        q = np.array([rng.uniform(0.15, 0.35), rng.uniform(-1, 1), rng.uniform(-1, 1),
                      rng.uniform(-0.1, 0.3)])
        qd = rng.normal(size=4)
        H = terms(q, qd, p)[0].full()
        assert np.allclose(H, H.T, atol=0)
        assert np.linalg.eigvalsh(H).min() > 0
        kinetic = float(energy(q, qd, p)[0])
        assert kinetic == pytest.approx(0.5 * qd @ H @ qd, rel=1e-12)


def _flight_integrator(params, duration):
    """q̈ = H⁻¹(T − V) with T = 0 (flight, no torque), built on the compiled dm_terms."""
    terms = functions.load("dm_terms")
    x = ca.MX.sym("x", 8)
    H, V = terms(x[:4], x[4:], ca.DM(params))
    ode = ca.vertcat(x[4:], ca.solve(H, -V))
    return ca.integrator("flight", "cvodes", {"x": x, "ode": ode}, 0.0,
                         np.linspace(0, duration, 31),
                         {"abstol": 1e-13, "reltol": 1e-13, "max_num_steps": 200000})


def _energy(x, params):
    k, u = functions.load("dm_energy")(x[:4], x[4:], params)
    return float(k) + float(u)


def test_undamped_force_free_flight_conserves_energy():
    params = TABLE4.with_(b_l=0.0, b_h=0.0).vector()
    x0 = np.array([0.27, 0.2, 0.0, 0.05, 0.3, -1.5, 1.0, 2.0])  # spring compressed, leg swinging
    traj = _flight_integrator(params, 3.0)(x0=x0)["xf"].full()
    e0 = _energy(x0, params)
    drift = max(abs(_energy(traj[:, i], params) - e0) for i in range(traj.shape[1])) / abs(e0)
    assert drift < 1e-8
    assert np.ptp(traj[0]) > 0.01  # the leg really oscillates, the test is not trivial


def test_damping_dissipates_the_rayleigh_power():
    """dE/dt = ∇E · ẋ = −b_l l̇² − b_h γ̇² in force-free flight (exact derivatives of the
    compiled functions, through their generated Jacobians)."""
    params = ca.DM(TABLE4.vector())
    terms, energy = functions.load("dm_terms"), functions.load("dm_energy")
    x = ca.MX.sym("x", 8)
    H, V = terms(x[:4], x[4:], params)
    kinetic, potential = energy(x[:4], x[4:], params)
    power = ca.Function("power", [x], [ca.jtimes(kinetic + potential, x,
                                                 ca.vertcat(x[4:], ca.solve(H, -V)))])
    rng = np.random.default_rng(3)
    for _ in range(5):
        x0 = np.concatenate([[rng.uniform(0.2, 0.3), rng.uniform(-0.5, 0.5), 0.0, 0.05],
                             rng.normal(size=4)])
        expected = -TABLE4.b_l * x0[4] ** 2 - TABLE4.b_h * x0[5] ** 2
        assert float(power(x0)) == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_residual_is_H_qddot_plus_V_minus_T():
    terms, residual = functions.load("dm_terms"), functions.load("dm_residual")
    rng = np.random.default_rng(2)
    q, qd, qdd = np.array([0.28, 0.1, 0.2, -0.003]), rng.normal(size=4), rng.normal(size=4)
    tau, F_t, F_g = 1.5, -3.0, 60.0
    H, V = (m.full().ravel() if m.shape[1] == 1 else m.full()
            for m in terms(q, qd, TABLE4.vector()))
    res = residual(q, qd, qdd, tau, F_t, F_g, TABLE4.vector()).full().ravel()
    assert np.allclose(res, H @ qdd + V - np.array([0, tau, F_t, F_g]), rtol=1e-12, atol=1e-12)


def test_points_follow_eqs_24_25_and_the_centre_of_mass():
    points = functions.load("dm_points")
    q, qd = np.array([0.28, 0.3, 0.1, -0.002]), np.array([0.5, -2.0, 0.4, 0.1])
    body, body_v, com, _com_v = (o.full().ravel() for o in points(q, qd, TABLE4.vector()))
    l, g, x_ft, y_ft = q
    # Eqs. (24)–(25)
    assert np.allclose(body, [x_ft - l * np.sin(g), y_ft + l * np.cos(g)], atol=1e-15)
    leg = np.array([x_ft - l / 2 * np.sin(g), y_ft + l / 2 * np.cos(g)])
    assert np.allclose(com, (TABLE4.M * body + TABLE4.m_l * leg) / (TABLE4.M + TABLE4.m_l),
                       atol=1e-15)
    eps = 1e-7
    body2 = points(q + eps * qd, qd, TABLE4.vector())[0].full().ravel()
    assert np.allclose((body2 - body) / eps, body_v, atol=1e-5)


def test_tracking_torque_is_the_flight_pd_at_the_neutral_reference(dm_section):
    """The program's law τ_ff + k_p (γ_ref − γ) + k_d (γ̇_ref − γ̇), saturated at τ_max, is
    (5) at τ_ff = 0, γ_ref = γ_td, γ̇_ref = 0: symbolically (the verification table) and in
    the generated code, bit for bit, on and beyond the saturation."""
    rows = {c.item: c.status for c in dm_section.checks}
    assert rows["(5) flight PD"] == rows["(5) from the tracking law"] == "match"
    tracking, pd = functions.load("tracking_torque"), functions.load("flight_pd_torque")
    rng = np.random.default_rng(5)
    for _ in range(200):
        gamma, gamma_dot, gamma_td = rng.normal(0, 0.3), rng.normal(0, 5), rng.normal(0, 0.3)
        kp, kd, tau_max = rng.uniform(0, 300), rng.uniform(0, 5), rng.uniform(0.5, 6)
        neutral = float(tracking(gamma, gamma_dot, [0.0, gamma_td, 0.0], [kp, kd], tau_max))
        assert neutral == float(pd(gamma, gamma_dot, [gamma_td, kp, kd], tau_max))
        tau_ff, rate = rng.normal(0, 3), rng.normal(0, 5)
        law = tau_ff + kp * (gamma_td - gamma) + kd * (rate - gamma_dot)
        got = float(tracking(gamma, gamma_dot, [tau_ff, gamma_td, rate], [kp, kd], tau_max))
        assert got == pytest.approx(min(max(law, -tau_max), tau_max), rel=1e-14, abs=1e-13)
