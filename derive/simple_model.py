"""Simple Model (Section 2): stance with the foot a revolute joint, massless leg; ballistic flight.

Notation: body (mass m_b) at (x, y), state = [x, y, ẋ, ẏ] (m, m/s); in stance the foot is
pinned at (x_ft, 0) on rigid ground, so the leg length is l = √((x − x_ft)² + y²) and the leg
angle from the vertical γ = atan2(x_ft − x, y) (positive when the foot is ahead of the hip,
as x = x_ft − l sin γ). The massless leg carries the spring k on L − l and the damper b on
l̇. The hip torque τ (Nm) acts on γ. Parameter vector `params` = [m_b, L, k, b, g].
"""
from __future__ import annotations

import sympy as sp

from derive import paper
from derive.lagrangian import Coordinates, euler_lagrange, generalized_forces, kinetic_energy_point
from derive.section import FunctionSpec, Section, compare, inside_integrators

PARAM_NAMES = ["m_b", "L", "k", "b", "g"]


def derive() -> Section:
    """Derive (1)–(4) from a Lagrangian and compare with the printed equations."""
    x = sp.Symbol("x", real=True)
    y = sp.Symbol("y", positive=True)  # the hip is above the pinned foot in stance
    coords = Coordinates(sp.Matrix([x, y]), sp.Matrix(sp.symbols("x_dot y_dot", real=True)),
                         sp.Matrix(sp.symbols("x_ddot y_ddot", real=True)))
    x_dot, y_dot = coords.qdot
    x_ft = sp.Symbol("x_ft", real=True)
    m_b, L, k, g = sp.symbols("m_b L k g", positive=True)
    b = sp.Symbol("b", nonnegative=True)
    tau = sp.Symbol("tau", real=True)
    params = sp.Matrix([m_b, L, k, b, g])
    state = sp.Matrix([x, y, x_dot, y_dot])

    leg_length = sp.sqrt((x - x_ft) ** 2 + y**2)
    leg_angle = sp.atan2(x_ft - x, y)
    leg_rate = coords.time_derivative(leg_length)
    kinetic = kinetic_energy_point(m_b, coords.qdot)
    gravity = m_b * g * y

    # Stance: spring and damper in the massless leg, torque τ on γ.
    H, V = euler_lagrange(kinetic, gravity + sp.Rational(1, 2) * k * (L - leg_length) ** 2,
                          sp.Rational(1, 2) * b * leg_rate**2, coords)
    Q = generalized_forces(tau * coords.time_derivative(leg_angle), coords)
    stance_acc = (H.LUsolve(Q - V)).applyfunc(sp.simplify)

    # Flight: the massless leg carries no force; only gravity acts on the body.
    H_f, V_f = euler_lagrange(kinetic, gravity, sp.S.Zero, coords)
    flight_acc = H_f.LUsolve(-V_f).applyfunc(sp.simplify)

    # Compare with (1)–(4): the printed l, γ, l̇ expressed in the state.
    l_s = sp.Symbol("l", positive=True)
    gamma_s = sp.Symbol("gamma", real=True)
    l_dot_s = sp.Symbol("l_dot", real=True)
    xdd_p, ydd_p = paper.sm_stance_accelerations(l=l_s, gamma=gamma_s, l_dot=l_dot_s, m_b=m_b, L=L,
                                                 k=k, b=b, g=g, tau=tau)
    in_state = {l_s: leg_length, gamma_s: leg_angle, l_dot_s: leg_rate}
    xf_p, yf_p = paper.sm_flight_accelerations(g=g)
    checks = [
        compare("(1) ẍ, stance", xdd_p.subs(in_state), stance_acc[0],
                "printed l, γ, l̇ written in the state: l = √((x−x_ft)²+y²), γ = atan2(x_ft−x, y)"),
        compare("(2) ÿ, stance", ydd_p.subs(in_state), stance_acc[1]),
        compare("(3) ẍ, flight", xf_p, flight_acc[0]),
        compare("(4) ÿ, flight", yf_p, flight_acc[1]),
    ]

    # The same accelerations in the leg's polar coordinates are compact; the emitted functions
    # evaluate them with l, γ, l̇ computed from the state (checked equal to the Cartesian result).
    gamma_dot_s = sp.Symbol("gamma_dot", real=True)
    polar = {x: x_ft - l_s * sp.sin(gamma_s), y: l_s * sp.cos(gamma_s),
             x_dot: -l_dot_s * sp.sin(gamma_s) - l_s * sp.cos(gamma_s) * gamma_dot_s,
             y_dot: l_dot_s * sp.cos(gamma_s) - l_s * sp.sin(gamma_s) * gamma_dot_s}
    stance_acc_polar = stance_acc.subs(polar).applyfunc(lambda e: sp.expand(sp.simplify(e)))
    stance_acc_emit = (stance_acc_polar
                       .subs({sp.sin(gamma_s): (x_ft - x) / l_s, sp.cos(gamma_s): y / l_s})
                       .subs(l_dot_s, ((x - x_ft) * x_dot + y * y_dot) / l_s)
                       .subs(l_s, leg_length))
    if (stance_acc_emit - stance_acc).applyfunc(sp.simplify) != sp.zeros(2, 1):
        raise ArithmeticError("SM: polar form of the stance accelerations differs from the "
                              "Cartesian one")

    pn = {"params": PARAM_NAMES}
    functions = [
        FunctionSpec("sm_stance",
                     [("state", state), ("x_ft", x_ft), ("tau", tau), ("params", params)],
                     [("state_dot", sp.Matrix([x_dot, y_dot, *stance_acc_emit]))],
                     "SM stance dynamics, foot pinned at (x_ft, 0), Eqs. (1)–(2); "
                     "state = [x, y, ẋ, ẏ]", pn),
        FunctionSpec("sm_flight", [("state", state), ("params", params)],
                     [("state_dot", sp.Matrix([x_dot, y_dot, *flight_acc]))],
                     "SM ballistic flight, Eqs. (3)–(4)", pn),
        FunctionSpec("sm_energy", [("state", state), ("x_ft", x_ft), ("params", params)],
                     [("kinetic", kinetic),
                      ("potential", gravity + sp.Rational(1, 2) * k * (L - leg_length) ** 2)],
                     "SM kinetic and potential energy (gravity, zero at y = 0, plus stance leg "
                     "spring), J", pn),
    ]
    inside_integrators(functions)
    formulas = [
        ("Leg length and angle in stance",
         sp.Eq(sp.Matrix([l_s, gamma_s]), sp.Matrix([leg_length, leg_angle]), evaluate=False)),
        ("Lagrangian, stance",
         sp.Eq(sp.Symbol("mathcal{L}"), kinetic - gravity - k * (L - l_s) ** 2 / 2,
               evaluate=False)),
        ("Rayleigh dissipation, stance", sp.Eq(sp.Symbol("D"), b * l_dot_s**2 / 2, evaluate=False)),
        ("Stance accelerations, Eqs. (1)–(2)",
         sp.Eq(sp.Matrix(coords.qddot), stance_acc, evaluate=False)),
        ("The same in the leg's polar coordinates",
         sp.Eq(sp.Matrix(coords.qddot), stance_acc_polar, evaluate=False)),
        ("Flight accelerations, Eqs. (3)–(4)",
         sp.Eq(sp.Matrix(coords.qddot), flight_acc, evaluate=False)),
    ]
    notes = [
        "The hip torque enters through its power τ γ̇ with γ = atan2(x_ft − x, y); its generalised "
        "forces (−τ cos γ / l, −τ sin γ / l) are the right-hand sides of (1)–(2).",
        "In flight the leg is massless, so its angle is kinematic (set by the controller); "
        "it has no dynamics here.",
    ]
    return Section("Simple Model (Section 2)", formulas, checks, functions, notes)
