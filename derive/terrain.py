"""Terrain (Section 3): the viscoplastic contact force (18) and the residual depth (22).

Notation: ground penetration y_g (m, positive into the ground, y_g = −y_ft in contact) and
its rate ẏ_g (m/s); residual (permanent) depth y_e (m); λ the stiffness multiplier of the
current branch (λ_c in compression, λ_r in restitution); terrain = [k_g, b_g, n]
(N/m^n, Ns/m^{n+1}, −). F_g (N) is the vertical ground force on the foot, positive up.
"""
from __future__ import annotations

import sympy as sp

from derive import paper
from derive.section import FunctionSpec, Section, compare, inside_integrators

TERRAIN_NAMES = ["k_g", "b_g", "n"]


def derive() -> Section:
    """(22) from the force continuity (21) of (18); the force function of (18)."""
    y_g, ydot_g = sp.symbols("y_g ydot_g", real=True)
    y_e, lam = sp.symbols("y_e lambda", real=True)
    k_g, b_g = sp.symbols("k_g b_g", positive=True)
    n = sp.Symbol("n", positive=True)
    y_cmax, lambda_c, lambda_r = sp.symbols("y_cmax lambda_c lambda_r", positive=True)
    y_e_prev = sp.Symbol("y_e_prev", nonnegative=True)

    # Eq. (21): at maximum compression (y_g = y_c,max, ẏ_g = 0) the compression force of
    # (18) equals the restitution force. Write the unknown as u = y_c,max − y_e^i > 0.
    u = sp.Symbol("u", positive=True)
    depth_prev = sp.Symbol("d", positive=True)  # y_c,max − y_e^{i−1} > 0
    F_c, F_r = paper.viscoplastic_forces(y_g=y_cmax, ydot_g=0, y_e_prev=y_cmax - depth_prev,
                                         y_e=y_cmax - u, lambda_c=lambda_c, lambda_r=lambda_r,
                                         k_g=k_g, b_g=b_g, n=n)
    continuity = sp.Eq(F_c, F_r, evaluate=False)  # Eq. (21)
    roots = sp.solve(continuity, u)
    if len(roots) != 1:
        raise ArithmeticError(f"(21) should have one positive root, got {roots}")
    root = sp.powdenest(sp.expand_power_base(roots[0]))  # d (λ_c/λ_r)^{1/n}, all factors positive
    y_e_derived = sp.expand(y_cmax - root.subs(depth_prev, y_cmax - y_e_prev))
    y_e_derived = sp.collect(y_e_derived, [y_cmax, y_e_prev])

    # Eq. (18) as one function of the current branch: F = (λ k_g + b_g ẏ_g) max(y_g − y_e, 0)^n.
    penetration = y_g - y_e
    force = sp.Piecewise(((lam * k_g + b_g * ydot_g) * penetration**n, penetration > 0), (0, True))
    F_c_p, F_r_p = paper.viscoplastic_forces(y_g=y_g, ydot_g=ydot_g, y_e_prev=y_e, y_e=y_e,
                                             lambda_c=lam, lambda_r=lam, k_g=k_g, b_g=b_g, n=n)
    in_contact = force.args[0][0]

    checks = [
        compare("(22) y_e^i",
                paper.residual_depth(y_cmax=y_cmax, y_e_prev=y_e_prev, lambda_c=lambda_c,
                                     lambda_r=lambda_r, n=n), y_e_derived,
                "solved from (21): F_c = F_r at ẏ_g = 0, y_g = y_c,max"),
        compare("(18) F_c (y_g > y_e)", F_c_p, in_contact, "λ = λ_c, y_e = y_e^{i−1}"),
        compare("(18) F_r (y_g > y_e)", F_r_p, in_contact, "λ = λ_r, y_e = y_e^i"),
    ]
    terrain = sp.Matrix([k_g, b_g, n])
    functions = [
        FunctionSpec("viscoplastic_force",
                     [("y_g", y_g), ("ydot_g", ydot_g), ("y_e", y_e), ("lam", lam),
                      ("terrain", terrain)],
                     [("F_g", force)],
                     "Viscoplastic ground force (λ k_g + b_g ẏ_g) max(y_g − y_e, 0)^n, N, "
                     "Eqs. (16), (18)",
                     {"terrain": TERRAIN_NAMES}),
        FunctionSpec("residual_depth",
                     [("y_cmax", y_cmax), ("y_e_prev", y_e_prev), ("lambda_c", lambda_c),
                      ("lambda_r", lambda_r), ("n", n)],
                     [("y_e", y_e_derived)],
                     "Residual depth y_e^i after maximum compression y_c,max^i, m, Eq. (22)"),
    ]
    inside_integrators(functions)
    formulas = [
        ("Force continuity at maximum compression, Eq. (21)", continuity),
        ("Residual depth, Eq. (22)", sp.Eq(sp.Symbol("y_e^i"), y_e_derived, evaluate=False)),
        ("Viscoplastic force, Eq. (18)", sp.Eq(sp.Symbol("F_g"), force, evaluate=False)),
    ]
    notes = ["(22) follows from (21) because both sides of λ_c (y_c,max − y_e^{i−1})^n = "
             "λ_r (y_c,max − y_e^i)^n are positive, so the n-th root is unique."]
    return Section("Terrain: viscoplastic impact model (Section 3)", formulas, checks, functions,
                   notes)
