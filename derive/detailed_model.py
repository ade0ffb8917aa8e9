"""Detailed Model (Section 4, Fig. 8), derived from its energies; compared with Appendix A.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m): leg length, leg angle from the vertical
(positive when the foot is ahead of the hip), foot position. Body (point mass M) at the hip,
Eqs. (24)–(25): x = x_ft − l sin γ, y = y_ft + l cos γ. The leg is a rod of mass m_l and
inertia I_l about its CoM, which sits at the middle of the leg, i.e. half-way between foot
and hip at the current length l. The leg spring k acts on L − l; Rayleigh dissipation
½ b_l l̇² + ½ b_h γ̇² (prismatic and hip damping). External inputs: hip torque τ on γ and the
ground forces F_t (horizontal) and F_g (vertical, positive up) at the foot.
Parameter vector `params` = [M, m_l, I_l, L, k, b_l, b_h, g] (SI units).
"""
from __future__ import annotations

import sympy as sp

from derive import flight, paper
from derive.lagrangian import Coordinates, euler_lagrange, generalized_forces, kinetic_energy_point
from derive.section import FunctionSpec, Section, compare, inside_integrators

PARAM_NAMES = ["M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g"]


def _simplify_zero(expr: sp.Expr) -> bool:
    return sp.simplify(sp.expand(expr)) == 0


def derive() -> Section:
    """Energies → Euler–Lagrange → H, V, T; compare with (A.1)–(A.3) entry by entry."""
    l = sp.Symbol("l", positive=True)
    gamma, x_ft, y_ft = sp.symbols("gamma x_ft y_ft", real=True)
    coords = Coordinates(
        sp.Matrix([l, gamma, x_ft, y_ft]),
        sp.Matrix(sp.symbols("l_dot gamma_dot x_ft_dot y_ft_dot", real=True)),
        sp.Matrix(sp.symbols("l_ddot gamma_ddot x_ft_ddot y_ft_ddot", real=True)),
    )
    l_dot, gamma_dot, x_ft_dot, y_ft_dot = coords.qdot
    M, m_l, I_l, L, k = sp.symbols("M m_l I_l L k", positive=True)
    b_l, b_h = sp.symbols("b_l b_h", nonnegative=True)
    g = sp.Symbol("g", positive=True)
    tau, F_t, F_g = sp.symbols("tau F_t F_g", real=True)
    params = sp.Matrix([M, m_l, I_l, L, k, b_l, b_h, g])

    s, c = sp.sin(gamma), sp.cos(gamma)
    body = sp.Matrix([x_ft - l * s, y_ft + l * c])  # Eqs. (24)–(25)
    leg_com = sp.Matrix([x_ft - l / 2 * s, y_ft + l / 2 * c])  # rod CoM at the middle of the leg
    body_vel, leg_vel = coords.velocity(body), coords.velocity(leg_com)

    kinetic = sp.expand(kinetic_energy_point(M, body_vel) + kinetic_energy_point(m_l, leg_vel)
                        + sp.Rational(1, 2) * I_l * gamma_dot**2)
    kinetic = sp.simplify(kinetic)
    gravity = M * g * body[1] + m_l * g * leg_com[1]  # zero at y = 0
    spring = sp.Rational(1, 2) * k * (L - l) ** 2
    dissipation = sp.Rational(1, 2) * b_l * l_dot**2 + sp.Rational(1, 2) * b_h * gamma_dot**2
    power = tau * gamma_dot + F_t * x_ft_dot + F_g * y_ft_dot  # τ on γ, ground forces at the foot

    H, V = euler_lagrange(kinetic, gravity + spring, dissipation, coords)
    T = generalized_forces(power, coords)  # Eq. (A.3)

    # Internal consistency: the kinetic energy is ½ q̇ᵀ H q̇ and H is symmetric.
    if not _simplify_zero(kinetic - (coords.qdot.T * H * coords.qdot)[0, 0] / 2) or H != H.T:
        raise ArithmeticError("DM: H is not the kinetic-energy metric")

    H_p, V_p, T_p = paper.appendix_a(l=l, gamma=gamma, l_dot=l_dot, gamma_dot=gamma_dot, M=M,
                                     m_l=m_l, I_l=I_l, L=L, k=k, b_l=b_l, b_h=b_h, g=g, tau=tau,
                                     F_t=F_t, F_g=F_g)
    checks = []
    for i in range(4):
        for j in range(4):
            checks.append(compare(f"(A.1) H[{i + 1},{j + 1}]", H_p[i, j], H[i, j],
                                  "M_a = M + m_l/4, M_b = M + m_l/2 (rod CoM mid-leg)"))
    for i in range(4):
        checks.append(compare(f"(A.2) V[{i + 1}]", V_p[i], V[i]))
    for i in range(4):
        checks.append(compare(f"(A.3) T[{i + 1}]", T_p[i], T[i],
                              "from the power τγ̇ + F_t ẋ_ft + F_g ẏ_ft"))

    total_mass = M + m_l
    com = (M * body + m_l * leg_com) / total_mass
    com = com.applyfunc(sp.simplify)
    com_vel = coords.velocity(com).applyfunc(sp.simplify)

    q, qdot, qddot = coords.q, coords.qdot, coords.qddot
    pn = {"params": PARAM_NAMES}
    functions = [
        FunctionSpec("dm_terms", [("q", q), ("qdot", qdot), ("params", params)],
                     [("H", H), ("V", V)],
                     "DM mass matrix H(q) and bias V(q, q̇) of H q̈ + V = T, Eqs. (26), "
                     "(A.1)–(A.2)", pn),
        FunctionSpec("dm_residual",
                     [("q", q), ("qdot", qdot), ("qddot", qddot), ("tau", tau), ("F_t", F_t),
                      ("F_g", F_g), ("params", params)],
                     [("res", H * qddot + V - T)],
                     "DM implicit residual H q̈ + V − T, T = [0, τ, F_t, F_g], Eqs. (26), "
                     "(A.3)", pn),
        FunctionSpec("dm_energy", [("q", q), ("qdot", qdot), ("params", params)],
                     [("kinetic", kinetic), ("potential", sp.expand(gravity + spring))],
                     "DM kinetic energy and potential energy (gravity, zero at y = 0, plus leg "
                     "spring), J", pn),
        FunctionSpec("dm_points", [("q", q), ("qdot", qdot), ("params", params)],
                     [("body_pos", body), ("body_vel", body_vel.applyfunc(sp.simplify)),
                      ("com_pos", com), ("com_vel", com_vel)],
                     "DM body (hip) position/velocity, Eqs. (24)–(25), and system CoM "
                     "position/velocity, m, m/s", pn),
    ]
    inside_integrators(functions)
    pd, tracking = flight.pd_torque_spec(), flight.tracking_torque_spec()
    functions += [pd, flight.prediction_spec(functions[0], pd, functions[3], PARAM_NAMES),
                  tracking]
    checks += flight.checks(pd, tracking)
    formulas = [
        ("Body position, Eqs. (24)–(25)", sp.Eq(sp.Symbol("p_body"), body, evaluate=False)),
        ("Leg CoM (mid-leg)", sp.Eq(sp.Symbol("p_leg"), leg_com, evaluate=False)),
        ("Kinetic energy", sp.Eq(sp.Symbol("T_kin"), kinetic, evaluate=False)),
        ("Potential energy", sp.Eq(sp.Symbol("U"), gravity + spring, evaluate=False)),
        ("Rayleigh dissipation", sp.Eq(sp.Symbol("D"), dissipation, evaluate=False)),
        ("H(q), Eq. (A.1)", sp.Eq(sp.Symbol("H"), H, evaluate=False)),
        ("V(q, q̇), Eq. (A.2)", sp.Eq(sp.Symbol("V"), V, evaluate=False)),
        ("T, Eq. (A.3)", sp.Eq(sp.Symbol("T"), T, evaluate=False)),
    ]
    notes = [
        "The leg rod's CoM at the middle of the current leg length l (half-way between foot and "
        "hip) gives exactly the paper's M_a = M + m_l/4 and M_b = M + m_l/2, entry by entry. "
        "Other readings of 'CoM at the middle of the leg' do not: a CoM at a fixed distance d "
        "from the foot would give H[1,1] = M and H[2,2] = M l² + m_l d² + I_l, one at a fixed "
        "distance from the hip H[1,1] = M + m_l. Appendix A therefore implies a leg mass that "
        "is distributed over the current length (it stretches with l); we adopt it.",
        "I_l is the inertia about the rod's CoM; the hip damping b_h acts on γ̇ because the body "
        "does not rotate.",
    ]
    return Section("Detailed Model (Section 4, Appendix A)", formulas, checks, functions, notes)
