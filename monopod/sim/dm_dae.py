"""The Detailed Model's DAE structures (Eq. (26)), built once per numerical setting and thread.

q = [l, γ, x_ft, y_ft]; x = [q, q̇] (differential), z = q̈ (algebraic) and, in stick, F_t:
0 = dm_residual(q, q̇, q̈, τ, F_t, F_g) = H q̈ + V − T. In contact F_g =
viscoplastic_force(y_g, ẏ_g, y_e, λ) with y_g = −y_ft (Eqs. (16), (18)); in slip
F_t = −μ_c F_g sgn(ẋ_ft) (23) with the sign fixed by the mode; in stick the constraint
ẍ_ft = 0 (23). Quadratures carry the energy books (results.BOOKS). The hip torque τ is the
generated `tracking_torque` of the program's pieces (dm_torque), which depend on the time t
(s): the DAE is timed (events.ScaledDAE's `time`).

SimOptions.solver 'idas' integrates this DAE as it stands (BDF); 'cvodes' the same system
as the explicit ODE q̈ = H⁻¹(T − V) (in stick: F_t from ẍ_ft = 0), eliminated by Cholesky
solves inside the expression graph, with Adams–Moulton and functional iteration. Both
integrate SX graphs inlining the serialized generated Functions (the SX virtual machine
evaluates them faster than MX graphs calling the compiled library: 1.3-2× the run time,
measured by benchmarks/sim_vs_scipy before that variant was removed); the guards and
signals evaluated outside the integrators are compiled C (functions.compiled).
"""
from __future__ import annotations

from enum import IntEnum

import casadi as ca

from monopod.controllers.profiles import horner
from monopod.functions import compiled, load, load_serialized
from monopod.sim import events as ev
from monopod.sim.hybrid import Guard, guard_names
from monopod.sim.options import SimOptions


def generated(name: str) -> ca.Function:
    """A generated Function, compiled (casadi.external) when a compiler works."""
    return load(name)


def generated_sx(name: str) -> ca.Function:
    """The serialized generated Function (an SXFunction): called on SX symbols, it inlines
    into the integrators' expression graphs, which the SX virtual machine evaluates several
    times faster than MX graphs calling external code."""
    return load_serialized(name)


class Coordinate(IntEnum):
    """Positions in q = [l, γ, x_ft, y_ft] (m, rad, m, m), and in q̇ and q̈."""

    L = 0
    GAMMA = 1
    X_FT = 2
    Y_FT = 3


class StateIndex(IntEnum):
    """Positions in the differential state x = [q, q̇] (m, rad, m, m; m/s, rad/s, m/s, m/s)."""

    L = 0
    GAMMA = 1
    X_FT = 2
    Y_FT = 3
    L_DOT = 4
    GAMMA_DOT = 5
    X_FT_DOT = 6
    Y_FT_DOT = 7


POSITIONS = slice(0, len(Coordinate))                   # q in x
RATES = slice(len(Coordinate), len(StateIndex))         # q̇ in x


# The torque law's parameters (dm_torque.TorqueSchedule.torque_args): the constant torque
# τ_c (Nm), the gains k_p (Nm/rad), k_d (Nms/rad); the feed-forward piece's start t_ff (s)
# and coefficients ff_k (Nm/s^k); the leg-angle reference piece's start t_ref (s) and
# coefficients ref_k (rad/s^k)
TORQUE_PARAMS = ("tau_c", "kp", "kd", "t_ff", "ff_0", "ff_1", "ff_2", "ff_3",
                 "t_ref", "ref_0", "ref_1", "ref_2", "ref_3")
# Parameter vector of the DM integrators (after the duration T prepended by events.py).
PARAM_NAMES = ("M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g", *TORQUE_PARAMS, "tau_max",
               "k_g", "b_g", "n", "lam", "y_e",
               "s", "mu_c", "mu_s", "v_stick", "x_a", "x_b", "y_fall", "F_end")
PARAM = {n: k for k, n in enumerate(PARAM_NAMES)}

# The DM's guards, in output order (after SIGNALS). Every one is written so that its event
# is a fall through 0; `reset` names the DetailedModel method applied at the event.
DM_GUARDS = (
    Guard("g_td", "y_ft + y_e falls through 0: the foot reaches the crater surface under it",
          "touchdown", "flight → contact (slip or stick): a touchdown", priority=3),
    Guard("g_apex", "the body's vertical speed ẏ_b falls through 0", "reach_apex",
          "the apex logged; a pending liftoff confirmed", passive=True, crossing_only=True),
    Guard("g_edge", "x_ft leaves the crater region [x_a, x_b] (flight)", "cross_crater_edge",
          "the crater region, or the hole, under the foot", passive=True, crossing_only=True),
    Guard("g_clear", "−y_ft falls through 0: the foot rises above y = 0 out of a hole",
          "clear_hole", "the crater region under the foot", passive=True, crossing_only=True),
    Guard("g_sep", "y_g − y_e falls through 0: the foot leaves the crater surface (F_g = 0)",
          "foot_off", "contact → flight: a liftoff or a rebound", priority=0),
    Guard("g_fend", "F_g falls to SimOptions.contact_end_force", "foot_off",
          "contact → flight: a liftoff or a rebound", priority=1),
    Guard("g_tens", "λ k_g + b_g ẏ_g falls through 0 with the foot below the surface",
          "tensile_release", "UnmodelledPhysicsError (the ground would pull)", priority=2),
    Guard("g_maxc", "ẏ_g falls through 0: maximum compression", "max_compression",
          "λ_r by (20), y_e by (22): compression → restitution", priority=4),
    Guard("g_recomp", "−ẏ_g falls through 0 with the force on: recompression",
          "recompression", "instance i+1 (Table 1, step 6): restitution → compression",
          priority=5),
    # armed only once |ẋ_ft| exceeded v_stick (see dm_contact.Contact)
    Guard("g_stick", "s ẋ_ft − v_stick falls through 0: the slip slows to v_stick",
          "slip_to_stick", "slip → stick by a plastic tangential impulse",
          crossing_only=True, priority=6),
    Guard("g_rev", "s ẋ_ft + v_stick falls through 0: the slip reverses", "slip_to_stick",
          "slip → stick by a plastic tangential impulse", priority=7),
    Guard("g_cone_p", "μ_s F_g − F_t falls through 0", "slip_backward",
          "stick → slip with s = −1", priority=8),
    Guard("g_cone_m", "μ_s F_g + F_t falls through 0", "slip_forward",
          "stick → slip with s = +1", priority=9),
    Guard("g_low", "−ẏ_b falls through 0: the body's lowest point", "lowest_body",
          "the lowest body height logged", passive=True, crossing_only=True),
    Guard("g_fall", "y_b − y_fall falls through 0: the body fell", "fall",
          "the run stops ('fell')", priority=10),
)
GUARDS = guard_names(DM_GUARDS)

# Outputs of every DM structure (same layout for all three), guards last.
SIGNALS = ("tau", "F_g", "F_t", "x_b", "y_b", "xd_b", "yd_b", "yd_com", "y_com", "KE",
           "PE")
OUTPUTS = SIGNALS + GUARDS
OUT = {n: k for k, n in enumerate(OUTPUTS)}
# the parameters a flight may change at a passive event (the guard levels of a crater edge)
FLIGHT_GUARD_PARAMS = {PARAM["y_e"], PARAM["x_a"], PARAM["x_b"]}


class DMStructures:
    """The three DAE structures of the DM — free (flight), slip, stick — each a ScaledDAE
    (with its consistent z(x, p)). Built once per (rtol, atol, n_grid, max steps, solver)."""

    def __init__(self, rtol: float, atol: float, n_grid: int, max_num_steps: int,
                 solver: str):
        Sym, gen = ca.SX, generated_sx
        res_fn, vp_fn = gen("dm_residual"), gen("viscoplastic_force")
        energy_fn, points_fn = gen("dm_energy"), gen("dm_points")
        x = Sym.sym("x", len(StateIndex))
        p = Sym.sym("p", len(PARAM_NAMES))
        t = Sym.sym("t")
        P = {n: p[k] for n, k in PARAM.items()}
        q, qd = x[POSITIONS], x[RATES]
        par = p[:8]
        gam = q[Coordinate.GAMMA]
        ld, gd = qd[Coordinate.L], qd[Coordinate.GAMMA]
        xd_ft, yd_ft = qd[Coordinate.X_FT], qd[Coordinate.Y_FT]
        y_g, yd_g = -q[Coordinate.Y_FT], -qd[Coordinate.Y_FT]
        tau = program_torque(gen("tracking_torque"), P, t, gam, gd)
        terr = ca.vertcat(P["k_g"], P["b_g"], P["n"])
        F_contact = vp_fn(y_g, yd_g, P["y_e"], P["lam"], terr)       # Eq. (18)
        body_pos, body_vel, com_pos, com_vel = points_fn(q, qd, par)
        KE, PE = energy_fn(q, qd, par)
        H, V = gen("dm_terms")(q, qd, par)                           # (A.1)-(A.2)
        self.structures: dict[str, ev.ScaledDAE] = {}
        for kind in ("free", "slip", "stick"):
            qdd = Sym.sym("qddot", len(Coordinate))
            # z_explicit: the same z solved for, H q̈ = T − V, for the 'cvodes' ODE form
            if kind == "free":
                z, F_g, F_t = qdd, Sym(0), Sym(0)
                alg = res_fn(q, qd, qdd, tau, F_t, F_g, par)
                z_explicit = spd_solve(H, ca.vertcat(0, tau, 0, 0) - V)
            elif kind == "slip":
                z, F_g = qdd, F_contact
                F_t = -P["s"] * P["mu_c"] * F_g  # Eq. (23), slip
                alg = res_fn(q, qd, qdd, tau, F_t, F_g, par)
                z_explicit = spd_solve(H, ca.vertcat(0, tau, F_t, F_g) - V)
            else:
                F_t = Sym.sym("F_t")
                z, F_g = ca.vertcat(qdd, F_t), F_contact
                alg = ca.vertcat(res_fn(q, qd, qdd, tau, F_t, F_g, par),
                                 qdd[Coordinate.X_FT])                   # (23) stick
                # ẍ_ft = 0: rows l, γ, y_ft of H q̈ = T − V for the other three, F_t from
                # row x_ft
                r = [Coordinate.L, Coordinate.GAMMA, Coordinate.Y_FT]
                q_r = spd_solve(H[r, r], ca.vertcat(0, tau, F_g) - V[r])
                z_explicit = ca.vertcat(q_r[0], q_r[1], 0, q_r[2],
                                        ca.mtimes(H[Coordinate.X_FT, r], q_r)
                                        + V[Coordinate.X_FT])
            ode = ca.vertcat(qd, qdd)
            quad = ca.vertcat(tau * gd, F_g * yd_ft, F_t * xd_ft, P["b_l"] * ld ** 2,
                              P["b_h"] * gd ** 2)
            s, v = P["s"], P["v_stick"]
            signals = {
                "tau": tau, "F_g": F_g, "F_t": F_t, "x_b": body_pos[0], "y_b": body_pos[1],
                "xd_b": body_vel[0], "yd_b": body_vel[1], "yd_com": com_vel[1],
                "y_com": com_pos[1], "KE": KE, "PE": PE}
            guards = {
                "g_td": q[Coordinate.Y_FT] + P["y_e"],          # foot above crater surface
                "g_apex": body_vel[1],
                "g_edge": ca.fmin(q[Coordinate.X_FT] - P["x_a"], P["x_b"] - q[Coordinate.X_FT]),
                "g_clear": -q[Coordinate.Y_FT],                 # foot rises above y = 0
                "g_sep": y_g - P["y_e"],                        # penetration beyond y_e
                "g_fend": F_g - P["F_end"],                     # optional end force
                "g_tens": P["lam"] * P["k_g"] + P["b_g"] * yd_g,
                "g_maxc": yd_g,
                "g_recomp": -yd_g,
                "g_stick": s * xd_ft - v,
                "g_rev": s * xd_ft + v,
                "g_cone_p": P["mu_s"] * F_g - F_t,
                "g_cone_m": P["mu_s"] * F_g + F_t,
                "g_low": -body_vel[1],
                "g_fall": body_pos[1] - P["y_fall"],
            }
            outs = {**signals, **{name: guards[name] for name in GUARDS}}
            rates = {name: outs[name] for name in GUARDS}
            self.structures[kind] = ev.ScaledDAE(f"dm_{kind}", x, z, p, ode, alg, quad,
                                                 outs, n_grid, rtol, atol, rates=rates,
                                                 extra_options={"max_num_steps": max_num_steps},
                                                 solver=solver, z_explicit=z_explicit,
                                                 compile_outputs=compiled,
                                                 grid_multiples=ev.GRID_MULTIPLES, time=t)
        # for the slip → stick impulse: H(q) (A.1) and the kinetic energy, at one point
        self.mass_matrix = ev.FastCall(ca.Function("dm_H", [x, p], [ca.densify(H)]), 1)
        self.kinetic_energy = ev.FastCall(ca.Function("dm_KE", [x, p], [KE]), 1)


def program_torque(law: ca.Function, P: dict, t, gamma, gamma_dot):
    """τ (Nm) at the time t (s) by the generated law (tracking_torque):
    τ_ff = τ_c + the feed-forward piece, γ_ref the reference piece and γ̇_ref its
    derivative, each of the time since its start; P names the parameter symbols."""
    s_ff, s_ref = t - P["t_ff"], t - P["t_ref"]
    ff = horner([P[f"ff_{k}"] for k in range(4)], s_ff)
    c = [P[f"ref_{k}"] for k in range(4)]
    ref, ref_dot = horner(c, s_ref), c[1] + s_ref * (2 * c[2] + s_ref * (3 * c[3]))
    return law(gamma, gamma_dot, ca.vertcat(P["tau_c"] + ff, ref, ref_dot),
               ca.vertcat(P["kp"], P["kd"]), P["tau_max"])


def spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A⁻¹ b for a small symmetric positive definite SX matrix (a mass matrix) by Cholesky:
    about half the operations of casadi.solve's symbolic QR, and so of its Jacobian."""
    n = A.shape[0]
    C = [[None] * n for _ in range(n)]
    for j in range(n):
        C[j][j] = ca.sqrt(A[j, j] - sum(C[j][k] ** 2 for k in range(j)))
        for i in range(j + 1, n):
            C[i][j] = (A[i, j] - sum(C[i][k] * C[j][k] for k in range(j))) / C[j][j]
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum(C[i][k] * y[k] for k in range(i))) / C[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(C[k][i] * x[k] for k in range(i + 1, n))) / C[i][i]
    return ca.vertcat(*x)


def dm_structures(opt: SimOptions) -> DMStructures:
    """The DM's structures for these options, built at the calling thread's first use and
    kept for it (events.cached_structures)."""
    key = ("dm", opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver)
    return ev.cached_structures(key, lambda: DMStructures(*key[1:]))
