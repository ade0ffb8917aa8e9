"""Hybrid simulation of the monopod on generated CasADi functions and SUNDIALS (issue 3).

Public entry points (all SI units)
----------------------------------
simulate(robot, terrain, controller, initial, duration, targets, options=None) -> SimResult
    robot: params.DetailedModelParams (the DM path) or params.SimpleModelParams (the SM
    path); terrain: params.Terrain, terrain.TerrainSchedule or a list of (t_start, Terrain);
    controller: controllers.base.Controller; initial: DMState (DM) or SMState (SM), e.g.
    from `flight_state(robot, h0, xdot0)`; duration (s); targets: controllers.base.Targets,
    a list of (t_start, Targets) or a callable t -> Targets (evaluated at each foot-off and
    for the first program at t = 0); options: SimOptions.
    Returns results.SimResult; raises results.SimulationError (carrying the partial
    result) when the integrator fails or a contact chatters, ValueError on bad input.
flight_state(robot, body_height, forward_speed, gamma=0.0, vertical_speed=0.0)
    A flight state with the leg at free length L and the body at (0, body_height).
simulate_drop(mass, height, terrain, duration, options=None, velocity=0.0,
              max_liftoffs=1, g=9.81, upper=None) -> DropResult
    A point mass (Fig. 4) or, with upper=UpperBody(mass, k, b, L), the two-body system of
    Fig. 5 dropped vertically onto compliant ground (Figs. 4, 6, 7).

SimResult (monopod.results): t, q, qdot, qddot (N, 4), body_pos, body_vel (N, 2), tau,
F_g, F_t (N,), mode (codes of results.MODES), energy (N, 5) cumulative books
(results.BOOKS), mechanical_energy, events (Event: t, kind, q, qdot, info), gaits
(GaitSummary per completed gait), status ('complete', 'fell at …', 'error: …'), stats;
save/load .npz, to_csv. The controller sees StanceMeasurement (controllers/base.py) at
every foot-off, filled exactly as documented there.

Implementation: the DM integrators are built once per (rtol, atol, n_grid, max_num_steps,
solver, functions) and cached for the session; by default (SimOptions.functions =
'serialized') their expressions inline the serialized generated SX Functions
(monopod.functions.load_serialized); functions='compiled' builds them as MX graphs calling
the compiled library (casadi.external, monopod.functions.load; benchmarks/sim_vs_scipy
times both). The other paths and all numeric helpers use monopod.functions.load.

The Detailed Model as an implicit DAE (Eq. (26)), q = [l, γ, x_ft, y_ft]:
    x = [q, q̇] (differential), z = q̈ (algebraic), 0 = dm_residual(q, q̇, q̈, τ, F_t, F_g)
    = H q̈ + V − T. In contact F_g = viscoplastic_force(y_g, ẏ_g, y_e, λ) with y_g = −y_ft
    (Eqs. (16), (18)); in slip F_t = −μ_c F_g sgn(ẋ_ft) (23) with the sign fixed by the
    mode; in stick F_t is an extra algebraic unknown with the constraint ẍ_ft = 0 (23).
    Quadratures carry the energy books (results.BOOKS).
    SimOptions.solver = 'idas' (the default, issue 3 item 2) integrates this DAE as it
    stands on IDAS (BDF, q̈ and in stick F_t algebraic unknowns). 'cvodes' is an option:
    the same system as the explicit ODE q̈ = H⁻¹(T − V) (in stick: F_t from ẍ_ft = 0),
    eliminated by Cholesky solves inside the expression graph, on CVODES with
    Adams–Moulton and functional iteration (the phases are non-stiff); the two agree to
    1e-7 s in event times at rtol 1e-9 (tests), and benchmarks/sim_vs_scipy times both.

Modes and their events (all located to SimOptions.event_tol, default 1e-9 s, by
monopod.sim.events):
    flight            touchdown (y_ft reaches the crater surface −y_e of the point under
                      the foot), apex (body ẏ = 0), crossing a crater's edge, the foot
                      rising above y = 0 out of a crater's hole (terrain.py);
    compression_*     maximum compression (ẏ_g = 0: λ_r by (20), y_e by (22)), end of
                      contact;
    restitution_*     recompression (ẏ_g back to 0 with the force on: instance i+1 with
                      λ_c = λ_r^i, Table 1 step 6), end of contact (the foot leaves the
                      crater surface: F_g = 0);
    *_slip            slip→stick when |ẋ_ft| falls below SimOptions.stick_speed (a plastic
                      tangential impulse then zeroes ẋ_ft; its energy goes to the
                      ground_tangential book);
    *_stick           stick→slip when |F_t| reaches μ_s F_g.
    All modes: controller time events (end of slip compensation), terrain changes, end.
At every foot-off the controller's `on_foot_off` is called. A foot-off with the system CoM
moving up is a liftoff (the stance ends, Section 3); with the CoM moving down it is a
rebound inside the stance, and the foot lands back in its own crater (terrain memory).
Torque: the PD law (5) towards γ_td after an accepted foot-off; after touchdown the
program's slip_torque for slip_duration, then stance_torque; saturated at robot.tau_max.
A foot-off the controller rejects keeps the stance program (constant torque) in the short
flight that follows. Open loop: with controllers.pd.OpenLoopController(t_knots, values) the
torque is its piecewise-constant τ(t) in every mode (saturated at τ_max), and every knot is
a time event.

The Simple Model path (rigid ground, Section 2): body state [x, y, ẋ, ẏ]; stance with the
foot a revolute joint at x_ft (sm_stance, Eqs. (1)-(2)), ballistic flight (sm_flight,
(3)-(4)). Modelling choice for the massless leg in flight (open point 4): the PD (5) acts on
zero inertia, so the leg angle follows its target instantly: γ = γ_td and l = L in flight;
touchdown when the foot reaches the ground, y = L cos γ_td; liftoff when the leg is back at
its free length, l = L. The SM uses τ = stance program in stance and does no actuator work in
flight (massless leg).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from monopod.sim import events as ev
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.pd import OpenLoopController
from monopod.params import DetailedModelParams, SimpleModelParams, Terrain
from monopod.results import (BOOKS, MODE_CODE, Event, GaitSummary, SimResult, net_work,
                             SimulationError)
from monopod.terrain import ImpactInstance, TerrainMemory, TerrainPoint, TerrainSchedule

_FAR = 1.0e9  # m, stands for "no crater edge on this side"
FUNCTION_SOURCES = ("serialized", "compiled")   # SimOptions.functions


# --- inputs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class SimOptions:
    """Numerical settings.

    rtol, atol: integrator tolerances; event_tol (s): event location accuracy; dt_flight,
    dt_contact (s): largest spacing of the output grid on which guards are checked (and
    samples recorded) in flight and in contact; n_grid: grid points of the shortest
    integrator chunk (the DM's longer chunks, up to events.GRID_MULTIPLES[-1] times as long,
    take grids of proportionally more points; it sizes them by _DMRun.chunk_length);
    stick_speed (m/s): slip→stick threshold of |ẋ_ft| (Section 5: 1e-4);
    contact_radius (m): a touchdown this close to a crater lands in it;
    max_events_per_stance: chattering bound (SimulationError beyond it);
    max_gaits: stop after this many liftoffs (None: run for the whole duration);
    max_num_steps: integrator step limit per output interval (beyond: SimulationError);
    fall_height_fraction: the DM run stops (status 'fell at …', event 'fall') when the body
    drops below this fraction of L (None: never);
    solver: 'idas' (default: the implicit DAE, BDF) or 'cvodes' (its explicit ODE form,
    Adams);
    contact_end_force (N, >= 0): 0 ends a DM contact where the paper's model does (the
    force reaches 0: the foot leaves the crater surface); > 0 also ends it when F_g falls
    to this force, the paper's Matlab criterion (5 N, EQUATIONS.md open point 6), for the
    robustness check (the foot then leaves from slightly below the crater surface);
    functions: what the DM integrators evaluate: 'serialized' (default: the serialized
    generated SX Functions inlined into SX expression graphs) or 'compiled' (MX graphs
    calling the compiled generated C through casadi.external, monopod.functions.load;
    where no compiler works, load falls back to the serialized Functions, called from MX);
    both give the same events to 1e-9 s at rtol 1e-10 (tests), benchmarks/sim_vs_scipy
    times both. Known limit: IDAS on the MX form stops with IDA_CONV_FAIL in the first
    flight step at atol 1e-12 (rtol 1e-9 or 1e-10) where the SX form runs; it does so with
    the serialized Functions called from MX too, so it is the MX graph, not the C code;
    count_steps: report the DM's integrator steps in SimResult.stats (reading them costs
    ~30 µs per integrator call, ~10 % of a hopping run; the benchmark times runs without).
    """

    rtol: float = 1e-6
    atol: float = 1e-9
    event_tol: float = 1e-9
    dt_flight: float = 1e-3
    dt_contact: float = 1e-4
    n_grid: int = 100
    stick_speed: float = 1e-4
    contact_radius: float = 5e-3
    max_events_per_stance: int = 1000
    max_gaits: int | None = None
    max_num_steps: int = 200_000
    fall_height_fraction: float | None = 0.5
    solver: str = "idas"
    functions: str = "serialized"
    contact_end_force: float = 0.0
    count_steps: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.contact_end_force, (int, float))
                and math.isfinite(self.contact_end_force) and self.contact_end_force >= 0):
            raise ValueError(f"SimOptions.contact_end_force = {self.contact_end_force!r} "
                             "must be in [0, inf) N")
        if self.functions not in FUNCTION_SOURCES:
            raise ValueError(f"SimOptions.functions = {self.functions!r} must be one of "
                             f"{FUNCTION_SOURCES}")
        if self.solver not in ev.SOLVERS:
            raise ValueError(f"SimOptions.solver = {self.solver!r} must be one of {ev.SOLVERS}")
        for name, lo, hi in (("rtol", 0.0, 1e-2), ("atol", 0.0, 1e-2),
                             ("event_tol", 0.0, 1e-3), ("dt_flight", 0.0, 1.0),
                             ("dt_contact", 0.0, 1.0), ("stick_speed", 0.0, 1.0),
                             ("contact_radius", 0.0, 1.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"SimOptions.{name} = {v!r} must be in ({lo}, {hi}]")
        if not (isinstance(self.n_grid, int) and 2 <= self.n_grid <= 10_000):
            raise ValueError(f"SimOptions.n_grid = {self.n_grid!r} must be an int in [2, 10000]")
        if not (isinstance(self.max_events_per_stance, int) and self.max_events_per_stance >= 1):
            raise ValueError("SimOptions.max_events_per_stance = "
                             f"{self.max_events_per_stance!r} must be an int >= 1")
        if not (isinstance(self.max_num_steps, int) and self.max_num_steps >= 1):
            raise ValueError(f"SimOptions.max_num_steps = {self.max_num_steps!r} must be >= 1")
        if self.max_gaits is not None and not (isinstance(self.max_gaits, int)
                                               and self.max_gaits >= 1):
            raise ValueError(f"SimOptions.max_gaits = {self.max_gaits!r} must be None or >= 1")


@dataclass(frozen=True)
class DMState:
    """Detailed Model state: q = [l, γ, x_ft, y_ft] (m, rad, m, m) and q̇."""

    q: tuple[float, float, float, float]
    qdot: tuple[float, float, float, float]


@dataclass(frozen=True)
class SMState:
    """Simple Model body state [x, y, ẋ, ẏ] (m, m/s) in flight; the massless leg is at
    its PD target γ_td of the controller's initial program."""

    state: tuple[float, float, float, float]


def flight_state(robot: DetailedModelParams | SimpleModelParams, body_height: float,
                 forward_speed: float, gamma: float = 0.0,
                 vertical_speed: float = 0.0) -> DMState | SMState:
    """A flight state: body at (0, body_height) moving at (forward_speed, vertical_speed)
    (m, m/s), leg at free length L and angle gamma (rad), no relative motion. For the
    Simple Model gamma is not used (its massless leg sits at the program's γ_td)."""
    for name, v in (("body_height", body_height), ("forward_speed", forward_speed),
                    ("gamma", gamma), ("vertical_speed", vertical_speed)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"{name} = {v!r} must be a finite number")
    if not abs(gamma) < math.pi / 2:
        raise ValueError(f"gamma = {gamma!r} must be in (-pi/2, pi/2) rad")
    if isinstance(robot, SimpleModelParams):
        return SMState((0.0, float(body_height), float(forward_speed), float(vertical_speed)))
    L = robot.L
    q = (L, float(gamma), L * math.sin(gamma), body_height - L * math.cos(gamma))  # (24)-(25)
    return DMState(q, (0.0, 0.0, float(forward_speed), float(vertical_speed)))


def _targets_fn(targets) -> Callable[[float], Targets]:
    if isinstance(targets, Targets):
        return lambda t: targets
    if callable(targets):
        return targets
    items = sorted((float(t), tg) for t, tg in targets)
    if not items or items[0][0] != 0.0 or not all(isinstance(tg, Targets) for _, tg in items):
        raise ValueError("targets must be a Targets, a callable t -> Targets or a list of "
                         "(t_start, Targets) starting at t = 0")

    def at(t: float) -> Targets:
        cur = items[0][1]
        for t0, tg in items:
            if t >= t0:
                cur = tg
        return cur
    return at


def _check_program(p: TorqueProgram) -> None:
    for name in ("gamma_td", "stance_torque", "slip_torque", "slip_duration", "kp", "kd"):
        v = getattr(p, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"TorqueProgram.{name} = {v!r} must be a finite number")
    if p.slip_duration < 0 or p.kp < 0 or p.kd < 0:
        raise ValueError(f"TorqueProgram slip_duration, kp, kd = {p.slip_duration}, {p.kp}, "
                         f"{p.kd} must be >= 0")


# --- the generated functions -------------------------------------------------------------

def _gen(name: str) -> ca.Function:
    """A generated Function, compiled (casadi.external) when a compiler works."""
    from monopod import functions
    return functions.load(name)


def _gen_sx(name: str) -> ca.Function:
    """The serialized generated Function (an SXFunction): called on SX symbols, it inlines
    into the integrators' expression graphs, which the SX virtual machine evaluates several
    times faster than MX graphs calling external code."""
    from monopod import functions
    return functions.load_serialized(name)


# Parameter vector of the DM integrators (after the duration T prepended by events.py).
_P_NAMES = ("M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g",
            "tau_c", "kp", "kd", "gamma_td", "tau_max",
            "k_g", "b_g", "n", "lam", "y_e",
            "s", "mu_c", "mu_s", "v_stick", "x_a", "x_b", "y_fall", "F_end")
_P = {n: k for k, n in enumerate(_P_NAMES)}

# Outputs of every DM structure (same layout for all three), guards last.
_DM_SIGNALS = ("tau", "F_g", "F_t", "x_b", "y_b", "xd_b", "yd_b", "yd_com", "y_com", "KE",
               "PE")
_DM_GUARDS = ("g_td", "g_apex", "g_edge", "g_clear", "g_sep", "g_fend", "g_tens", "g_maxc", "g_recomp",
              "g_stick", "g_rev", "g_cone_p", "g_cone_m", "g_low", "g_fall")
_DM_OUT = _DM_SIGNALS + _DM_GUARDS
_O = {n: k for k, n in enumerate(_DM_OUT)}
_GUARD_IDX = np.array([_O[g] for g in _DM_GUARDS])
# Events that change neither the structure nor the dynamics (the integrator goes on), and
# the parameters a flight may change at such an event (the guard levels of a crater edge).
_PASSIVE_GUARDS = ("g_apex", "g_low", "g_edge", "g_clear")
_FLIGHT_GUARD_P = {_P["y_e"], _P["x_a"], _P["x_b"]}


class _DMStructures:
    """The three DAE structures of the DM — free (flight), slip, stick — each a ScaledDAE
    (with its consistent z(x, p)). Built once per (rtol, atol, n_grid, max steps)."""

    def __init__(self, rtol: float, atol: float, n_grid: int, max_num_steps: int,
                 solver: str, functions: str = "serialized"):
        # 'serialized': SX graphs inlining the serialized Functions; 'compiled': MX graphs
        # calling the compiled externals (functions.load)
        Sym, gen = (ca.SX, _gen_sx) if functions == "serialized" else (ca.MX, _gen)
        # the guards and signals outside the integrators: compiled C on SX graphs (MX graphs
        # call the generated library, which their C code would need to link)
        from monopod.functions import compiled
        compile_outputs = compiled if Sym is ca.SX else None
        res_fn, vp_fn = gen("dm_residual"), gen("viscoplastic_force")
        energy_fn, points_fn = gen("dm_energy"), gen("dm_points")
        x = Sym.sym("x", 8)
        p = Sym.sym("p", len(_P_NAMES))
        P = {n: p[k] for n, k in _P.items()}
        q, qd = x[:4], x[4:]
        par = p[:8]
        l, gam = q[0], q[1]
        ld, gd, xd_ft, yd_ft = qd[0], qd[1], qd[2], qd[3]
        y_g, yd_g = -q[3], -qd[3]
        tau = ca.fmin(ca.fmax(P["tau_c"] + P["kp"] * (P["gamma_td"] - gam) - P["kd"] * gd,
                              -P["tau_max"]), P["tau_max"])
        terr = ca.vertcat(P["k_g"], P["b_g"], P["n"])
        F_contact = vp_fn(y_g, yd_g, P["y_e"], P["lam"], terr)       # Eq. (18)
        body_pos, body_vel, com_pos, com_vel = points_fn(q, qd, par)
        KE, PE = energy_fn(q, qd, par)
        H, V = gen("dm_terms")(q, qd, par)                           # (A.1)-(A.2)
        self.structures: dict[str, ev.ScaledDAE] = {}
        for kind in ("free", "slip", "stick"):
            qdd = Sym.sym("qddot", 4)
            # z_explicit: the same z solved for, H q̈ = T − V, for the 'cvodes' ODE form
            if kind == "free":
                z, F_g, F_t = qdd, Sym(0), Sym(0)
                alg = res_fn(q, qd, qdd, tau, F_t, F_g, par)
                z_explicit = _spd_solve(H, ca.vertcat(0, tau, 0, 0) - V)
            elif kind == "slip":
                z, F_g = qdd, F_contact
                F_t = -P["s"] * P["mu_c"] * F_g  # Eq. (23), slip
                alg = res_fn(q, qd, qdd, tau, F_t, F_g, par)
                z_explicit = _spd_solve(H, ca.vertcat(0, tau, F_t, F_g) - V)
            else:
                F_t = Sym.sym("F_t")
                z, F_g = ca.vertcat(qdd, F_t), F_contact
                alg = ca.vertcat(res_fn(q, qd, qdd, tau, F_t, F_g, par), qdd[2])  # (23) stick
                # ẍ_ft = 0: rows l, γ, y_ft of H q̈ = T − V for the other three, F_t from
                # row x_ft
                r = [0, 1, 3]
                q_r = _spd_solve(H[r, r], ca.vertcat(0, tau, F_g) - V[r])
                z_explicit = ca.vertcat(q_r[0], q_r[1], 0, q_r[2],
                                        ca.mtimes(H[2, r], q_r) + V[2])
            ode = ca.vertcat(qd, qdd)
            quad = ca.vertcat(tau * gd, F_g * yd_ft, F_t * xd_ft, P["b_l"] * ld ** 2,
                              P["b_h"] * gd ** 2)
            s, v = P["s"], P["v_stick"]
            outs = {
                "tau": tau, "F_g": F_g, "F_t": F_t, "x_b": body_pos[0], "y_b": body_pos[1],
                "xd_b": body_vel[0], "yd_b": body_vel[1], "yd_com": com_vel[1],
                "y_com": com_pos[1], "KE": KE, "PE": PE,
                "g_td": q[3] + P["y_e"],                       # foot above crater surface
                "g_apex": body_vel[1],
                "g_edge": ca.fmin(q[2] - P["x_a"], P["x_b"] - q[2]),
                "g_clear": -q[3],                               # foot rises above y = 0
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
            rates = {g: outs[g] for g in _DM_GUARDS}
            self.structures[kind] = ev.ScaledDAE(f"dm_{kind}", x, z, p, ode, alg, quad,
                                                 outs, n_grid, rtol, atol, rates=rates,
                                                 extra_options={"max_num_steps": max_num_steps},
                                                 solver=solver, z_explicit=z_explicit,
                                                 compile_outputs=compile_outputs,
                                                 grid_multiples=ev.GRID_MULTIPLES)
        # for the slip → stick impulse: H(q) (A.1) and the kinetic energy, at one point
        self.mass_matrix = ev.FastCall(ca.Function("dm_H", [x, p], [ca.densify(H)]), 1)
        self.kinetic_energy = ev.FastCall(ca.Function("dm_KE", [x, p], [KE]), 1)


def _spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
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


_CACHE: dict[tuple, _DMStructures] = {}


def _dm_structures(opt: SimOptions) -> _DMStructures:
    key = (opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver, opt.functions)
    if key not in _CACHE:
        _CACHE[key] = _DMStructures(*key)
    return _CACHE[key]


# --- the DM mode machine ------------------------------------------------------------------

@dataclass
class _Contact:
    """Hybrid state of one contact: the terrain point, its current impact instance, the
    phase ('compression' | 'restitution') and friction ('slip' | 'stick', slip sign s).
    The slip→stick guard s ẋ_ft − v_stick fires only on a fall from > 0, so a slip that
    starts below the threshold (after stick→slip) must first speed up; a reversal of the
    slip direction is caught by s ẋ_ft + v_stick."""

    point: TerrainPoint
    inst: ImpactInstance
    phase: str = "compression"
    friction: str = "slip"
    s: float = 1.0

    @property
    def lam(self) -> float:
        return self.inst.coefficients(self.phase)[0]

    @property
    def y_e(self) -> float:
        return self.inst.coefficients(self.phase)[1]


@dataclass
class _Recorder:
    """Samples, stored as blocks (one per integrator call or event) and joined at the end;
    outputs y are kept up to n_y (the signals, without the guard rates)."""

    n_y: int
    blocks: list = field(default_factory=list)

    def add(self, t, x, z, y, Q, mode):
        self.blocks.append((np.array([t]), np.asarray(x, float)[None, :8],
                            np.asarray(z, float)[None, :4],
                            np.asarray(y, float)[None, :self.n_y],
                            np.asarray(Q, float)[None, :], np.array([mode])))

    def add_grid(self, t, X, Z, Y, Q, mode, upto):
        if upto > 0:
            self.blocks.append((t[:upto], X[:8, :upto].T, Z[:4, :upto].T, Y[:, :upto].T,
                                Q[:, :upto].T, np.full(upto, mode)))

    def arrays(self) -> tuple:
        """(t (N,), x (N, 8), z (N, 4), y (N, n_y), Q (N, 5), mode (N,))."""
        if not self.blocks:
            return (np.zeros(0), np.zeros((0, 8)), np.zeros((0, 4)), np.zeros((0, self.n_y)),
                    np.zeros((0, len(BOOKS))), np.zeros(0, int))
        return tuple(np.concatenate([blk[i] for blk in self.blocks]) for i in range(6))


class _DMRun:
    """One DM simulation: the state of the mode machine and its bookkeeping."""

    def __init__(self, robot, terrain, controller, initial, duration, targets, opt):
        self.robot, self.controller, self.opt = robot, controller, opt
        self.schedule = TerrainSchedule.of(terrain)
        for _, tr in self.schedule.entries:
            if tr.model == "rigid":
                raise ValueError("terrain.model = 'rigid' is for the Simple Model; the "
                                 "Detailed Model needs 'hunt_crossley' or 'viscoplastic'")
        self.targets = _targets_fn(targets)
        self.duration = duration
        self.S = _dm_structures(opt)
        self.counters0 = {k: (d.n_calls, d.n_steps) for k, d in self.S.structures.items()}
        for d in self.S.structures.values():
            d.count_steps = opt.count_steps
        self.residual_depth = ev.FastCall(_gen("residual_depth"), 1)   # Eq. (22)
        self.t = 0.0
        self.x = np.array([*initial.q, *initial.qdot], float)
        self.Q = np.zeros(len(BOOKS))
        self.terrain_index = 0
        self.memory = self._new_memory(0)
        self.contact: _Contact | None = None
        self.program = controller.initial_program(self.targets(0.0))
        _check_program(self.program)
        self.pd_active = True          # flight PD (after an accepted foot-off / at start)
        self.ctrl_td: float | None = None   # first touchdown after the accepted foot-off
        self.rec = _Recorder(self.S.structures["free"].n_signals)
        self.events: list[Event] = []
        self.gaits: list[GaitSummary] = []
        self.stance_events = 0
        self.region = self.memory.region(self.x[2])
        # the crater whose hole the foot is in while below y = 0 in flight (terrain.py)
        self.hole: TerrainPoint | None = None
        # bookkeeping marks: (t, Q, E, x) at the previous accepted foot-off and touchdown
        self.mark_lo = None
        self.mark_td = None
        self.y_body_min = math.inf
        self.first_stick: float | None = None       # since the controller's touchdown
        self.first_stick_gait: float | None = None  # since the gait's touchdown
        self.gait = GaitSummary(index=0, t_start=0.0)
        self.gait_Q0 = self.Q.copy()
        self.gait_td_Q = None
        self.in_stance = False   # physical stance (Section 3) in progress
        self.recompressions = 0
        self.rebounds = 0
        # chunk lengths (chunk_length): the current segment (key, start time (s), ordinal,
        # contact) and the durations (s) of the last contact's segments by (key, ordinal)
        self.segment: tuple = (None, 0.0, 0, None)
        self.segment_durations: dict[tuple, float] = {}
        self.started = time.perf_counter()
        frac = opt.fall_height_fraction
        self.y_fall = -_FAR if frac is None else frac * robot.L
        self.fell = False

    # -- parameters and structures
    def _new_memory(self, index: int) -> TerrainMemory:
        terr = self.schedule.entries[index][1]
        return TerrainMemory(terr, self.opt.contact_radius,
                             lambda *a: float(self.residual_depth(*a)[0].item()))

    @property
    def terrain(self) -> Terrain:
        return self.memory.terrain

    def structure(self) -> str:
        if self.contact is None:
            return "free"
        return self.contact.friction

    def mode_name(self) -> str:
        if self.contact is None:
            return "flight"
        return f"{self.contact.phase}_{self.contact.friction}"

    def torque_args(self, t: float) -> tuple[float, float, float, float]:
        """(tau_c, kp, kd, gamma_td) of the torque law at time t."""
        if isinstance(self.controller, OpenLoopController):
            return self.controller.torque_at(t), 0.0, 0.0, 0.0
        p = self.program
        if self.pd_active:
            return 0.0, p.kp, p.kd, p.gamma_td
        if self.ctrl_td is not None and t < self.ctrl_td + p.slip_duration:
            return p.slip_torque, 0.0, 0.0, 0.0
        return p.stance_torque, 0.0, 0.0, 0.0

    def params(self, t: float) -> np.ndarray:
        r, tr, c = self.robot, self.terrain, self.contact
        tau_c, kp, kd, g_td = self.torque_args(t)
        lam, y_e, s = (c.lam, c.y_e, c.s) if c is not None else (1.0, self.region[2], 1.0)
        return np.array([*r.vector(), tau_c, kp, kd, g_td, r.tau_max,
                         tr.k_g, tr.b_g, tr.n, lam, y_e,
                         s, tr.mu_c, tr.mu_s, self.opt.stick_speed,
                         max(self.region[0], -_FAR), min(self.region[1], _FAR),
                         self.y_fall, self.opt.contact_end_force])

    def active_guards(self) -> np.ndarray:
        c = self.contact
        if c is None:
            on = {"g_td", "g_apex", "g_clear" if self.hole is not None else "g_edge"}
        else:
            on = {"g_sep", "g_tens", "g_low",
                  "g_maxc" if c.phase == "compression" else "g_recomp"}
            if self.opt.contact_end_force > 0.0:
                on.add("g_fend")
            if c.friction == "slip":
                on |= {"g_stick", "g_rev"}
            else:
                on |= {"g_cone_p", "g_cone_m"}
        on.add("g_fall")
        return np.array([g in on for g in _DM_GUARDS])

    def time_events(self) -> list[tuple[float, str]]:
        out = [(self.duration, "end")]
        out += [(t, "terrain_change") for t in self.schedule.change_times() if t > self.t]
        if isinstance(self.controller, OpenLoopController):
            knot = self.controller.next_knot(self.t)
            if knot is not None:
                out.append((knot, "torque_knot"))
        if not self.pd_active and self.ctrl_td is not None and self.program.slip_duration > 0:
            ts = self.ctrl_td + self.program.slip_duration
            if ts > self.t:
                out.append((ts, "program_switch"))
        return out

    def z_consistent(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.S.structures[self.structure()].consistent_z(x, p)

    # -- recording
    def energy(self, y) -> float:
        return float(y[_O["KE"]] + y[_O["PE"]])

    def add_event(self, kind: str, y=None, **info) -> None:
        self.events.append(Event(self.t, kind, self.x[:4].copy(), self.x[4:8].copy(), info))
        if len(self.events) > 100 * self.opt.max_events_per_stance:
            raise _Chatter(f"more than {100 * self.opt.max_events_per_stance} events in the "
                           "run (100 × SimOptions.max_events_per_stance)")
        if self.in_stance or self.contact is not None:
            self.stance_events += 1
            if self.stance_events > self.opt.max_events_per_stance:
                raise _Chatter(f"chattering contact: more than {self.opt.max_events_per_stance}"
                               f" events in one stance (SimOptions.max_events_per_stance)")

    def snapshot(self) -> dict:
        p = self.params(self.t)
        z = self.z_consistent(self.x, p)
        y = self.S.structures[self.structure()].outputs(self.x, z, p)
        return {"t": self.t, "x": self.x.copy(), "Q": self.Q.copy(), "E": self.energy(y), "y": y}

    # -- the main loop
    def run(self) -> SimResult:
        p = self.params(self.t)
        if self.x[3] + self.region[2] < 0.0:
            raise ValueError(f"initial y_ft = {self.x[3]} m is below the ground surface "
                             f"(valid range: y_ft >= 0 in flight)")
        z = self.z_consistent(self.x, p)
        y = self.S.structures["free"].outputs(self.x, z, p)
        self.mark_lo = {"t": 0.0, "x": self.x.copy(), "Q": self.Q.copy(), "E": self.energy(y)}
        self.gait.energy_start = self.energy(y)
        self.add_event("start")
        self.rec.add(self.t, self.x, z, y, self.Q, MODE_CODE["flight"])
        if self.x[3] + self.region[2] == 0.0 and self.x[7] <= 0.0:
            self.touchdown()   # starting on the surface and moving down
        while True:
            if self.opt.max_gaits is not None and len(self.gaits) >= self.opt.max_gaits:
                break
            if self.t >= self.duration - 1e-15 or self.fell:
                break
            self.step()
        self.add_event("end")
        return self.result(status=f"fell at t = {self.t:.6f} s" if self.fell else "complete")

    def step(self) -> None:
        """One integrator chunk on the output grid, then every event in it in time order.
        Events that leave the dynamics unchanged (apex, lowest body, a crater edge in flight)
        do not restart the integrator: the scan goes on along the same chunk."""
        kind = self.structure()
        dae = self.S.structures[kind]
        p = self.params(self.t)
        z0 = self.z_consistent(self.x, p)
        y0 = dae.outputs(self.x, z0, p)
        t_ev, ev_kind = min(self.time_events())
        if t_ev - self.t <= 1e-12:
            self.t = t_ev
            self.time_event(ev_kind)
            return
        dt = self.opt.dt_flight if self.contact is None else self.opt.dt_contact
        T = min(dt * dae.max_points, t_ev - self.t, self.chunk_length(kind, dt, y0))
        at_event = T == t_ev - self.t
        t0 = self.t
        tr, X, Z, Qg, Y = dae.chunk(self.x, z0, p, T, dt)
        n_samples = X.shape[1]
        t_grid, Q_grid = t0 + tr, self.Q[:, None] + Qg
        mode = MODE_CODE[self.mode_name()]
        anchor = (self.t, self.x, z0, self.Q.copy(), y0)   # the last point before the scan
        start = 0
        while True:
            active = self.active_guards()
            k = ev.first_crossing(Y[_GUARD_IDX, start:], anchor[4][_GUARD_IDX], active)
            if k is None:
                self.rec.add_grid(t_grid[start:], X[:, start:], Z[:, start:], Y[:, start:],
                                  Q_grid[:, start:], mode, n_samples - start)
                self.track(Y[:, start:])
                self.x, self.Q = X[:, -1].copy(), Q_grid[:, -1].copy()
                self.t = t_ev if at_event else t0 + T
                if at_event:
                    self.time_event(ev_kind)
                return
            k += start
            # an event inside (t_{k-1}, t_k]: shoot from the point before it
            self.rec.add_grid(t_grid[start:], X[:, start:], Z[:, start:], Y[:, start:],
                              Q_grid[:, start:], mode, k - start)
            self.track(Y[:, start:k])
            t_a, found = ev.locate_in_chunk(
                dae, p, t_grid[start:], X[:, start:], Z[:, start:], k - start,
                (anchor[0], anchor[1], anchor[2], anchor[4]), _GUARD_IDX, active,
                self.opt.event_tol)
            Q_a = anchor[3] if k == start else Q_grid[:, k - 1]
            self.t = t_a + found.t
            self.x = found.x.copy()
            self.Q = Q_a + found.q
            self.track(found.y)
            self.rec.add(self.t, self.x, found.z, found.y, self.Q, mode)
            guard = _DM_OUT[found.guard]
            self.guard_event(guard, found.y)
            if guard not in _PASSIVE_GUARDS or self.structure() != kind or self.fell:
                return
            p_new = self.params(self.t)
            changed = np.flatnonzero(p_new != p)
            if changed.size and (kind != "free" or not set(changed) <= _FLIGHT_GUARD_P):
                return
            y = found.y
            if changed.size:   # a crater edge: the same flight, other guard levels
                p = p_new
                Y = dae.outputs_grid(X, Z, p)
                y = dae.outputs(self.x, found.z, p)
            anchor = (self.t, self.x, found.z, self.Q.copy(), y)
            start = k

    def chunk_length(self, kind: str, dt: float, y0) -> float:
        """Length (s) of the next chunk. In flight: just past the predicted touchdown
        (flight_horizon). In contact: just past where the same segment (structure, phase,
        ordinal since touchdown) ended in the previous contact, since hopping is nearly
        periodic; n_grid samples where there is no such record. A chunk that ends short is
        followed by another; one that runs long costs the integration past the event, which
        is cheaper than a restart of IDAS (~40 steps while its order builds up). Called once
        per step, it also files the duration of a contact segment that has just ended."""
        seg = None if self.contact is None else (kind, self.contact.phase)
        old, t0, n, c = self.segment
        if seg != old or self.contact is not c:
            if old is not None:
                self.segment_durations[(*old, n)] = self.t - t0
            n = n + 1 if self.contact is c else 0
            self.segment = (seg, self.t, n, self.contact)
        if self.contact is None:
            return self.flight_horizon(y0)
        last = self.segment_durations.get((*seg, n))
        left = None if last is None else last - (self.t - self.segment[1])
        if left is None or left <= 0.0:
            return dt * self.S.structures[kind].n_grid
        return 1.1 * left + 5.0 * dt

    def flight_horizon(self, y) -> float:
        """Chunk length (s) in flight: just past the touchdown predicted by the ballistic
        CoM with the foot at a fixed height below it, so that little is integrated beyond
        the touchdown (the leg's own motion shifts it by ~1 ms; a chunk that ends short is
        followed by a short one)."""
        h, v = max(float(y[_O["g_td"]]), 0.0), float(y[_O["yd_com"]])
        g = self.robot.g
        return (v + math.sqrt(v * v + 2.0 * g * h)) / g * 1.05 + 2e-3

    def track(self, y) -> None:
        """Running quantities between events: the lowest body height in a stance.
        y: outputs of one sample (n_out,) or of several (n_out, k)."""
        if self.ctrl_td is not None and np.size(y[_O["y_b"]]):
            self.y_body_min = min(self.y_body_min, float(np.min(y[_O["y_b"]])))

    # -- transitions
    def guard_event(self, g: str, y) -> None:
        c = self.contact
        if g == "g_td":
            self.touchdown()
        elif g == "g_apex":
            self.add_event("apex", height=float(y[_O["y_b"]]), speed=float(y[_O["xd_b"]]))
            if math.isnan(self.gait.t_apex) and math.isnan(self.gait.t_td):
                self.gait.t_apex = self.t
                self.gait.apex_height = float(y[_O["y_b"]])
                self.gait.apex_speed = float(y[_O["xd_b"]])
        elif g == "g_edge":
            nudge = 1e-12 * np.sign(self.x[6])
            left = self.memory.crater_at(float(self.x[2] - nudge))
            if self.x[3] < 0.0 and left is not None:
                self.enter_hole(left)      # below y = 0: still in that crater's hole
            else:
                self.region = self.memory.region(float(self.x[2] + nudge))
            self.add_event("crater_edge", y_e=self.region[2], in_hole=self.hole is not None)
        elif g == "g_clear":
            self.hole = None
            self.region = self.memory.region(float(self.x[2]))
            self.add_event("hole_cleared", y_e=self.region[2])
        elif g == "g_maxc":
            y_cmax = float(-self.x[3])
            self.memory.max_compression(c.point, c.inst, y_cmax)   # Eqs. (20), (22)
            c.phase = "restitution"
            self.add_event("max_compression", i=c.inst.i, y_cmax=y_cmax, y_e=c.inst.y_e,
                           lambda_c=c.inst.lambda_c, lambda_r=c.inst.lambda_r,
                           F_g=float(y[_O["F_g"]]))
        elif g == "g_recomp":
            c.inst = self.memory.start_instance(c.point)             # Table 1, step 6
            c.phase = "compression"
            self.recompressions += 1
            self.add_event("recompression", i=c.inst.i, lambda_c=c.inst.lambda_c,
                           y_e=c.inst.y_e_prev, F_g=float(y[_O["F_g"]]))
        elif g in ("g_stick", "g_rev"):
            self.stick(y)
        elif g in ("g_cone_p", "g_cone_m"):
            c.friction, c.s = "slip", (1.0 if g == "g_cone_m" else -1.0)
            self.add_event("stick_to_slip", F_t=float(y[_O["F_t"]]), F_g=float(y[_O["F_g"]]))
        elif g in ("g_sep", "g_fend"):
            self.foot_off(y)
        elif g == "g_tens":
            raise _Fault("tensile release: λ k_g + b_g ẏ_g reached 0 with the foot below the "
                         "crater surface (ẏ_g < −λ k_g / b_g); not modelled")
        elif g == "g_low":
            self.add_event("lowest_body", y_body=float(y[_O["y_b"]]))
        elif g == "g_fall":
            self.add_event("fall", y_body=float(y[_O["y_b"]]))
            self.fell = True

    def time_event(self, kind: str) -> None:
        if kind == "terrain_change":
            self.terrain_index = self.schedule.index_at(self.t)
            self.add_event("terrain_change", terrain=self.schedule.entries[self.terrain_index][1].name)
            if self.contact is None and self.hole is None:
                self.memory = self._new_memory(self.terrain_index)
                self.region = self.memory.region(self.x[2])
        elif kind == "program_switch":
            self.add_event("program_switch", torque=self.program.stance_torque)

    def touchdown(self) -> None:
        if self.memory.terrain is not self.schedule.entries[self.terrain_index][1]:
            self.memory = self._new_memory(self.terrain_index)
        point = self.hole if self.hole is not None else self.memory.point_at(float(self.x[2]))
        self.hole = None
        inst = self.memory.start_instance(point)
        v = float(self.x[6])
        if abs(v) >= self.opt.stick_speed:
            self.contact = _Contact(point, inst, friction="slip", s=float(np.sign(v)))
        else:
            self.contact = _Contact(point, inst, friction="stick")
            self.x[6] = 0.0 if abs(v) < 1e-300 else self.x[6]
        if self.ctrl_td is None:
            self.ctrl_td = self.t
            self.mark_td = self.snapshot()
            self.y_body_min = float(self.mark_td["y"][_O["y_b"]])
            self.first_stick = None
            self.pd_active = False
        if not self.in_stance:
            self.in_stance = True
            self.stance_events = 0
            self.gait.t_td = self.t
            self.gait_td_Q = self.Q.copy()
            self.first_stick_gait = None
        self.add_event("touchdown", i=inst.i, x=float(self.x[2]), y_e=inst.y_e_prev,
                       v_ft=float(self.x[6]))
        if self.contact.friction == "stick":
            self.enter_stick_checked()

    def enter_stick_checked(self) -> None:
        """Stick if the cone holds at this instant; else slip in the pushed direction."""
        c = self.contact
        c.friction = "stick"
        p = self.params(self.t)
        z = self.z_consistent(self.x, p)
        y = self.S.structures["stick"].outputs(self.x, z, p)
        if y[_O["g_cone_p"]] < 0.0 or y[_O["g_cone_m"]] < 0.0:
            c.friction, c.s = "slip", -float(np.sign(y[_O["F_t"]]) or 1.0)
        else:
            if self.first_stick is None:
                self.first_stick = self.t
            if self.first_stick_gait is None:
                self.first_stick_gait = self.t

    def stick(self, y) -> None:
        """Slip → stick: a plastic tangential impulse zeroes ẋ_ft (work → ground_tangential)."""
        p = self.params(self.t)
        Hinv_e3 = np.linalg.solve(self.S.mass_matrix(self.x, p)[0], np.eye(4)[2])
        impulse = -self.x[6] / Hinv_e3[2]
        E_before = float(y[_O["KE"]])
        self.x[4:] = self.x[4:] + Hinv_e3 * impulse
        self.x[6] = 0.0
        KE_after = float(self.S.kinetic_energy(self.x, p)[0].item())
        self.Q[BOOKS.index("ground_tangential")] += KE_after - E_before
        self.add_event("slip_to_stick", impulse=float(impulse), energy=KE_after - E_before)
        self.enter_stick_checked()

    def enter_hole(self, point: TerrainPoint) -> None:
        """The foot is in flight below y = 0 in the hole of crater `point`: until it rises
        above y = 0 (g_clear) it can land only on that crater's surface, wherever it moves
        sideways (no crater edges; terrain.py, "Crater holes")."""
        self.hole = point
        self.region = (-math.inf, math.inf, point.y_e)

    def foot_off(self, y) -> None:
        """The ground force reached zero: a liftoff if the CoM moves up, else a rebound."""
        c = self.contact
        self.contact = None
        if self.memory.terrain is not self.schedule.entries[self.terrain_index][1]:
            self.memory = self._new_memory(self.terrain_index)   # changed during the contact
        self.region = self.memory.region(float(self.x[2]))
        if self.x[3] < 0.0:
            self.enter_hole(c.point)       # left its crater below y = 0
        liftoff = float(y[_O["yd_com"]]) > 0.0
        self.add_event("foot_off", i=c.inst.i, y_e=c.point.y_e, liftoff=liftoff)
        now = self.snapshot()
        m = self.measurement(now)
        program = self.controller.on_foot_off(m, self.targets(self.t))
        if program is not None:
            _check_program(program)
            self.program = program
            self.pd_active = True
            self.ctrl_td = None
            self.mark_lo = now
        if liftoff:
            self.add_event("liftoff")
            self.finish_gait(now)
        else:
            self.rebounds += 1
            self.add_event("rebound")

    def measurement(self, now) -> StanceMeasurement:
        Q_lo, Q_td, Q_prev = now["Q"], self.mark_td["Q"], self.mark_lo["Q"]
        B = {b: k for k, b in enumerate(BOOKS)}
        stance = Q_lo - Q_td
        flight = Q_td - Q_prev
        first_stick = self.first_stick if self.first_stick is not None else self.t
        y = now["y"]
        return StanceMeasurement(
            t_prev_lo=self.mark_lo["t"], t_td=self.ctrl_td, t_lo=self.t,
            q_td=self.mark_td["x"][:4].copy(), qdot_td=self.mark_td["x"][4:8].copy(),
            q_lo=self.x[:4].copy(), qdot_lo=self.x[4:8].copy(),
            body_pos_lo=np.array([y[_O["x_b"]], y[_O["y_b"]]]),
            body_vel_lo=np.array([y[_O["xd_b"]], y[_O["yd_b"]]]),
            y_body_min=self.y_body_min,
            ground_work_normal=float(stance[B["ground_normal"]]),
            ground_work_tangential=float(stance[B["ground_tangential"]]),
            leg_damping_stance=float(stance[B["leg_damping"]]),
            hip_damping_stance=float(stance[B["hip_damping"]]),
            leg_damping_flight=float(flight[B["leg_damping"]]),
            hip_damping_flight=float(flight[B["hip_damping"]]),
            actuator_work_flight=float(flight[B["actuator"]]),
            actuator_work_stance=float(stance[B["actuator"]]),
            slip_duration=first_stick - self.ctrl_td)

    def finish_gait(self, now) -> None:
        g = self.gait
        g.t_lo = self.t
        g.stance_time = g.t_lo - g.t_td
        fs = self.first_stick_gait
        g.slip_duration = (fs if fs is not None else self.t) - g.t_td
        g.rebounds, g.recompressions = self.rebounds, self.recompressions
        W0, Wtd, W1 = self.gait_Q0, self.gait_td_Q, now["Q"]
        B = {b: k for k, b in enumerate(BOOKS)}
        g.actuator_work_flight = float(Wtd[B["actuator"]] - W0[B["actuator"]])
        g.actuator_work_stance = float(W1[B["actuator"]] - Wtd[B["actuator"]])
        d = W1 - W0
        g.ground_work_normal = float(d[B["ground_normal"]])
        g.ground_work_tangential = float(d[B["ground_tangential"]])
        g.leg_damping = float(d[B["leg_damping"]])
        g.hip_damping = float(d[B["hip_damping"]])
        g.energy_end = now["E"]
        g.balance_residual = float(g.energy_end - g.energy_start - net_work(d))
        self.gaits.append(g)
        self.gait = GaitSummary(index=len(self.gaits), t_start=self.t, energy_start=now["E"])
        self.gait_Q0 = now["Q"].copy()
        self.in_stance = False
        self.rebounds = self.recompressions = 0

    def result(self, status: str = "complete") -> SimResult:
        t, X, Zr, Y, Qr, mode = self.rec.arrays()
        n_calls = sum(d.n_calls - self.counters0[k][0] for k, d in self.S.structures.items())
        n_steps = sum(d.n_steps - self.counters0[k][1] for k, d in self.S.structures.items())
        return SimResult(
            model="DM", t=t, q=X[:, :4], qdot=X[:, 4:], qddot=Zr,
            body_pos=Y[:, [_O["x_b"], _O["y_b"]]], body_vel=Y[:, [_O["xd_b"], _O["yd_b"]]],
            tau=Y[:, _O["tau"]], F_g=Y[:, _O["F_g"]], F_t=Y[:, _O["F_t"]],
            mode=mode.astype(int), energy=Qr,
            mechanical_energy=Y[:, _O["KE"]] + Y[:, _O["PE"]], events=self.events,
            gaits=self.gaits, status=status,
            stats={"wall_time_s": time.perf_counter() - self.started,
                   "integrator_calls": n_calls,
                   "integrator_steps": n_steps if self.opt.count_steps else None,
                   "terrain_points": [vars(pt) for pt in self.memory.points]})


class _Chatter(Exception):
    pass


class _Fault(Exception):
    pass


# --- the Simple Model path ---------------------------------------------------------------

_SM_P = ("m_b", "L", "k", "b", "g", "tau_c", "x_ft", "gamma_td")
_SM_GUARDS = ("g_td", "g_apex", "g_lo", "g_low")
# the guards each phase watches: touchdown and apex in flight, liftoff and the lowest body
# in stance
_SM_ACTIVE = {False: np.array([g in ("g_td", "g_apex") for g in _SM_GUARDS]),
              True: np.array([g in ("g_lo", "g_low") for g in _SM_GUARDS])}


def _sm_structures(opt: SimOptions) -> dict[str, ev.ScaledDAE]:
    """Flight (sm_flight, (3)-(4)) and stance (sm_stance, (1)-(2)) as DAEs with the body
    accelerations algebraic; leg geometry from q = [l, γ, x_ft, 0] and Eqs. (24)-(25)."""
    key = ("sm", opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver)
    if key not in _CACHE:
        stance_fn, flight_fn, energy_fn = _gen("sm_stance"), _gen("sm_flight"), _gen("sm_energy")
        x, z, p = ca.MX.sym("x", 4), ca.MX.sym("z", 2), ca.MX.sym("p", len(_SM_P))
        P = {n: p[k] for k, n in enumerate(_SM_P)}
        par = p[:5]
        bx, by = x[0], x[1]
        out = {}
        for kind in ("flight", "stance"):
            if kind == "stance":
                tau = P["tau_c"]
                f = stance_fn(x, P["x_ft"], tau, par)
                dx, dy = P["x_ft"] - bx, by
                l = ca.sqrt(dx ** 2 + dy ** 2)
                gam = ca.atan2(dx, dy)          # x = x_ft − l sin γ, y = l cos γ (24)-(25)
                KE, PE = energy_fn(x, P["x_ft"], par)
            else:
                tau = ca.MX(0)
                f = flight_fn(x, par)
                l, gam = P["L"] * ca.MX(1), P["gamma_td"] * ca.MX(1)
                KE = energy_fn(x, bx, par)[0]
                PE = P["m_b"] * P["g"] * by     # massless leg at rest length: gravity only
            ode = ca.vertcat(x[2], x[3], z)
            alg = z - f[2:4]
            ld, gd = ca.jtimes(l, x, ode), ca.jtimes(gam, x, ode)
            quad = ca.vertcat(tau * gd, 0, 0, P["b"] * ld ** 2, 0)
            guards = {"g_td": by - P["L"] * ca.cos(P["gamma_td"]), "g_apex": x[3],
                      "g_lo": P["L"] - l, "g_low": -x[3]}
            outs = {"tau": tau, "F_g": P["m_b"] * (z[1] + P["g"]), "F_t": P["m_b"] * z[0],
                    "l": l, "gamma": gam, "ldot": ld, "gammadot": gd, "KE": KE, "PE": PE,
                    **guards}
            out[kind] = ev.ScaledDAE(f"sm_{kind}", x, z, p, ode, alg, quad, outs, opt.n_grid,
                                     opt.rtol, opt.atol, rates=guards,
                                     extra_options={"max_num_steps": opt.max_num_steps},
                                     solver=opt.solver)
        _CACHE[key] = out
    return _CACHE[key]


class _SMRun:
    """One Simple Model run: ballistic flight with the massless leg at (L, γ_td), stance on
    a revolute foot at x_ft (rigid ground, no slip)."""

    def __init__(self, robot, terrain, controller, initial, duration, targets, opt):
        for _, tr in TerrainSchedule.of(terrain).entries:
            if tr.model != "rigid":
                raise ValueError("the Simple Model runs on terrain.model = 'rigid' only")
        self.robot, self.controller, self.opt = robot, controller, opt
        self.duration, self.targets = duration, _targets_fn(targets)
        self.S = _sm_structures(opt)
        # both structures have the same output layout
        self.guard_idx = np.array([self.S["flight"].index(g) for g in _SM_GUARDS])
        self.stance_fn, self.flight_fn = _gen("sm_stance"), _gen("sm_flight")  # (1)-(4)
        self.t = 0.0
        self.x = np.array(initial.state, float)
        if self.x.shape != (4,) or not np.all(np.isfinite(self.x)):
            raise ValueError(f"initial state {self.x} must be 4 finite numbers [x, y, ẋ, ẏ]")
        self.Q = np.zeros(len(BOOKS))
        self.stance = False
        self.x_ft = 0.0
        self.program = controller.initial_program(self.targets(0.0))
        _check_program(self.program)
        self.pd_active = True
        self.ctrl_td: float | None = None
        self.rec = _Recorder(self.S["flight"].n_signals)
        self.rec_q: list = []
        self.events: list[Event] = []
        self.gaits: list[GaitSummary] = []
        self.gait = GaitSummary(index=0, t_start=0.0)
        self.gait_Q0 = self.Q.copy()
        self.gait_td_Q = None
        self.mark_lo = self.mark_td = None
        self.y_body_min = math.inf
        self.started = time.perf_counter()
        if self.x[1] < robot.L * math.cos(self.program.gamma_td):
            raise ValueError(f"initial y = {self.x[1]} m puts the foot below the ground "
                             f"(valid: y >= L cos(gamma_td) = "
                             f"{robot.L * math.cos(self.program.gamma_td):.4f} m)")

    def params(self, t: float) -> np.ndarray:
        p = self.program
        tau = 0.0
        if self.stance:
            tau = (p.slip_torque if self.ctrl_td is not None and t < self.ctrl_td + p.slip_duration
                   else p.stance_torque)
        return np.array([*self.robot.vector(), tau, self.x_ft, p.gamma_td])

    def dae(self) -> ev.ScaledDAE:
        return self.S["stance" if self.stance else "flight"]

    def _z(self, x, p) -> np.ndarray:
        """Consistent body accelerations [ẍ, ÿ] of the current phase."""
        if self.stance:
            f = np.array(self.stance_fn(x, self.x_ft, p[5], p[:5])).ravel()
        else:
            f = np.array(self.flight_fn(x, p[:5])).ravel()
        return f[2:4]

    def q_qdot(self, x, y=None) -> tuple[np.ndarray, np.ndarray]:
        """q = [l, γ, x_ft, y_ft] and q̇ of the SM (flight: leg at (L, γ_td), foot moving
        with the body)."""
        if y is None:
            p = self.params(self.t)
            y = self.dae().outputs(x, self._z(x, p), p)
        O = {n: k for k, n in enumerate(self.dae().output_names)}
        l, gam = float(y[O["l"]]), float(y[O["gamma"]])
        if self.stance:
            return (np.array([l, gam, self.x_ft, 0.0]),
                    np.array([y[O["ldot"]], y[O["gammadot"]], 0.0, 0.0], float))
        return (np.array([l, gam, x[0] + l * math.sin(gam), x[1] - l * math.cos(gam)]),
                np.array([0.0, 0.0, x[2], x[3]]))

    def time_events(self):
        out = [(self.duration, "end")]
        if self.stance and self.ctrl_td is not None and self.program.slip_duration > 0:
            ts = self.ctrl_td + self.program.slip_duration
            if ts > self.t:
                out.append((ts, "program_switch"))
        return out

    def time_event(self, kind: str) -> None:
        if kind == "program_switch":
            self.add_event("program_switch", torque=self.program.stance_torque)

    def add_event(self, kind, **info):
        q, qd = self.q_qdot(self.x)
        self.events.append(Event(self.t, kind, q, qd, info))

    def snapshot(self, y) -> dict:
        return {"t": self.t, "x": self.x.copy(), "Q": self.Q.copy(),
                "E": float(y[self.dae().index("KE")] + y[self.dae().index("PE")])}

    def record(self, t, x, z, y, Q):
        self.rec.add(t, np.r_[x, 0, 0, 0, 0], np.r_[z, 0, 0], y, Q,
                     MODE_CODE["sm_stance" if self.stance else "flight"])
        self.rec_q.append(np.r_[self.q_qdot(x, y)])

    def run(self) -> SimResult:
        p = self.params(0.0)
        z = self._z(self.x, p)
        y = self.dae().outputs(self.x, z, p)
        self.mark_lo = self.snapshot(y)
        self.gait.energy_start = self.mark_lo["E"]
        self.add_event("start")
        self.record(0.0, self.x, z, y, self.Q)
        while self.t < self.duration - 1e-15:
            if self.opt.max_gaits is not None and len(self.gaits) >= self.opt.max_gaits:
                break
            self.step()
        self.add_event("end")
        return self.result()

    def step(self) -> None:
        dae = self.dae()
        p = self.params(self.t)
        z0 = self._z(self.x, p)
        y0 = dae.outputs(self.x, z0, p)
        t_ev, ev_kind = min(self.time_events())
        if t_ev - self.t <= 1e-12:
            self.t = t_ev
            self.time_event(ev_kind)
            return
        dt = self.opt.dt_contact * 10 if self.stance else self.opt.dt_flight
        T = min(dt * dae.n_grid, t_ev - self.t)
        tr, X, Z, Qg, Y = dae.chunk(self.x, z0, p, T)
        gidx, active = self.guard_idx, _SM_ACTIVE[self.stance]
        k = ev.first_crossing(Y[gidx], y0[gidx], active)
        upto = dae.n_grid if k is None else k
        for j in range(upto):
            self.record(self.t + tr[j], X[:, j], Z[:, j], Y[:, j], self.Q + Qg[:, j])
            if self.stance:
                self.y_body_min = min(self.y_body_min, float(X[1, j]))
        if k is None:
            self.x, self.Q = X[:, -1].copy(), self.Q + Qg[:, -1]
            self.t = t_ev if T == t_ev - self.t else self.t + T
            if self.t == t_ev:
                self.time_event(ev_kind)
            return
        ta, found = ev.locate_in_chunk(dae, p, self.t + tr, X, Z, k, (self.t, self.x, z0, y0),
                                       gidx, active, self.opt.event_tol)
        Qa = self.Q.copy() if k == 0 else self.Q + Qg[:, k - 1]
        self.t, self.x, self.Q = ta + found.t, found.x.copy(), Qa + found.q
        self.record(self.t, self.x, found.z, found.y, self.Q)
        name = dae.output_names[found.guard]
        if name == "g_td":
            self.touchdown()
        elif name == "g_apex":
            self.add_event("apex", height=float(self.x[1]), speed=float(self.x[2]))
            if math.isnan(self.gait.t_apex):
                self.gait.t_apex, self.gait.apex_height = self.t, float(self.x[1])
                self.gait.apex_speed = float(self.x[2])
        elif name == "g_low":
            self.y_body_min = min(self.y_body_min, float(self.x[1]))
            self.add_event("lowest_body", y_body=float(self.x[1]))
        elif name == "g_lo":
            self.liftoff(found.y)

    def touchdown(self) -> None:
        self.x_ft = float(self.x[0] + self.robot.L * math.sin(self.program.gamma_td))
        self.stance = True
        self.pd_active = False
        if self.ctrl_td is None:
            self.ctrl_td = self.t
            p = self.params(self.t)
            self.mark_td = self.snapshot(self.dae().outputs(self.x, self._z(self.x, p), p))
            self.mark_td["q"] = self.q_qdot(self.x)
            self.y_body_min = float(self.x[1])
        self.gait.t_td = self.t
        self.gait_td_Q = self.Q.copy()
        self.add_event("touchdown", x=self.x_ft)

    def liftoff(self, y) -> None:
        q_lo, qd_lo = self.q_qdot(self.x, y)
        now = self.snapshot(y)
        self.add_event("foot_off", liftoff=True)
        self.add_event("liftoff")
        st, fl = now["Q"] - self.mark_td["Q"], self.mark_td["Q"] - self.mark_lo["Q"]
        B = {b: k for k, b in enumerate(BOOKS)}
        m = StanceMeasurement(
            t_prev_lo=self.mark_lo["t"], t_td=self.ctrl_td, t_lo=self.t,
            q_td=self.mark_td["q"][0], qdot_td=self.mark_td["q"][1], q_lo=q_lo, qdot_lo=qd_lo,
            body_pos_lo=self.x[:2].copy(), body_vel_lo=self.x[2:].copy(),
            y_body_min=self.y_body_min, ground_work_normal=0.0, ground_work_tangential=0.0,
            leg_damping_stance=float(st[B["leg_damping"]]), hip_damping_stance=0.0,
            leg_damping_flight=float(fl[B["leg_damping"]]), hip_damping_flight=0.0,
            actuator_work_flight=float(fl[B["actuator"]]),
            actuator_work_stance=float(st[B["actuator"]]), slip_duration=0.0)
        self.stance = False
        program = self.controller.on_foot_off(m, self.targets(self.t))
        if program is not None:
            _check_program(program)
            self.program, self.pd_active, self.ctrl_td, self.mark_lo = program, True, None, now
        g = self.gait
        g.t_lo, g.stance_time, g.slip_duration = self.t, self.t - g.t_td, 0.0
        W0, Wtd, W1 = self.gait_Q0, self.gait_td_Q, now["Q"]
        g.actuator_work_flight = float(Wtd[0] - W0[0])
        g.actuator_work_stance = float(W1[0] - Wtd[0])
        g.leg_damping = float(W1[3] - W0[3])
        g.energy_end = now["E"]
        g.balance_residual = float(g.energy_end - g.energy_start
                                   - (W1[0] - W0[0]) + (W1[3] - W0[3]))
        self.gaits.append(g)
        self.gait = GaitSummary(index=len(self.gaits), t_start=self.t, energy_start=now["E"])
        self.gait_Q0 = now["Q"].copy()

    def result(self, status: str = "complete") -> SimResult:
        O = {nm: k for k, nm in enumerate(self.S["flight"].output_names)}
        t, X, _, Y, Qr, mode = self.rec.arrays()
        n = len(t)
        QQ = np.array(self.rec_q).reshape(n, 8)
        return SimResult(
            model="SM", t=t, q=QQ[:, :4], qdot=QQ[:, 4:], qddot=np.zeros((n, 4)),
            body_pos=X[:, :2], body_vel=X[:, 2:4], tau=Y[:, O["tau"]], F_g=Y[:, O["F_g"]],
            F_t=Y[:, O["F_t"]], mode=mode.astype(int), energy=Qr,
            mechanical_energy=Y[:, O["KE"]] + Y[:, O["PE"]], events=self.events,
            gaits=self.gaits, status=status,
            stats={"wall_time_s": time.perf_counter() - self.started})


# --- the public entry ------------------------------------------------------------------------

def simulate(robot: DetailedModelParams | SimpleModelParams,
             terrain: "Terrain | TerrainSchedule | Sequence[tuple[float, Terrain]]",
             controller: Controller, initial: DMState | SMState, duration: float,
             targets: "Targets | Sequence[tuple[float, Targets]] | Callable[[float], Targets]",
             options: SimOptions | None = None) -> SimResult:
    """Simulate `duration` seconds of closed-loop hopping; see the module docstring."""
    opt = options or SimOptions()
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r} must be in (0, inf) s")
    if not isinstance(controller, Controller):
        raise ValueError(f"controller = {controller!r} must be a controllers.base.Controller")
    if isinstance(robot, SimpleModelParams):
        if isinstance(controller, OpenLoopController):
            raise ValueError("controller = OpenLoopController is for the Detailed Model "
                             "(the Simple Model's massless leg has no torque input in flight)")
        if not isinstance(initial, SMState):
            raise ValueError(f"initial = {initial!r} must be an SMState for the Simple Model")
        sm = _SMRun(robot, terrain, controller, initial, float(duration), targets, opt)
        try:
            return sm.run()
        except (RuntimeError, _Chatter) as exc:
            if isinstance(exc, SimulationError):
                raise
            msg = str(exc).splitlines()[-1] if str(exc) else type(exc).__name__
            q, qd = sm.q_qdot(sm.x)
            raise SimulationError(msg, sm.t, "sm_stance" if sm.stance else "flight", q, qd,
                                  sm.result(status=f"error: {msg}")) from exc
    if not isinstance(robot, DetailedModelParams):
        raise ValueError(f"robot = {robot!r} must be DetailedModelParams or SimpleModelParams")
    if not isinstance(initial, DMState):
        raise ValueError(f"initial = {initial!r} must be a DMState for the Detailed Model")
    vals = np.array([*initial.q, *initial.qdot], float)
    if vals.shape != (8,) or not np.all(np.isfinite(vals)):
        raise ValueError(f"initial state {vals} must be 8 finite numbers (q, qdot)")
    if not 0.0 < initial.q[0]:
        raise ValueError(f"initial l = {initial.q[0]} m must be in (0, inf)")
    sim = _DMRun(robot, terrain, controller, initial, float(duration), targets, opt)
    try:
        return sim.run()
    except (RuntimeError, _Chatter, _Fault) as exc:
        if isinstance(exc, SimulationError):
            raise
        partial = sim.result(status=f"error: {exc}")
        msg = str(exc).splitlines()[-1] if str(exc) else type(exc).__name__
        raise SimulationError(msg, sim.t, sim.mode_name(), sim.x[:4].copy(), sim.x[4:8].copy(),
                              partial) from exc


# --- vertical drops on compliant ground: a point mass (Fig. 4), two bodies (Figs. 5-7) -----

@dataclass(frozen=True)
class UpperBody:
    """The upper body of the two-body system of Fig. 5: mass (kg) on a spring k (N/m) with
    damping b (Ns/m) of free length L (m) above the lower (contact) mass."""

    mass: float
    k: float
    b: float
    L: float

    def __post_init__(self) -> None:
        for name in ("mass", "k", "L"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"UpperBody.{name} = {v!r} must be in (0, inf)")
        if not (math.isfinite(self.b) and self.b >= 0):
            raise ValueError(f"UpperBody.b = {self.b!r} must be in [0, inf)")


@dataclass
class DropResult:
    """A vertical drop onto compliant ground (Section 3).

    t (N,) s; y (N,) height of the lower mass's contact point (m; −y is the penetration
    y_g); ydot (N,) m/s; F_g (N,) ground force; y_upper, ydot_upper (N,) the upper body
    (NaN for a single mass); ydot_com (N,) the system CoM velocity; events (touchdown,
    max_compression with i, y_cmax, y_e, λ; recompression; foot_off with liftoff True when
    the CoM moves up, else rebound; apex of the CoM; end); point: the crater's memory.
    """

    t: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    F_g: np.ndarray
    y_upper: np.ndarray
    ydot_upper: np.ndarray
    ydot_com: np.ndarray
    events: list[Event]
    point: TerrainPoint

    def event_times(self, kind: str) -> np.ndarray:
        return np.array([e.t for e in self.events if e.kind == kind])

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]


_DROP_P = ("m", "g", "k_g", "b_g", "n", "lam", "y_e", "m_u", "k", "b", "L")
_DROP_OUT = ("F_g", "ydot_com", "g_td", "g_apex", "g_sep", "g_tens", "g_maxc", "g_recomp")


def _drop_structures(opt: SimOptions, two_body: bool) -> dict[str, ev.ScaledDAE]:
    """Free and contact DAEs of the drop; x = [y, (y_u,) ẏ, (ẏ_u)], z = accelerations."""
    key = ("drop", two_body, opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver)
    if key not in _CACHE:
        vp_fn = _gen("viscoplastic_force")
        nb = 2 if two_body else 1
        x, z, p = ca.MX.sym("x", 2 * nb), ca.MX.sym("z", nb), ca.MX.sym("p", len(_DROP_P))
        P = {n: p[k] for k, n in enumerate(_DROP_P)}
        y, yd = x[0], x[nb]
        F_contact = vp_fn(-y, -yd, P["y_e"], P["lam"],
                          ca.vertcat(P["k_g"], P["b_g"], P["n"]))          # Eq. (18)
        out = {}
        for kind, F in (("free", ca.MX(0)), ("contact", F_contact)):
            # Newton's law for each point mass; the spring-damper pushes the bodies apart
            if two_body:
                y_u, yd_u = x[1], x[3]
                F_s = P["k"] * (P["L"] - (y_u - y)) - P["b"] * (yd_u - yd)
                alg = ca.vertcat(P["m"] * z[0] + P["m"] * P["g"] + F_s - F,
                                 P["m_u"] * z[1] + P["m_u"] * P["g"] - F_s)
                yd_com = (P["m"] * yd + P["m_u"] * yd_u) / (P["m"] + P["m_u"])
                quad = ca.vertcat(F * yd, P["b"] * (yd_u - yd) ** 2)
            else:
                alg = P["m"] * z[0] + P["m"] * P["g"] - F
                yd_com = yd
                quad = ca.vertcat(F * yd, 0)
            guards = {"g_td": y + P["y_e"], "g_apex": yd_com, "g_sep": -y - P["y_e"],
                      "g_tens": P["lam"] * P["k_g"] - P["b_g"] * yd, "g_maxc": -yd,
                      "g_recomp": yd}
            outs = {"F_g": F, "ydot_com": yd_com, **guards}
            out[kind] = ev.ScaledDAE(f"drop{nb}_{kind}", x, z, p, ca.vertcat(x[nb:], z), alg,
                                     quad, outs, opt.n_grid, opt.rtol, opt.atol, rates=guards,
                                     extra_options={"max_num_steps": opt.max_num_steps},
                                     solver=opt.solver)
        _CACHE[key] = out
    return _CACHE[key]


def simulate_drop(mass: float, height: float, terrain: Terrain, duration: float,
                  options: SimOptions | None = None, velocity: float = 0.0,
                  max_liftoffs: int | None = 1, g: float = 9.81,
                  upper: UpperBody | None = None) -> DropResult:
    """Drop a point mass `mass` (kg) — with `upper` on a spring above it, the two-body
    system of Fig. 5 — from `height` (m, contact point above the undeformed ground, the
    spring at rest) with vertical `velocity` (m/s) onto `terrain`. Stops after
    `max_liftoffs` foot-offs with the CoM moving up, or after `duration` (s).
    Mode machine and events as in the DM (Table 1): touchdown, max_compression (λ_r by
    (20), y_e by (22)), recompression, foot_off (liftoff or rebound), apex of the CoM."""
    opt = options or SimOptions(dt_contact=2e-5)
    for name, v in (("mass", mass), ("duration", duration), ("g", g)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} must be in (0, inf)")
    if not (isinstance(height, (int, float)) and math.isfinite(height) and height >= 0.0):
        raise ValueError(f"height = {height!r} must be in [0, inf) m (above the ground)")
    if terrain.model == "rigid":
        raise ValueError("terrain.model = 'rigid' cannot be used for a compliant drop")
    two = upper is not None
    nb = 2 if two else 1
    S = _drop_structures(opt, two)
    memory = TerrainMemory(terrain, opt.contact_radius,
                           lambda *a: float(_gen("residual_depth")(*a)))
    point = memory.point_at(0.0)
    up = upper or UpperBody(1.0, 1.0, 0.0, 1.0)    # unused for a single mass
    x = (np.array([height, height + up.L, velocity, velocity]) if two
         else np.array([float(height), float(velocity)]))
    t, contact, phase, inst, liftoffs = 0.0, False, "compression", None, 0
    rows = []          # (t, x, F_g, ydot_com)
    events = []
    O = {n: k for k, n in enumerate(_DROP_OUT)}
    idx = np.array([O[gn] for gn in _DROP_OUT[2:]])

    def params():
        lam, y_e = 1.0, point.y_e
        if contact:
            lam, y_e = inst.coefficients(phase)
        return np.array([mass, g, terrain.k_g, terrain.b_g, terrain.n, lam, y_e,
                         up.mass, up.k, up.b, up.L])

    def add(kind, **info):
        events.append(Event(t, kind, x[:nb].copy(), x[nb:].copy(), info))

    p0 = params()
    d0 = S["free"]
    z0 = d0.consistent_z(x, p0)
    rows.append((0.0, x.copy(), 0.0, float(d0.outputs(x, z0, p0)[O["ydot_com"]])))
    add("start")
    n_events = 0
    while t < duration - 1e-15 and (max_liftoffs is None or liftoffs < max_liftoffs):
        dae = S["contact" if contact else "free"]
        p = params()
        z0 = dae.consistent_z(x, p)
        y0 = dae.outputs(x, z0, p)
        dt = opt.dt_contact if contact else opt.dt_flight
        T = min(dt * dae.n_grid, duration - t)
        tr, X, Z, _, Y = dae.chunk(x, z0, p, T)
        if contact:
            active = {"g_sep", "g_tens", "g_maxc" if phase == "compression" else "g_recomp"}
        else:
            active = {"g_td", "g_apex"}
        act = np.array([gn in active for gn in _DROP_OUT[2:]])
        k = ev.first_crossing(Y[idx], y0[idx], act)
        upto = dae.n_grid if k is None else k
        rows += [(t + tr[j], X[:, j], Y[O["F_g"], j], Y[O["ydot_com"], j]) for j in range(upto)]
        if k is None:
            t, x = t + T, X[:, -1].copy()
            continue
        ta, found = ev.locate_in_chunk(dae, p, t + tr, X, Z, k, (t, x, z0, y0), idx, act,
                                       opt.event_tol)
        t, x = ta + found.t, found.x.copy()
        rows.append((t, x.copy(), found.y[O["F_g"]], found.y[O["ydot_com"]]))
        g_name = _DROP_OUT[found.guard]
        n_events += 1
        if n_events > opt.max_events_per_stance:
            raise SimulationError(f"chattering drop: more than {opt.max_events_per_stance} "
                                  "events (SimOptions.max_events_per_stance)", t, "contact",
                                  x[:nb], x[nb:], None)
        if g_name == "g_td":
            contact, phase = True, "compression"
            inst = memory.start_instance(point)
            add("touchdown", i=inst.i, y_e=inst.y_e_prev, v=float(x[nb]))
        elif g_name == "g_apex":
            add("apex", height=float(x[0]))
        elif g_name == "g_maxc":
            memory.max_compression(point, inst, float(-x[0]))     # Eqs. (20), (22)
            phase = "restitution"
            add("max_compression", i=inst.i, y_cmax=float(-x[0]), y_e=inst.y_e,
                lambda_c=inst.lambda_c, lambda_r=inst.lambda_r, F_g=float(found.y[O["F_g"]]))
        elif g_name == "g_recomp":
            inst = memory.start_instance(point)                    # Table 1, step 6
            phase = "compression"
            add("recompression", i=inst.i, lambda_c=inst.lambda_c, y_e=inst.y_e_prev,
                F_g=float(found.y[O["F_g"]]))
        elif g_name == "g_sep":
            contact = False
            up_com = float(found.y[O["ydot_com"]]) > 0.0
            liftoffs += up_com
            add("foot_off", i=inst.i, y_e=point.y_e, v=float(x[nb]), liftoff=up_com)
            add("liftoff" if up_com else "rebound")
        elif g_name == "g_tens":
            raise SimulationError("tensile release (λ k_g + b_g ẏ_g reached 0 inside the "
                                  "crater): not modelled", t, "contact", x[:nb], x[nb:], None)
    add("end")
    tt = np.array([r[0] for r in rows])
    XX = np.array([r[1] for r in rows]).reshape(len(rows), -1)
    nan = np.full(len(rows), np.nan)
    return DropResult(tt, XX[:, 0], XX[:, nb], np.array([r[2] for r in rows]),
                      XX[:, 1] if two else nan, XX[:, 3] if two else nan,
                      np.array([r[3] for r in rows]), events, point)
