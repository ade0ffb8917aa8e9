"""Optimal periodic stride of the Detailed Model (issue 5): CasADi Opti + IPOPT.

One stride runs apex → apex through four phases with free durations:

    flight_down → compression → restitution → flight_up
         touchdown      max. compression      liftoff        apex (periodic)

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m) as in Eqs. (24)–(26); body (hip) position
x = x_ft − l sin γ, y = y_ft + l cos γ; ground penetration y_g = −y_ft (m, positive down).
Torque τ (Nm) on γ, ground forces F_t (N, horizontal) and F_g (N, vertical, positive up).

Transcription (direct collocation):
- Each phase has N elements of Legendre–Gauss collocation of degree 3 on the implicit
  dynamics of the generated `dm_residual` (H q̈ + V − T = 0, Eqs. (26), (A.1)–(A.3)):
  states (q, q̇) are Lagrange polynomials per element, q̈ is the derivative of the q̇
  polynomial, so H is never inverted. Legendre points are interior, so the ground force
  y_g^n (Hessian ~ y_g^{n−2}) is never evaluated at the contact boundaries where y_g = 0.
- Stance, both branches: the foot sticks (ẋ_ft = 0 from touchdown to liftoff, x_ft a
  single decision variable); F_t is an algebraic unknown at each collocation point, bounded
  by the static friction cone |F_t| ≤ μ_s F_g (Eq. (23), stick branch). **Slip is not
  allowed**: the foot must touch down with ẋ_ft = 0 (the flight torque swings the leg back
  to match ground speed).
- Ground force from the generated `viscoplastic_force` (Eq. (18)): compression with λ_c and
  y_e^{i−1}, restitution with λ_r and y_e^i. Each stride lands on a fresh terrain point, so
  i = 1: λ_c = 1, y_e^0 = 0 (Eq. (19)), λ_r = λ_r^1 (Eq. (20)). No rebound (the foot stays
  on the ground from touchdown to liftoff). On ground with permanent deformation
  (λ_r > λ_c) one impact instance per stance is enforced (ẏ_g ≥ 0 in compression, ≤ 0 in
  restitution; a recompression would need more phases). With λ_r = λ_c (the Table-3
  grounds, a = 0 in (20)) both branches of (18) are the same Hunt–Crossley law, so those
  sign constraints are dropped and recompressions are admitted: the leg-mass/ground
  oscillation makes them unavoidable on stiff ground (x-MP-II's stride has one there).
- Phase boundaries: touchdown y_ft = 0, ẏ_ft ≤ 0, ẋ_ft = 0; maximum compression ẏ_g = 0
  (Eq. (21)) where y_e^1 = residual_depth(y_c,max, 0, λ_c, λ_r, n) (Eq. (22), generated);
  liftoff y_g = y_e^1 (F_g = 0).
- In stance the vertical state is the foot height above the current equilibrium surface,
  y_rel = y_ft + y_e (≤ −1e−7 m at collocation points, a simple bound IPOPT keeps strictly
  feasible), so the force law is never evaluated outside contact.
- Apex (start of the stride): body ẏ = 0, body y = h_des, body ẋ = ẋ_des (Section 4:
  apex height and forward speed targets); x_ft(0) = 0. Periodicity: the end state equals
  the start state except x_ft, which shifts by the stride length.
- Torque: piecewise constant in time, one value per collocation element (|τ| ≤ τ_max as
  simple bounds). The simulator reproduces such a profile exactly (its torque is constant
  between events), so the re-simulation tests the transcription, not an interpolation.
- Scaling: every decision variable is dimensionless (physical = nominal scale × variable);
  kinematic defects are in units of the state scale, dynamic residuals in units of the
  robot's weight (N) or τ_max (Nm).

Objectives (quadrature with the collocation weights, exact for τ² on linear τ):
- `effort`: ∫ τ² dt (N² m² s).
- `positive_work`: ∫ max(τ γ̇, 0) dt (J), by an epigraph slack s ≥ 0, s ≥ τ γ̇ at each
  collocation point and ∫ s dt minimised: at the optimum s = max(τγ̇, 0) exactly, with
  smooth constraints and no complementarity (minimisation drives s onto the max). Because
  that cost is linear in τ (singular arcs), a small regulariser w ∫τ² dt is added
  (w = OcpSettings.work_regularization); the reported cost is the unregularised integral.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from monopod.params import DetailedModelParams, Terrain

PHASES = ("flight_down", "compression", "restitution", "flight_up")
OBJECTIVES = ("effort", "positive_work")
SUCCESS_STATUSES = ("Solve_Succeeded",)

# Nominal scales of the decision variables (SI units).
_FLIGHT_SCALE = np.array([0.1, 0.5, 0.5, 0.05, 1.0, 5.0, 1.0, 1.0])  # l γ x_ft y_ft, rates
_STANCE_SCALE = np.array([0.1, 0.5, 0.01, 1.0, 5.0, 1.0])            # l γ y_rel, l̇ γ̇ ẏ_ft
_FT_SCALE = 50.0     # N
_POWER_SCALE = 10.0  # W
_Y_E_SCALE = 0.01    # m


class WarmStartError(RuntimeError):
    """The simulated stride meant as a warm start does not exist (the controller fell, or
    its strides contain rebounds); carries the simulation's status."""


class OcpFailed(RuntimeError):
    """IPOPT did not return a solution. Carries status, iterations, wall time (s), the
    objective at the last iterate, and that iterate (`partial`, a StrideSolution without a
    re-simulation) for inspection."""

    def __init__(self, message: str, status: str, iterations: int, solve_time_s: float,
                 partial: "StrideSolution | None" = None):
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.solve_time_s = solve_time_s
        self.partial = partial


class ResimulationFailed(OcpFailed):
    """IPOPT succeeded but the optimal torque, replayed open-loop in the simulator, does not
    reproduce the stride: the end-of-stride defect exceeds OcpSettings.max_resimulation_defect
    (or the replay failed or ended early). Carries defect (SI, max |Δ(q, q̇)|; inf when the
    replay did not finish), tolerance, the replay's event counts and, as `partial`, the
    rejected solution. Never returned as a result."""

    def __init__(self, message: str, solution: "StrideSolution", defect: float,
                 tolerance: float, events: dict | None = None):
        super().__init__(message, "Resimulation_Defect_Too_Large", solution.iterations,
                         solution.solve_time_s, solution)
        self.defect, self.tolerance, self.events = defect, tolerance, events or {}


@dataclass(frozen=True)
class OcpSettings:
    """Mesh and solver settings.

    elements: collocation elements per phase (flight_down, compression, restitution,
    flight_up); degree: Legendre collocation degree; max_iter, tol, max_wall_time_s: IPOPT
    limits; work_regularization: weight w of ∫τ² in the positive-work objective
    (J per N² m² s); min_penetration: strict lower bound of y_g − y_e at stance
    collocation points (m); max_resimulation_defect: largest end-of-stride defect
    max |Δ(q, q̇)| (SI: m, rad, m/s, rad/s) of the open-loop re-simulation for which a
    solution is returned (beyond it: ResimulationFailed). 1e-2 is about twice the defect of
    the coarsest mesh of the refinement study, (10, 6, 6, 10) elements: 4.7e-3 on soft
    ground (the default mesh: 1.6e-4 to 4.5e-4 on the Table-3 grounds, (40, 24, 24, 40):
    1.2e-5; reproduction/REPORT.md), so a transcription error of that size passes and a
    model mismatch between OCP and simulator (a 10 % stiffer leg spring leaves far more,
    tests/monopod/test_ocp.py) does not.
    """

    elements: tuple[int, int, int, int] = (20, 12, 12, 20)
    degree: int = 3
    max_iter: int = 1000
    tol: float = 1e-8
    max_wall_time_s: float = 120.0
    work_regularization: float = 1e-3
    min_penetration: float = 1e-7
    print_level: int = 0
    max_resimulation_defect: float = 1e-2

    def __post_init__(self) -> None:
        if len(self.elements) != 4 or any(int(n) < 1 for n in self.elements):
            raise ValueError(f"elements = {self.elements!r} must be 4 integers >= 1")
        if not 1 <= self.degree <= 9:
            raise ValueError(f"degree = {self.degree!r} is outside its valid range [1, 9]")
        if self.max_iter < 1:
            raise ValueError(f"max_iter = {self.max_iter!r} must be >= 1")
        if not (self.tol > 0 and self.max_wall_time_s > 0):
            raise ValueError("tol and max_wall_time_s must be > 0")
        if not self.work_regularization >= 0:
            raise ValueError(f"work_regularization = {self.work_regularization!r} must be >= 0")
        if not (math.isfinite(self.max_resimulation_defect)
                and self.max_resimulation_defect > 0):
            raise ValueError(f"max_resimulation_defect = {self.max_resimulation_defect!r} "
                             "must be in (0, inf) (SI)")


@dataclass
class StrideGuess:
    """Initial guess: phase durations (s, 4 values in PHASES order) and samples of the
    stride on times t (s, from its apex; stretched to span sum(durations)): q, qdot (n×4),
    tau (n, Nm), F_t (n, N), residual depth y_e (m); source names its origin."""

    durations: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    F_t: np.ndarray
    y_e: float = 0.0
    source: str = "user"


@dataclass
class StrideSolution:
    """An optimal stride.

    durations (s) per phase; t (s), phase (index into PHASES), q, qdot, tau (Nm), F_t, F_g (N)
    on the collocation grid (element boundaries and collocation points; the stance forces
    are NaN at element boundaries, where the algebraic F_t has no value); torque_t,
    torque: the piecewise-constant torque profile (element start times (s), values (Nm));
    y_e: residual depth (m);
    cost: the objective's unregularised value (N²m²s for effort, J for positive work);
    effort and positive_work of the stride; solver status, iterations and solve time (s).
    """

    objective: str
    h_des: float
    xdot_des: float
    terrain: str
    durations: np.ndarray
    t: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    F_t: np.ndarray
    F_g: np.ndarray
    torque_t: np.ndarray
    torque: np.ndarray
    y_e: float
    cost: float
    effort: float
    positive_work: float
    status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    guess_source: str
    resimulation_defect: float = math.nan
    resimulation_detail: dict = field(default_factory=dict)

    @property
    def period(self) -> float:
        """Stride duration, apex to apex (s)."""
        return float(np.sum(self.durations))

    @property
    def stance_time(self) -> float:
        """Δt_s = compression + restitution (s)."""
        return float(self.durations[1] + self.durations[2])

    @property
    def peak_torque(self) -> float:
        """max |τ| over the stride (Nm)."""
        return float(np.max(np.abs(self.torque)))

    @property
    def stride_length(self) -> float:
        """Forward displacement of the foothold per stride (m)."""
        return float(self.q[-1, 2] - self.q[0, 2])

    def torque_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """The optimal open-loop torque τ(t) (Nm), t (s) from the apex (piecewise constant)."""
        k = np.clip(np.searchsorted(self.torque_t, t, side="right") - 1, 0, len(self.torque) - 1)
        return self.torque[k]

    def save(self, path: str | Path) -> None:
        """Write the stride to a .npz file (arrays plus scalar fields)."""
        np.savez(path, objective=self.objective, terrain=self.terrain, h_des=self.h_des,
                 xdot_des=self.xdot_des, durations=self.durations, t=self.t,
                 phase=self.phase, q=self.q, qdot=self.qdot, tau=self.tau, F_t=self.F_t,
                 F_g=self.F_g, torque_t=self.torque_t, torque=self.torque, y_e=self.y_e,
                 cost=self.cost, effort=self.effort, positive_work=self.positive_work,
                 status=self.status, iterations=self.iterations,
                 solve_time_s=self.solve_time_s, resimulation_defect=self.resimulation_defect)


# --- generated functions ------------------------------------------------------------------

_FUNCTION_NAMES = ("dm_residual", "dm_points", "viscoplastic_force", "residual_depth")


def _load_functions() -> dict[str, ca.Function]:
    """The generated CasADi Functions this module needs, in their serialized (SX) form:
    IPOPT needs exact second derivatives, which the compiled externals do not provide, and
    SX Functions let the whole NLP be expanded to SX (fast evaluation)."""
    from monopod import functions
    return {name: functions.load_serialized(name) for name in _FUNCTION_NAMES}


# --- collocation ---------------------------------------------------------------------------

def _collocation(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Legendre points tau (with 0 prepended), derivative matrix C[j, r] = ℓ_j'(tau_r),
    end weights D[j] = ℓ_j(1), quadrature weights B[j] = ∫₀¹ ℓ_j."""
    tau = np.append(0.0, ca.collocation_points(degree, "legendre"))
    n = degree + 1
    C, D, B = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    for j in range(n):
        poly = np.poly1d([1.0])
        for r in range(n):
            if r != j:
                poly *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = poly(1.0)
        C[j] = np.polyder(poly)(tau)
        B[j] = np.polyint(poly)(1.0)
    return tau, C, D, B


def _rows(scale: np.ndarray, matrix: ca.MX) -> ca.MX:
    """Multiply row i of matrix by scale[i]."""
    return ca.mtimes(ca.diag(ca.DM(np.asarray(scale, dtype=float))), matrix)


@dataclass
class _Phase:
    """Decision variables and collocation expressions of one phase.

    nodes (nx × N+1) and points (nx × N d) are the scaled states at the element boundaries
    and at the collocation points; z (physical) and zdot_h (h · dz/dt, in scaled units)
    are the states and their polynomial derivatives at the collocation points; tau the
    torque there (Nm); power τγ̇ (W); start, end
    the physical boundary states; knot_range the phase's slice of the torque values;
    dynamics_defect, kinematic_defect the scaled collocation equations (= 0).
    """

    name: str
    n_elements: int
    scale: np.ndarray
    duration: ca.MX
    nodes: ca.MX
    points: ca.MX
    z: ca.MX | None = None
    zdot_h: ca.MX | None = None
    start: ca.MX | None = None
    end: ca.MX | None = None
    tau: ca.MX | None = None
    knot_range: tuple[int, int] = (0, 0)
    power: ca.MX | None = None
    dynamics_defect: ca.MX | None = None
    kinematic_defect: ca.MX | None = None


def _validate(robot, terrain, h_des, xdot_des, objective) -> None:
    if not isinstance(robot, DetailedModelParams):
        raise ValueError(f"robot = {robot!r} must be a DetailedModelParams (the DM)")
    if not isinstance(terrain, Terrain) or terrain.model not in ("hunt_crossley", "viscoplastic"):
        raise ValueError(f"terrain = {terrain!r} must be a compliant Terrain "
                         "(model 'hunt_crossley' or 'viscoplastic')")
    if not (isinstance(h_des, (int, float)) and math.isfinite(h_des)
            and robot.L < h_des <= robot.L + 0.5):
        raise ValueError(f"h_des = {h_des!r} m is outside its valid range "
                         f"({robot.L}, {robot.L + 0.5}] (apex above the leg length L)")
    if not (isinstance(xdot_des, (int, float)) and math.isfinite(xdot_des)
            and 0.0 <= xdot_des <= 3.0):
        raise ValueError(f"xdot_des = {xdot_des!r} m/s is outside its valid range [0, 3]")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective = {objective!r} must be one of {OBJECTIVES}")


class StrideProblem:
    """The transcribed OCP for one robot, terrain, target and objective; `solve(guess)`."""

    def __init__(self, robot: DetailedModelParams, terrain: Terrain, h_des: float,
                 xdot_des: float, objective: str = "effort",
                 settings: OcpSettings | None = None,
                 functions: dict[str, ca.Function] | None = None):
        _validate(robot, terrain, h_des, xdot_des, objective)
        self.robot, self.terrain = robot, terrain
        self.h_des, self.xdot_des, self.objective = float(h_des), float(xdot_des), objective
        self.settings = settings or OcpSettings()
        self.fn = functions or _load_functions()
        started = time.perf_counter()
        self._build()
        self.build_time_s = time.perf_counter() - started

    # --- transcription ---------------------------------------------------------------------

    def _phase(self, name: str, n_elements: int, scale: np.ndarray, t_bounds) -> _Phase:
        opti, d = self.opti, self.settings.degree
        nx = len(scale)
        duration = opti.variable()
        opti.subject_to(opti.bounded(t_bounds[0], duration, t_bounds[1]))
        ph = _Phase(name, n_elements, scale, duration, opti.variable(nx, n_elements + 1),
                    opti.variable(nx, n_elements * d))
        z, zdot_h = [], []
        for k in range(n_elements):
            P = ca.horzcat(ph.nodes[:, k], ph.points[:, k * d:(k + 1) * d])
            opti.subject_to(ph.nodes[:, k + 1] == ca.mtimes(P, ca.DM(self._D)))  # continuity
            zdot_h.append(ca.mtimes(P, ca.DM(self._C[:, 1:])))
            z.append(P[:, 1:])
        ph.z = _rows(scale, ca.horzcat(*z))
        ph.zdot_h = ca.horzcat(*zdot_h)
        ph.start, ph.end = _rows(scale, ph.nodes[:, 0]), _rows(scale, ph.nodes[:, -1])
        return ph

    def _build(self) -> None:
        s, r, t = self.settings, self.robot, self.terrain
        self.opti = opti = ca.Opti()
        self._tau_c, self._C, self._D, self._B = _collocation(s.degree)
        d = s.degree
        params = ca.DM(r.vector())
        terrain_vec = ca.DM([t.k_g, t.b_g, t.n])
        lam_c, y_e_prev = 1.0, 0.0          # Eq. (19), fresh terrain point (i = 1)
        lam_r = float(t.lambda_r(1))        # Eq. (20)
        # With λ_r = λ_c the two branches of (18) are one force law (Hunt–Crossley, y_e = 0):
        # the sign of ẏ_g then needs no constraint and recompressions inside the stance are
        # admitted. With λ_r > λ_c the branch matters: a single impact instance is enforced.
        self.plastic = lam_r > lam_c
        weight = (r.M + r.m_l) * r.g        # N, residual scale

        bounds = {"flight_down": (0.01, 0.6), "compression": (0.003, 0.2),
                  "restitution": (0.003, 0.2), "flight_up": (0.01, 0.6)}
        phases = []
        for name, n_el in zip(PHASES, s.elements):
            scale = _STANCE_SCALE if name in ("compression", "restitution") else _FLIGHT_SCALE
            phases.append(self._phase(name, int(n_el), scale, bounds[name]))
        self.phases = phases
        fd, comp, rest, fu = phases

        # Torque: one value per element (piecewise constant in time), |τ| ≤ τ_max.
        self.U = opti.variable(1, sum(p.n_elements for p in phases))
        opti.subject_to(opti.bounded(-1.0, self.U, 1.0))
        first = 0
        for ph in phases:
            ph.knot_range = (first, first + ph.n_elements)
            ph.tau = r.tau_max * ca.repmat(self.U[first:first + ph.n_elements], d, 1).reshape(
                (1, ph.n_elements * d))
            first += ph.n_elements

        self.x_foot = opti.variable()          # foothold (m)
        self.y_e_var = opti.variable()         # residual depth y_e^1 (scaled)
        y_e = _Y_E_SCALE * self.y_e_var
        opti.subject_to(self.y_e_var >= 0)

        residual = self.fn["dm_residual"]
        force = self.fn["viscoplastic_force"]
        res_scale = np.array([weight, r.tau_max, weight, weight])
        self.F_t_vars, self.F_g_expr = {}, {}

        for ph in phases:
            n = ph.n_elements * d
            h = ph.duration / ph.n_elements
            z = ph.z
            if ph.name in ("flight_down", "flight_up"):
                q, qdot = z[0:4, :], z[4:8, :]
                qddot = _rows(ph.scale[4:8], ph.zdot_h[4:8, :]) / h
                F_t = ca.MX.zeros(1, n)
                F_g = ca.MX.zeros(1, n)
                kin = ph.zdot_h[0:4, :] - h * _rows(1 / ph.scale[0:4], qdot)
                # foot above the ground (fresh ground ahead; the own crater after liftoff)
                if ph.name == "flight_down":
                    opti.subject_to(ph.points[3, :] >= 0)
                else:
                    opti.subject_to(z[3, :] + y_e >= 0)
            else:
                surface = y_e_prev if ph.name == "compression" else y_e
                lam = lam_c if ph.name == "compression" else lam_r
                y_ft = z[2, :] - surface
                q = ca.vertcat(z[0:2, :], ca.repmat(self.x_foot, 1, n), y_ft)
                qdot = ca.vertcat(z[3:5, :], ca.MX.zeros(1, n), z[5, :])
                acc = _rows(ph.scale[3:6], ph.zdot_h[3:6, :]) / h
                qddot = ca.vertcat(acc[0:2, :], ca.MX.zeros(1, n), acc[2, :])
                ft = opti.variable(1, n)
                self.F_t_vars[ph.name] = ft
                F_t = _FT_SCALE * ft
                F_g = force.map(n)(-y_ft, -z[5, :], surface, lam, terrain_vec)  # Eq. (18)
                kin = ph.zdot_h[0:3, :] - h * _rows(1 / ph.scale[0:3], z[3:6, :])
                # strictly inside the contact: y_g − y_e ≥ min_penetration (a simple bound)
                opti.subject_to(ph.points[2, :] <= -s.min_penetration / ph.scale[2])
                # Eq. (23), stick: |F_t| ≤ μ_s F_g
                opti.subject_to(F_t - t.mu_s * F_g <= 0)
                opti.subject_to(-F_t - t.mu_s * F_g <= 0)
                if self.plastic and ph.name == "compression":
                    opti.subject_to(ph.points[5, :] <= 0)  # ẏ_g ≥ 0
                elif self.plastic:
                    opti.subject_to(ph.points[5, :] >= 0)  # ẏ_g ≤ 0
            self.F_g_expr[ph.name] = F_g
            res = residual.map(n)(q, qdot, qddot, ph.tau, F_t, F_g, params)  # Eq. (26)
            # scaled collocation defects: dynamics (per weight / τ_max), kinematics (per scale)
            ph.dynamics_defect = ca.vec(_rows(1 / res_scale, res))
            ph.kinematic_defect = ca.vec(kin)
            opti.subject_to(ph.dynamics_defect == 0)
            opti.subject_to(ph.kinematic_defect == 0)
            ph.power = ph.tau * qdot[1, :]   # τ γ̇ (W)

        points = self.fn["dm_points"]
        # Apex at the start: body ẏ = 0, body y = h_des, body ẋ = ẋ_des; x_ft(0) = 0.
        x0 = fd.start
        body_pos, body_vel = points(x0[0:4], x0[4:8], params)[0:2]
        opti.subject_to(body_vel[1] == 0)
        opti.subject_to(body_pos[1] == self.h_des)
        opti.subject_to(body_vel[0] == self.xdot_des)
        opti.subject_to(x0[2] == 0)

        # Touchdown: y_ft = 0, ẏ_ft ≤ 0, ẋ_ft = 0 (no slip), foothold = x_ft.
        xe = fd.end
        opti.subject_to(xe[3] == 0)
        opti.subject_to(xe[7] <= 0)
        opti.subject_to(xe[6] == 0)
        opti.subject_to(self.x_foot == xe[2])
        cs = comp.start
        opti.subject_to(ca.vertcat(cs[0], cs[1], cs[3], cs[4], cs[5])
                        == ca.vertcat(xe[0], xe[1], xe[4], xe[5], xe[7]))
        opti.subject_to(cs[2] == y_e_prev)   # y_rel = y_ft + y_e^0 with y_ft = 0

        # Maximum compression: ẏ_g = 0 (Eq. (21)); y_e^1 from Eq. (22) (generated).
        ce, rs = comp.end, rest.start
        opti.subject_to(ce[5] == 0)
        y_cmax = -(ce[2] - y_e_prev)
        opti.subject_to(y_e == self.fn["residual_depth"](y_cmax, y_e_prev, lam_c, lam_r, t.n))
        opti.subject_to(ca.vertcat(rs[0], rs[1], rs[3], rs[4], rs[5])
                        == ca.vertcat(ce[0], ce[1], ce[3], ce[4], ce[5]))
        opti.subject_to(rs[2] - y_e == ce[2] - y_e_prev)   # y_ft continuous

        # Liftoff: y_g = y_e^1 (F_g = 0), ẏ_ft ≥ 0; foot still at the foothold.
        re, us = rest.end, fu.start
        opti.subject_to(re[2] == 0)
        opti.subject_to(re[5] >= 0)
        opti.subject_to(ca.vertcat(us[0], us[1], us[2], us[3], us[4], us[5], us[6], us[7])
                        == ca.vertcat(re[0], re[1], self.x_foot, re[2] - y_e, re[3], re[4],
                                      0, re[5]))

        # Periodicity: every state but x_ft returns to its apex value.
        ue = fu.end
        keep = [0, 1, 3, 4, 5, 6, 7]
        opti.subject_to(_rows(1 / _FLIGHT_SCALE[keep], ue[keep] - x0[keep]) == 0)

        # Objective by quadrature with the collocation weights B.
        B = ca.DM(self._B[1:])
        effort, work, slack_cost = 0, 0, 0
        self.slacks = {}
        for ph in phases:
            h = ph.duration / ph.n_elements
            w = ca.repmat(B, ph.n_elements, 1)   # (N d) column of weights
            effort += h * ca.mtimes(ph.tau ** 2, w)
            if self.objective == "positive_work":   # epigraph: s ≥ 0, s ≥ τγ̇
                slack = opti.variable(1, ph.n_elements * d)
                self.slacks[ph.name] = slack
                opti.subject_to(slack >= 0)
                opti.subject_to(_POWER_SCALE * slack - ph.power >= 0)
                slack_cost += h * ca.mtimes(_POWER_SCALE * slack, w)
            work += h * ca.mtimes(ca.fmax(ph.power, 0), w)   # evaluated, not optimised
        self.effort_expr, self.work_expr = effort, work
        if self.objective == "effort":
            opti.minimize(effort)
        else:
            opti.minimize(slack_cost + s.work_regularization * effort)

        expand = all(self.fn[name].class_name() in ("SXFunction", "MXFunction")
                     for name in _FUNCTION_NAMES)
        # MUMPS' own (permuting) scaling made each factorisation ~20x slower on this KKT
        # system; the variables and constraints are scaled by hand instead.
        opti.solver("ipopt", {"expand": expand, "print_time": False,
                              "detect_simple_bounds": True},
                    {"max_iter": s.max_iter, "tol": s.tol, "print_level": s.print_level,
                     "max_wall_time": s.max_wall_time_s, "sb": "yes",
                     "mumps_permuting_scaling": 0, "mumps_scaling": 0})

    # --- initial guess -----------------------------------------------------------------------

    def set_guess(self, guess: StrideGuess) -> None:
        """Interpolate a guess onto the mesh (states, torque knots, forces, durations)."""
        durations = np.asarray(guess.durations, dtype=float)
        if durations.shape != (4,) or np.any(durations <= 0):
            raise ValueError(f"guess.durations = {durations!r} must be 4 positive values (s)")
        opti, d = self.opti, self.settings.degree
        edges = np.concatenate([[0.0], np.cumsum(durations)])
        span = guess.t[-1] - guess.t[0]
        t_guess = (guess.t - guess.t[0]) * edges[-1] / span  # stretch to the guess' period

        def sample(arr, times):
            arr = np.atleast_2d(np.asarray(arr, dtype=float).T).T
            return np.column_stack([np.interp(times, t_guess, arr[:, i])
                                    for i in range(arr.shape[1])])

        y_e = float(guess.y_e)
        opti.set_initial(self.y_e_var, y_e / _Y_E_SCALE)
        knot_times = []
        for p, ph in enumerate(self.phases):
            n = ph.n_elements
            h = durations[p] / n
            t_nodes = edges[p] + h * np.arange(n + 1)
            t_pts = np.concatenate([edges[p] + h * (k + self._tau_c[1:]) for k in range(n)])
            opti.set_initial(ph.duration, durations[p])
            for var, times in ((ph.nodes, t_nodes), (ph.points, t_pts)):
                q, qd = sample(guess.q, times), sample(guess.qdot, times)
                if ph.name in ("flight_down", "flight_up"):
                    z = np.hstack([q, qd])
                else:
                    surface = 0.0 if ph.name == "compression" else y_e
                    y_rel = np.minimum(q[:, 3] + surface, -2 * self.settings.min_penetration)
                    z = np.column_stack([q[:, 0], q[:, 1], y_rel, qd[:, 0], qd[:, 1], qd[:, 3]])
                opti.set_initial(var, (z / ph.scale).T)
            if ph.name in self.F_t_vars:
                opti.set_initial(self.F_t_vars[ph.name], sample(guess.F_t, t_pts).T / _FT_SCALE)
                if ph.name == "compression":
                    opti.set_initial(self.x_foot, float(sample(guess.q, [edges[1]])[0, 2]))
            if ph.name in self.slacks:
                power = sample(guess.tau, t_pts)[:, 0] * sample(guess.qdot, t_pts)[:, 1]
                opti.set_initial(self.slacks[ph.name],
                                 np.maximum(power, 0.0)[None, :] / _POWER_SCALE)
            knot_times.append(t_nodes[:-1] + 0.5 * h)   # element mid-points
        knots = sample(guess.tau, np.concatenate(knot_times))[:, 0]
        opti.set_initial(self.U, np.clip(knots / self.robot.tau_max, -1, 1)[None, :])
        self.guess_source = guess.source

    # --- solve -------------------------------------------------------------------------------

    def solve(self, guess: StrideGuess) -> StrideSolution:
        """Solve from `guess`; raise OcpFailed unless IPOPT reports success."""
        self.set_guess(guess)
        started = time.perf_counter()
        try:
            sol = self.opti.solve()
            values, stats = sol.value, sol.stats()
        except RuntimeError as err:
            elapsed = time.perf_counter() - started
            try:
                stats = self.opti.stats()
            except RuntimeError:   # the solver never started (e.g. evaluation error)
                stats = {}
            status = str(stats.get("return_status", "error"))
            iterations = int(stats.get("iter_count", 0))
            try:
                partial = self._extract(self.opti.debug.value, status, iterations, elapsed)
            except RuntimeError:
                partial = None
            raise OcpFailed(f"IPOPT failed ({status}) after {iterations} iterations, "
                            f"{elapsed:.2f} s, objective {self.objective} on "
                            f"{self.terrain.name} (h_des {self.h_des} m, xdot_des "
                            f"{self.xdot_des} m/s, guess {self.guess_source})", status,
                            iterations, elapsed, partial) from err
        elapsed = time.perf_counter() - started
        status = str(stats["return_status"])
        iterations = int(stats["iter_count"])
        result = self._extract(values, status, iterations, elapsed)
        if status not in SUCCESS_STATUSES:
            raise OcpFailed(f"IPOPT returned {status} after {iterations} iterations",
                            status, iterations, elapsed, result)
        return result

    def defects_at_guess(self, guess: StrideGuess) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per phase, the scaled (dynamics, kinematics) collocation defects of `guess`
        interpolated onto the mesh (a consistency check of the transcription)."""
        self.set_guess(guess)
        initial = self.opti.initial()
        return {ph.name: (np.asarray(self.opti.value(ph.dynamics_defect, initial)).ravel(),
                          np.asarray(self.opti.value(ph.kinematic_defect, initial)).ravel())
                for ph in self.phases}

    def _extract(self, value, status: str, iterations: int, elapsed: float) -> StrideSolution:
        """Physical trajectories on the collocation grid from a (possibly partial) iterate."""
        d = self.settings.degree
        durations = np.array([float(value(ph.duration)) for ph in self.phases])
        edges = np.concatenate([[0.0], np.cumsum(durations)])
        y_e = float(value(_Y_E_SCALE * self.y_e_var))
        x_foot = float(value(self.x_foot))
        tau_knots = self.robot.tau_max * np.asarray(value(self.U)).ravel()
        ts, phs, qs, qds, taus, fts, fgs, knot_t = [], [], [], [], [], [], [], []
        for p, ph in enumerate(self.phases):
            n = ph.n_elements
            h = durations[p] / n
            nodes = np.asarray(value(ph.nodes)).reshape(len(ph.scale), n + 1) * ph.scale[:, None]
            pts = np.asarray(value(ph.points)).reshape(len(ph.scale), n * d) * ph.scale[:, None]
            tau_pts = np.atleast_1d(np.asarray(value(ph.tau)).ravel())
            knot_t.append(edges[p] + h * np.arange(n))
            i0 = ph.knot_range[0]
            if ph.name in self.F_t_vars:
                ft = _FT_SCALE * np.asarray(value(self.F_t_vars[ph.name])).ravel()
                fg = np.asarray(value(self.F_g_expr[ph.name])).ravel()
            else:
                ft = fg = np.zeros(n * d)
            for k in range(n):
                for j in range(d + 1):
                    if j == 0:
                        zz, tt = nodes[:, k], edges[p] + k * h
                        tq = tau_knots[i0 + k]
                        ftv = fgv = math.nan if ph.name in self.F_t_vars else 0.0
                    else:
                        c = k * d + j - 1
                        zz, tt, tq = pts[:, c], edges[p] + (k + self._tau_c[j]) * h, tau_pts[c]
                        ftv, fgv = ft[c], fg[c]
                    q, qd = self._physical_state(ph.name, zz, x_foot, y_e)
                    ts.append(tt), phs.append(p), qs.append(q), qds.append(qd)
                    taus.append(tq), fts.append(ftv), fgs.append(fgv)
        # the stride's final apex state
        q, qd = self._physical_state("flight_up", nodes[:, -1], x_foot, y_e)
        ts.append(edges[-1]), phs.append(3), qs.append(q), qds.append(qd)
        taus.append(tau_knots[-1]), fts.append(0.0), fgs.append(0.0)
        effort = float(value(self.effort_expr))
        work = float(value(self.work_expr))
        return StrideSolution(
            objective=self.objective, h_des=self.h_des, xdot_des=self.xdot_des,
            terrain=self.terrain.name, durations=durations, t=np.array(ts),
            phase=np.array(phs), q=np.array(qs), qdot=np.array(qds), tau=np.array(taus),
            F_t=np.array(fts), F_g=np.array(fgs), torque_t=np.concatenate(knot_t),
            torque=tau_knots, y_e=y_e, cost=effort if self.objective == "effort" else work,
            effort=effort, positive_work=work, status=status, iterations=iterations,
            solve_time_s=elapsed, build_time_s=self.build_time_s,
            guess_source=getattr(self, "guess_source", "unknown"))

    @staticmethod
    def _physical_state(phase: str, z: np.ndarray, x_foot: float, y_e: float):
        """(q, q̇) from a phase's state vector (stance: y_ft = y_rel − surface, ẋ_ft = 0)."""
        if phase in ("flight_down", "flight_up"):
            return z[0:4].copy(), z[4:8].copy()
        surface = 0.0 if phase == "compression" else y_e
        return (np.array([z[0], z[1], x_foot, z[2] - surface]),
                np.array([z[3], z[4], 0.0, z[5]]))


def crude_guess(robot: DetailedModelParams, h_des: float, xdot_des: float) -> StrideGuess:
    """A deliberately crude guess: the robot frozen at its apex pose (l = L, γ = 0, foot
    below the hip) moving forward at ẋ_des, zero torque, nominal phase durations
    (flights 0.1 s, stance halves π/2 √(M/k) each)."""
    half_stance = 0.5 * math.pi * math.sqrt(robot.M / robot.k)
    durations = np.array([0.1, half_stance, half_stance, 0.1])
    t = np.linspace(0.0, durations.sum(), 50)
    q = np.column_stack([np.full_like(t, robot.L), np.zeros_like(t), xdot_des * t,
                         np.full_like(t, h_des - robot.L)])
    qdot = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.full_like(t, xdot_des),
                            np.zeros_like(t)])
    return StrideGuess(durations, t, q, qdot, np.zeros_like(t), np.zeros_like(t), 0.0, "crude")


# --- strides from the simulator: warm start, x-MP-II costs, re-simulation ------------------

@dataclass
class SimulatedStride:
    """One apex → apex stride cut from a simulation (times relative to its first apex).

    guess: the stride as an OCP initial guess; effort (N²m²s) and positive_work (J) of its
    torque; peak_torque (Nm); stance_time (s); apex_height (m), apex_speed (m/s) at its
    start; slip_duration (s) after touchdown; recompressions in its stance; t, q, qdot,
    tau, body_pos for plots.
    """

    guess: StrideGuess
    effort: float
    positive_work: float
    peak_torque: float
    stance_time: float
    apex_height: float
    apex_speed: float
    slip_duration: float
    recompressions: int
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    body_pos: np.ndarray


def stride_from_simulation(result, source: str, which: int = -1) -> SimulatedStride:
    """Cut the apex → apex stride number `which` (default the last complete one) out of a
    SimResult; it must contain exactly one touchdown and one foot-off (no rebound). With
    recompressions (several maximum compressions) the last one bounds the guess's
    compression phase."""
    apexes = result.events_of("apex")
    strides = []
    for start, end in zip(apexes[:-1], apexes[1:]):
        inner = [e for e in result.events if start.t < e.t < end.t]
        kinds = [e.kind for e in inner]
        if (kinds.count("touchdown") == 1 and kinds.count("max_compression") >= 1
                and kinds.count("foot_off") == 1):
            strides.append((start, end, inner))
    if not strides:
        raise ValueError(f"result has no apex-to-apex stride with a single stance "
                         f"(status {result.status!r}, {len(apexes)} apexes)")
    apex, end, inner = strides[which]
    a, b = apex.t, end.t
    times = lambda kind: [e.t - a for e in inner if e.kind == kind]
    inside = (result.t >= a) & (result.t <= b)
    t = result.t[inside] - a
    t, keep = np.unique(t, return_index=True)  # events duplicate sample times
    sel = lambda arr: arr[inside][keep]
    q, qdot, tau, F_t = sel(result.q), sel(result.qdot), sel(result.tau), sel(result.F_t)
    t_td, t_mc, t_lo = times("touchdown")[0], times("max_compression")[-1], times("foot_off")[0]
    recompressions = len(times("recompression"))
    sticks = times("slip_to_stick")
    durations = np.array([t_td, t_mc - t_td, t_lo - t_mc, (b - a) - t_lo])
    guess = StrideGuess(durations, t, q, qdot, tau, F_t, 0.0, source)
    guess.y_e = float(max(-q[np.searchsorted(t, t_lo) - 1, 3], 0.0))
    return SimulatedStride(
        guess=guess, effort=float(np.trapezoid(tau ** 2, t)),
        positive_work=float(np.trapezoid(np.maximum(tau * qdot[:, 1], 0.0), t)),
        peak_torque=float(np.max(np.abs(tau))), stance_time=float(t_lo - t_td),
        apex_height=float(apex.info["height"]), apex_speed=float(apex.info["speed"]),
        slip_duration=float(sticks[0] - t_td) if sticks and sticks[0] > t_td else 0.0,
        recompressions=recompressions, t=t, q=q, qdot=qdot, tau=tau, body_pos=sel(result.body_pos))


def xmp2_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                xdot_des: float, duration_s: float = 4.0,
                energy_model: str = "approximate") -> SimulatedStride:
    """x-MP-II's steady stride: simulate from an apex at the targets for duration_s and cut
    the last complete stride (fine output grid, 0.2 ms in flight, for the cost quadrature).
    energy_model: XMP2Controller's ('approximate' = Table 2's (45)-(46), or 'full')."""
    from monopod.controllers.base import Targets
    from monopod.controllers.xmp2 import XMP2Controller
    from monopod.sim import SimOptions, flight_state, simulate
    result = simulate(robot, terrain, XMP2Controller(robot, energy_model=energy_model),
                      flight_state(robot, h_des, xdot_des), duration_s,
                      Targets(h_des, xdot_des), SimOptions(dt_flight=2e-4, n_grid=100))
    try:
        return stride_from_simulation(result, "xmp2")
    except ValueError as exc:
        raise WarmStartError(f"no x-MP-II stride on {terrain.name} at h_des {h_des} m, "
                             f"xdot_des {xdot_des} m/s: {exc}") from None


def resimulate(solution: StrideSolution, robot: DetailedModelParams,
               terrain: Terrain) -> tuple[float, dict]:
    """Apply the optimal torque open-loop in the hybrid simulator (monopod.sim) from
    the stride's apex state for one period; return the end-state defect
    ‖(q, q̇)_sim − (q, q̇)_ocp‖_∞ (SI: m, rad, m/s, rad/s) and details (per-component
    defect, event counts, the simulation result)."""
    from monopod.controllers.base import Targets
    from monopod.controllers.pd import OpenLoopController
    from monopod.sim import DMState, simulate
    result = simulate(robot, terrain, OpenLoopController(solution.torque_t, solution.torque),
                      DMState(tuple(solution.q[0]), tuple(solution.qdot[0])),
                      solution.period, Targets(robot.L, 0.0))   # targets: unused open loop
    x_sim = np.concatenate([result.q[-1], result.qdot[-1]])
    x_ocp = np.concatenate([solution.q[-1], solution.qdot[-1]])
    defect = x_sim - x_ocp
    kinds = [e.kind for e in result.events]
    detail = {"defect": dict(zip(("l", "gamma", "x_ft", "y_ft", "l_dot", "gamma_dot",
                                  "x_ft_dot", "y_ft_dot"), map(float, defect))),
              "events": {k: kinds.count(k) for k in ("touchdown", "max_compression",
                                                       "recompression", "foot_off",
                                                       "stick_to_slip", "slip_to_stick")},
              "result": result}
    return float(np.max(np.abs(defect))), detail


# --- the study entry points ----------------------------------------------------------------

def solve_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float, xdot_des: float,
                 objective: str = "effort", guess: "str | StrideGuess" = "xmp2",
                 settings: OcpSettings | None = None, resimulate_check: bool = True,
                 functions: dict[str, ca.Function] | None = None) -> StrideSolution:
    """Solve the periodic-stride OCP and re-simulate the result open-loop.

    guess: 'xmp2' (x-MP-II's simulated steady stride), 'crude' (crude_guess) or a
    StrideGuess. Raises OcpFailed when IPOPT does not succeed, ResimulationFailed (an
    OcpFailed) when resimulate_check and the open-loop replay misses the stride by more
    than settings.max_resimulation_defect, ValueError on bad input. The returned solution
    carries resimulation_defect (see resimulate).
    """
    problem = StrideProblem(robot, terrain, h_des, xdot_des, objective, settings, functions)
    if isinstance(guess, str):
        if guess == "xmp2":
            guess = xmp2_stride(robot, terrain, h_des, xdot_des).guess
        elif guess == "crude":
            guess = crude_guess(robot, h_des, xdot_des)
        else:
            raise ValueError(f"guess = {guess!r} must be 'xmp2', 'crude' or a StrideGuess")
    elif not isinstance(guess, StrideGuess):
        raise ValueError(f"guess = {guess!r} must be 'xmp2', 'crude' or a StrideGuess")
    solution = problem.solve(guess)
    if resimulate_check:
        check_resimulation(solution, robot, terrain, problem.settings.max_resimulation_defect)
    return solution


def check_resimulation(solution: StrideSolution, robot: DetailedModelParams,
                       terrain: Terrain, tolerance: float) -> None:
    """Re-simulate `solution` (resimulate) and store its defect and details on it; raise
    ResimulationFailed when the replay fails, ends early, or leaves a defect > tolerance
    (SI, max |Δ(q, q̇)|)."""
    from monopod.results import SimulationError
    try:
        defect, detail = resimulate(solution, robot, terrain)
    except SimulationError as exc:
        raise ResimulationFailed(f"the open-loop re-simulation failed: {exc}", solution,
                                 math.inf, tolerance) from exc
    solution.resimulation_defect = defect
    solution.resimulation_detail = {k: v for k, v in detail.items() if k != "result"}
    status = detail["result"].status
    if status != "complete":
        raise ResimulationFailed(f"the open-loop re-simulation ended early ({status})",
                                 solution, math.inf, tolerance, detail["events"])
    if not defect <= tolerance:
        raise ResimulationFailed(
            f"re-simulation defect {defect:.2e} exceeds max_resimulation_defect "
            f"{tolerance:.1e} (IPOPT {solution.status}, objective {solution.objective} on "
            f"{solution.terrain})", solution, defect, tolerance, detail["events"])


def body_height(q: np.ndarray, qdot: np.ndarray, robot: DetailedModelParams) -> np.ndarray:
    """Body (hip) height y (m) of each row of q, from the generated dm_points (Eq. (25))."""
    from monopod import functions
    points = functions.load("dm_points").map(len(q))
    return np.asarray(points(q.T, qdot.T, robot.vector())[0])[1]


def draw_optimal(axes, solution: StrideSolution, robot: DetailedModelParams, **style) -> None:
    """An optimal stride on three axes: hip torque (Nm, piecewise constant), leg angle (deg),
    body height (m) against time from the apex (s); style: matplotlib keywords."""
    t_step = np.append(solution.torque_t, solution.period)
    axes[0].step(t_step, np.append(solution.torque, solution.torque[-1]), where="post", **style)
    axes[1].plot(solution.t, np.degrees(solution.q[:, 1]), **style)
    axes[2].plot(solution.t, body_height(solution.q, solution.qdot, robot), **style)


def draw_simulated(axes, stride: SimulatedStride, **style) -> None:
    """A simulated stride on the three axes of draw_optimal."""
    axes[0].plot(stride.t, stride.tau, **style)
    axes[1].plot(stride.t, np.degrees(stride.q[:, 1]), **style)
    axes[2].plot(stride.t, stride.body_pos[:, 1], **style)


def plot_comparison(solution: StrideSolution, reference: SimulatedStride | None,
                    robot: DetailedModelParams, path: str | Path,
                    reference_label: str = "x-MP-II") -> None:
    """Torque, leg angle and body height over one stride (apex to apex): the optimum and,
    if given, a simulated reference stride."""
    from monopod.plotting import _save, plt
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    draw_optimal(axes, solution, robot, label=f"optimal ({solution.objective})")
    if reference is not None:
        draw_simulated(axes, reference, label=reference_label)
    edges = np.cumsum(solution.durations)[:-1]
    for ax in axes:
        for e in edges:
            ax.axvline(e, color="0.7", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("hip torque τ (Nm)")
    axes[1].set_ylabel("leg angle γ (deg)")
    axes[2].set_ylabel("body height y (m)")
    axes[2].set_xlabel("time from apex (s)")
    axes[0].set_title(f"{solution.terrain}: h_des = {solution.h_des} m, "
                      f"ẋ_des = {solution.xdot_des} m/s (grey: touchdown, max. "
                      "compression, liftoff of the optimum)", fontsize=9)
    _save(fig, Path(path))


def cli_optimize(args) -> int:
    """`monopod optimize`: args with terrain (Terrain or name), h_des, xdot_des, objective,
    out (.npz or None), plot (.png or None). Prints the result; returns 0, or 1 on failure."""
    from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
    terrain = args.terrain
    if isinstance(terrain, str):
        if terrain not in TABLE3_TERRAINS:
            raise ValueError(f"terrain = {terrain!r} must be one of {sorted(TABLE3_TERRAINS)}")
        terrain = TABLE3_TERRAINS[terrain]
    robot = TABLE4_ROBOT
    _validate(robot, terrain, args.h_des, args.xdot_des, args.objective)
    try:
        reference = xmp2_stride(robot, terrain, args.h_des, args.xdot_des)
        solution = solve_stride(robot, terrain, args.h_des, args.xdot_des, args.objective,
                                reference.guess)
    except (OcpFailed, WarmStartError) as exc:
        print(f"optimize: FAILED: {exc}")
        return 1
    xmp2_cost = reference.effort if args.objective == "effort" else reference.positive_work
    unit = "N^2 m^2 s" if args.objective == "effort" else "J"
    print(f"terrain {terrain.name}, h_des {args.h_des} m, xdot_des {args.xdot_des} m/s, "
          f"objective {args.objective}")
    print(f"  optimal cost {solution.cost:.4g} {unit}; x-MP-II {xmp2_cost:.4g} {unit} "
          f"(ratio {xmp2_cost / solution.cost:.3g}; x-MP-II's stride: apex "
          f"{reference.apex_height:.4f} m, speed {reference.apex_speed:.3f} m/s)")
    print(f"  peak torque {solution.peak_torque:.3f} Nm, stance {solution.stance_time:.4f} s, "
          f"period {solution.period:.4f} s, stride {solution.stride_length:.4f} m")
    print(f"  IPOPT {solution.status}, {solution.iterations} iterations, "
          f"{solution.solve_time_s:.2f} s; re-simulation defect "
          f"{solution.resimulation_defect:.2e} (max |Δ(q, q̇)|, SI)")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        solution.save(args.out)
        print(f"  wrote {args.out}")
    if args.plot:
        plot_comparison(solution, reference, robot, args.plot)
        print(f"  wrote {args.plot}")
    return 0
