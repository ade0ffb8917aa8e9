"""The paper's printed formulas, typed in once, used ONLY for comparison with the derivations.

Source: Vasilopoulos, Paraskevas, Papadopoulos, "Monopod hopping on compliant terrains",
RAS 102 (2018); transcribed from its printed equations. Nothing in generated/ is
built from this module: every model is derived (detailed_model, simple_model, terrain) and
then compared with these expressions entry by entry.
"""
from __future__ import annotations

import sympy as sp


def appendix_a(*, l, gamma, l_dot, gamma_dot, M, m_l, I_l, L, k, b_l, b_h, g, tau, F_t, F_g):
    """(A.1)–(A.3): H(q), V(q, q̇), T of the Detailed Model, q = [l, γ, x_ft, y_ft]."""
    M_a = M + m_l / 4
    M_b = M + m_l / 2
    s, c = sp.sin(gamma), sp.cos(gamma)
    H = sp.Matrix([  # (A.1)
        [M_a, 0, -M_b * s, M_b * c],
        [0, M_a * l**2 + I_l, -M_b * l * c, -M_b * l * s],
        [-M_b * s, -M_b * l * c, M + m_l, 0],
        [M_b * c, -M_b * l * s, 0, M + m_l],
    ])
    V = sp.Matrix([  # (A.2)
        b_l * l_dot - k * (L - l) + M_b * g * c - M_a * l * gamma_dot**2,
        b_h * gamma_dot - M_b * g * l * s + 2 * M_a * l * l_dot * gamma_dot,
        M_b * l * gamma_dot**2 * s - 2 * M_b * l_dot * gamma_dot * c,
        (M + m_l) * g - M_b * l * gamma_dot**2 * c - 2 * M_b * l_dot * gamma_dot * s,
    ])
    T = sp.Matrix([0, tau, F_t, F_g])  # (A.3)
    return H, V, T


def flight_pd(*, gamma, gamma_dot, gamma_td, kp, kd):
    """(5): the flight PD's hip torque τ = k_p (γ_td − γ) − k_d γ̇."""
    return kp * (gamma_td - gamma) - kd * gamma_dot


def sm_stance_accelerations(*, l, gamma, l_dot, m_b, L, k, b, g, tau):
    """(1)–(2) solved for (ẍ, ÿ): the SM stance with the foot as a revolute joint."""
    s, c = sp.sin(gamma), sp.cos(gamma)
    xddot = (-tau / l * c - k * (L - l) * s + b * l_dot * s) / m_b  # Eq. (1)
    yddot = (-tau / l * s - m_b * g + k * (L - l) * c - b * l_dot * c) / m_b  # Eq. (2)
    return xddot, yddot


def sm_flight_accelerations(*, g):
    """(3)–(4): ballistic flight, ẍ = 0, ÿ = −g."""
    return sp.S.Zero, -g


def viscoplastic_forces(*, y_g, ydot_g, y_e_prev, y_e, lambda_c, lambda_r, k_g, b_g, n):
    """(18): compression force F_c (ẏ_g ≥ 0) and restitution force F_r (ẏ_g < 0)."""
    F_c = (lambda_c * k_g + b_g * ydot_g) * (y_g - y_e_prev) ** n
    F_r = (lambda_r * k_g + b_g * ydot_g) * (y_g - y_e) ** n
    return F_c, F_r


def residual_depth(*, y_cmax, y_e_prev, lambda_c, lambda_r, n):
    """(22): y_e^i = y_c,max^i (1 − (λ_c/λ_r)^{1/n}) + y_e^{i−1} (λ_c/λ_r)^{1/n}."""
    ratio = (lambda_c / lambda_r) ** (1 / n)
    return y_cmax * (1 - ratio) + y_e_prev * ratio
