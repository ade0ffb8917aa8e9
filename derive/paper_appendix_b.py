"""Appendix B of the paper as printed, typed in once, used ONLY for comparison with derive/xmp2.py.

Source: Vasilopoulos, Paraskevas, Papadopoulos, "Monopod hopping on compliant terrains",
RAS 102 (2018), Appendix B, transcribed from the printed equations. Items (B.4)–(B.12)
(B, c1, c2, δ1, θ, r, R, …) are not legible in our copy of the paper and are therefore
absent here; derive/xmp2.py derives them (open point 1 of docs/OPEN_POINTS.md).

Notation (all SI): M, k, b = the equivalent M', k', b'; L leg free length; g gravity;
xdot_des desired forward speed; dt_s = Δt_s^{j−1} the stance-time estimate; h_des desired
apex height; y_ft_lo = y_ft,lo^{j−1} foot height at the previous liftoff; y_apex =
y_apex,est^j the estimated apex height before touchdown.
"""
from __future__ import annotations

import sympy as sp


def appendix_b(*, M, k, b, L, g, xdot_des, dt_s, h_des, y_ft_lo, y_apex, a1, a2, A, B):
    """The legible Appendix B items, keyed by label, e.g. "(B.13) δ2".

    a1, a2, A, B are passed in (the derived ones) where a printed item is written in terms of
    them ((B.13)–(B.15)), so that each item is compared on its own.
    """
    s_lo = sp.sqrt(2 * g * (h_des - L - y_ft_lo))
    s_apex = sp.sqrt(2 * g * (y_apex - L))
    w_T = xdot_des * dt_s / L
    e = sp.exp(a1 * dt_s)
    eps2 = -g * L / s_lo  # (B.17)
    return {
        "(B.1) a1": -b / (2 * M),
        "(B.2) a2": sp.sqrt(4 * M * k - b**2) / (2 * M),
        "(B.3) A": k * L * (k - M * xdot_des**2 / L**2)
        / ((k - M * xdot_des**2 / L**2) ** 2 + (b * xdot_des / L) ** 2),
        "(B.13) δ2": a1 * e * sp.sin(a2 * dt_s) + a2 * e * sp.cos(a2 * dt_s),
        "(B.14) δ3": -(A * xdot_des / L) * sp.sin(w_T) - (B * xdot_des / L) * sp.cos(w_T),
        "(B.15) δ4": (A * xdot_des / L) * sp.cos(w_T) - (B * xdot_des / L) * sp.sin(w_T),
        "(B.16) ε1": s_lo + g * L / s_lo,
        "(B.17) ε2": eps2,
        "(B.18) ε3": eps2 * sp.cos(w_T),
        "(B.19) ε4": eps2 * sp.sin(w_T),
        "(B.20) ε5": -s_apex - g * L / s_apex,
        "(B.21) ε6": g * L * (2 * g * (y_apex - L)) ** sp.Rational(-1, 2),
    }


def touchdown_angle_printed(theta, r, R):
    """(42) read literally: γ_td = θ + acos(r / R)."""
    return theta + sp.acos(r / R)


def liftoff_estimates(*, L, g, xdot_des, dt_s, h_des, y_ft_lo, gamma_td):
    """(39), (40) as printed: y_lo,est^j = y_ft,lo^{j−1} + L cos(γ_td^j − ẋ_des Δt_s^{j−1} / L)
    and ẏ_lo,des^j = √(2 g (h_des − y_lo,est^j)), keyed by label."""
    y_lo = y_ft_lo + L * sp.cos(gamma_td - xdot_des * dt_s / L)
    return {"(39) y_lo,est": y_lo, "(40) ẏ_lo,des": sp.sqrt(2 * g * (h_des - y_lo))}
