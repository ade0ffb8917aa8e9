"""Direct collocation of a StrideProblem with CasADi Opti, solved by IPOPT.

- Each phase has N elements of Legendre–Gauss collocation of degree d on the implicit
  dynamics of the generated `dm_residual` (H q̈ + V − T = 0, Eqs. (26), (A.1)–(A.3)):
  states are polynomials per element through the element's start and its d collocation
  points, q̈ is the derivative of the q̇ polynomial, so H is never inverted. The
  coefficients (derivatives at the collocation points, the end-of-element value, the
  quadrature weights) are casadi.collocation_coeff's. Legendre points are interior, so the
  ground force y_g^n (Hessian ~ y_g^{n−2}) is never evaluated at the contact boundaries
  where y_g = 0.
- Stance: F_t is an algebraic unknown at each collocation point; the vertical state is
  y_rel (monopod.ocp.layout), kept ≤ −min_penetration at collocation points by a simple
  bound IPOPT keeps strictly feasible, so the force law (18) is never evaluated outside
  contact.
- Torque: one value per collocation element (|τ| ≤ τ_max as simple bounds). The simulator
  reproduces such a profile exactly (its torque is constant between events), so the
  re-simulation tests the transcription, not an interpolation.
- Scaling: every decision variable is dimensionless (physical = nominal scale × variable);
  kinematic defects are in units of the state scale, dynamic residuals in units of the
  robot's weight (N) or τ_max (Nm).
- Objectives by quadrature with the collocation weights (exact for τ² on a constant τ).
  positive_work by an epigraph slack s ≥ 0, s ≥ τγ̇ at each collocation point with ∫s dt
  minimised: at the optimum s = max(τγ̇, 0) exactly, with smooth constraints and no
  complementarity.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from monopod.functions import load_serialized
from monopod.ocp.layout import FLIGHT, LAYOUTS, STANCE, dm_state, phase_state
from monopod.ocp.problem import (FLIGHT_PHASES, PHASE_DURATION_BOUNDS, PHASES,
                                 STANCE_PHASES, SUCCESS_STATUSES, StrideProblem)
from monopod.ocp.solution import OcpFailed, StrideGuess, StrideSolution

FT_SCALE = 50.0
"""Nominal scale of the stance's horizontal ground force F_t (N)."""
POWER_SCALE = 10.0
"""Nominal scale of the hip power τγ̇ and its epigraph slack (W)."""
Y_E_SCALE = 0.01
"""Nominal scale of the residual depth y_e (m)."""

FUNCTION_NAMES = ("dm_residual", "dm_points", "viscoplastic_force", "residual_depth")
"""The generated functions the transcription evaluates."""


def load_functions() -> dict[str, ca.Function]:
    """The generated CasADi Functions of FUNCTION_NAMES in their serialized (SX) form.

    IPOPT needs exact second derivatives, which the compiled externals do not provide, and
    SX Functions let the whole NLP be expanded to SX (fast evaluation).

    Returns
    -------
    dict
        Function name → casadi.Function.
    """
    return {name: load_serialized(name) for name in FUNCTION_NAMES}


@dataclass(frozen=True)
class CollocationScheme:
    """Legendre collocation of one degree (casadi.collocation_coeff).

    Attributes
    ----------
    points : numpy.ndarray
        The d collocation points in (0, 1).
    derivative : casadi.DM
        (d+1) × d: h · dP/dt at the collocation points = Z @ derivative, with
        Z = [z_start, z_1 … z_d] an element's states.
    end : casadi.DM
        (d+1) × 1: the element's end state Z @ end.
    weights : casadi.DM
        d × 1: quadrature weights, ∫ over the element = h · (f(points) @ weights).
    """

    points: np.ndarray
    derivative: ca.DM
    end: ca.DM
    weights: ca.DM

    @classmethod
    def legendre(cls, degree: int) -> CollocationScheme:
        """The scheme of Legendre points of `degree`."""
        points = ca.collocation_points(degree, "legendre")
        derivative, end, weights = ca.collocation_coeff(points)
        return cls(np.array(points, dtype=float), derivative, end, weights)


def _scale_rows(scale: np.ndarray, matrix: ca.MX) -> ca.MX:
    """Multiply row i of matrix by scale[i]."""
    return ca.mtimes(ca.diag(ca.DM(np.asarray(scale, dtype=float))), matrix)


@dataclass
class PhaseMesh:
    """Decision variables and collocation expressions of one phase.

    Attributes
    ----------
    name : str
        The phase (one of PHASES).
    n_elements : int
        Collocation elements.
    duration : casadi.MX
        The phase's free duration (s).
    nodes, points : casadi.MX
        Scaled states at the element boundaries (nx × N+1) and at the collocation points
        (nx × N d).
    z, zdot_h : casadi.MX
        Physical states at the collocation points and h · dz/dt there (scaled units).
    start, end : casadi.MX
        The physical boundary states.
    tau : casadi.MX
        Torque at the collocation points (Nm).
    knot_range : tuple of int
        The phase's slice of the piecewise-constant torque values.
    power : casadi.MX
        τγ̇ at the collocation points (W).
    force_t, force_g : casadi.MX
        Ground forces at the collocation points (N); zero in flight.
    force_t_var : casadi.MX or None
        The stance's scaled F_t decision variables.
    slack : casadi.MX or None
        The positive-work epigraph slack (scaled by POWER_SCALE).
    dynamics_defect, kinematic_defect : casadi.MX
        The scaled collocation equations (= 0).
    """

    name: str
    n_elements: int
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
    force_t: ca.MX | None = None
    force_g: ca.MX | None = None
    force_t_var: ca.MX | None = None
    slack: ca.MX | None = None
    dynamics_defect: ca.MX | None = None
    kinematic_defect: ca.MX | None = None

    @property
    def layout(self):
        """The phase's StateLayout."""
        return LAYOUTS[self.name]

    @property
    def scale(self) -> np.ndarray:
        """Nominal scales of the phase's states (SI)."""
        return self.layout.scale

    @property
    def is_stance(self) -> bool:
        """True for compression and restitution."""
        return self.name in STANCE_PHASES


class DirectCollocation:
    """The NLP of a StrideProblem by direct collocation; `solve(guess)`.

    Parameters
    ----------
    problem : StrideProblem
        The problem to transcribe.
    functions : dict, optional
        The generated Functions of FUNCTION_NAMES (default load_functions()); pass them to
        avoid reloading when many problems are built.
    """

    def __init__(self, problem: StrideProblem, functions: dict[str, ca.Function] | None = None):
        self.problem = problem
        self.settings = problem.settings
        self.fn = functions or load_functions()
        self.guess_source = "unknown"
        started = time.perf_counter()
        self.opti = ca.Opti()
        self.scheme = CollocationScheme.legendre(self.settings.degree)
        self._add_variables()
        self._add_dynamics()
        self._add_boundary_conditions()
        self._add_periodicity()
        self._add_objective()
        self._configure_solver()
        self.build_time_s = time.perf_counter() - started

    # --- variables ---------------------------------------------------------------------

    def _add_variables(self) -> None:
        """Durations, states at nodes and collocation points, torque knots, foothold,
        residual depth, stance forces and epigraph slacks, with their simple bounds."""
        opti, s, d = self.opti, self.settings, self.settings.degree
        self.phases = []
        for name, n_elements in zip(PHASES, s.elements):
            n_elements, nx = int(n_elements), LAYOUTS[name].size
            shortest, longest = PHASE_DURATION_BOUNDS[name]
            duration = opti.variable()
            opti.subject_to(opti.bounded(shortest, duration, longest))
            self.phases.append(PhaseMesh(name, n_elements, duration,
                                         opti.variable(nx, n_elements + 1),
                                         opti.variable(nx, n_elements * d)))
        # Torque: one value per element (piecewise constant in time), |τ| ≤ τ_max.
        self.U = opti.variable(1, sum(ph.n_elements for ph in self.phases))
        opti.subject_to(opti.bounded(-1.0, self.U, 1.0))
        self.x_foot = opti.variable()          # foothold (m)
        self.y_e_var = opti.variable()         # residual depth y_e^1 (scaled)
        self.y_e = Y_E_SCALE * self.y_e_var
        opti.subject_to(self.y_e_var >= 0)
        for ph in self.phases:
            if ph.is_stance:
                ph.force_t_var = opti.variable(1, ph.n_elements * d)
        if self.problem.objective == "positive_work":
            for ph in self.phases:
                ph.slack = opti.variable(1, ph.n_elements * d)

    # --- dynamics ----------------------------------------------------------------------

    def _add_dynamics(self) -> None:
        """Continuity between elements, the collocation equations of (26) and the path
        constraints of each phase (foot above ground, contact, friction cone)."""
        for ph in self.phases:
            self._add_continuity(ph)
        first = 0
        for ph in self.phases:
            ph.knot_range = (first, first + ph.n_elements)
            first += ph.n_elements
            ph.tau = self.problem.robot.tau_max * ca.repmat(
                self.U[ph.knot_range[0]:ph.knot_range[1]], self.settings.degree, 1).reshape(
                (1, ph.n_elements * self.settings.degree))
        for ph in self.phases:
            self._add_phase_dynamics(ph)

    def _add_continuity(self, ph: PhaseMesh) -> None:
        """Element polynomials: continuity at the element ends; z and h·ż at the points."""
        d, scheme = self.settings.degree, self.scheme
        z, zdot_h = [], []
        for k in range(ph.n_elements):
            element = ca.horzcat(ph.nodes[:, k], ph.points[:, k * d:(k + 1) * d])
            self.opti.subject_to(ph.nodes[:, k + 1] == ca.mtimes(element, scheme.end))
            zdot_h.append(ca.mtimes(element, scheme.derivative))
            z.append(element[:, 1:])
        ph.z = _scale_rows(ph.scale, ca.horzcat(*z))
        ph.zdot_h = ca.horzcat(*zdot_h)
        ph.start, ph.end = _scale_rows(ph.scale, ph.nodes[:, 0]), _scale_rows(ph.scale,
                                                                              ph.nodes[:, -1])

    def _add_phase_dynamics(self, ph: PhaseMesh) -> None:
        """The implicit DM (26) at the collocation points, kinematics, path constraints."""
        opti, p, r, s = self.opti, self.problem, self.problem.robot, self.settings
        n = ph.n_elements * s.degree
        h = ph.duration / ph.n_elements
        z, layout = ph.z, ph.layout
        if not ph.is_stance:
            q, qdot = z[layout.positions, :], z[layout.rates, :]
            qddot = _scale_rows(ph.scale[layout.rates], ph.zdot_h[layout.rates, :]) / h
            ph.force_t = ca.MX.zeros(1, n)
            ph.force_g = ca.MX.zeros(1, n)
            rates = qdot
            # foot above the ground (fresh ground ahead; the own crater after liftoff)
            if ph.name == "flight_down":
                opti.subject_to(ph.points[FLIGHT.index("y_ft"), :] >= 0)
            else:
                opti.subject_to(z[FLIGHT.index("y_ft"), :] + self.y_e >= 0)
        else:
            surface = p.surface(ph.name, self.y_e)
            y_ft = z[STANCE.index("y_rel"), :] - surface
            q = ca.vertcat(STANCE.select(z, "l", "gamma"), ca.repmat(self.x_foot, 1, n), y_ft)
            qdot = ca.vertcat(STANCE.select(z, "l_dot", "gamma_dot"), ca.MX.zeros(1, n),
                              z[STANCE.index("y_rel_dot"), :])
            acc = _scale_rows(ph.scale[layout.rates], ph.zdot_h[layout.rates, :]) / h
            qddot = ca.vertcat(acc[0:2, :], ca.MX.zeros(1, n), acc[2, :])  # l̈ γ̈, 0, ÿ_ft
            ph.force_t = FT_SCALE * ph.force_t_var
            ph.force_g = self.fn["viscoplastic_force"].map(n)(       # Eq. (18)
                -y_ft, -z[STANCE.index("y_rel_dot"), :], surface, p.lambda_of(ph.name),
                ca.DM([p.terrain.k_g, p.terrain.b_g, p.terrain.n]))
            rates = z[layout.rates, :]
            y_rel_points = ph.points[STANCE.index("y_rel"), :]
            # strictly inside the contact: y_g − y_e ≥ min_penetration (a simple bound)
            opti.subject_to(y_rel_points <= -s.min_penetration / ph.scale[STANCE.index("y_rel")])
            # Eq. (23), stick: |F_t| ≤ μ_s F_g
            opti.subject_to(ph.force_t - p.terrain.mu_s * ph.force_g <= 0)
            opti.subject_to(-ph.force_t - p.terrain.mu_s * ph.force_g <= 0)
            y_rel_dot_points = ph.points[STANCE.index("y_rel_dot"), :]
            if p.plastic and ph.name == "compression":
                opti.subject_to(y_rel_dot_points <= 0)  # ẏ_g ≥ 0
            elif p.plastic:
                opti.subject_to(y_rel_dot_points >= 0)  # ẏ_g ≤ 0
        kin = ph.zdot_h[layout.positions, :] - h * _scale_rows(1 / ph.scale[layout.positions],
                                                               rates)
        res = self.fn["dm_residual"].map(n)(q, qdot, qddot, ph.tau, ph.force_t, ph.force_g,
                                            ca.DM(r.vector()))  # Eq. (26)
        # scaled collocation defects: dynamics (per weight / τ_max), kinematics (per scale)
        res_scale = np.array([p.weight, r.tau_max, p.weight, p.weight])
        ph.dynamics_defect = ca.vec(_scale_rows(1 / res_scale, res))
        ph.kinematic_defect = ca.vec(kin)
        opti.subject_to(ph.dynamics_defect == 0)
        opti.subject_to(ph.kinematic_defect == 0)
        ph.power = ph.tau * qdot[1, :]   # τ γ̇ (W)

    # --- boundary conditions and periodicity -------------------------------------------

    def _add_boundary_conditions(self) -> None:
        """Apex targets, touchdown, maximum compression (21)–(22), liftoff."""
        opti, p = self.opti, self.problem
        fd, comp, rest, fu = self.phases
        y_e, y_e_prev = self.y_e, p.y_e_previous
        legs = ("l", "gamma", "l_dot", "gamma_dot")

        # Apex at the start: body ẏ = 0, body y = h_des, body ẋ = ẋ_des; x_ft(0) = 0.
        apex = FLIGHT.named(fd.start)
        body_pos, body_vel = self.fn["dm_points"](
            fd.start[FLIGHT.positions], fd.start[FLIGHT.rates], ca.DM(p.robot.vector()))[0:2]
        opti.subject_to(body_vel[1] == 0)
        opti.subject_to(body_pos[1] == p.h_des)
        opti.subject_to(body_vel[0] == p.xdot_des)
        opti.subject_to(apex["x_ft"] == 0)

        # Touchdown: y_ft = 0, ẏ_ft ≤ 0, ẋ_ft = 0 (no slip), foothold = x_ft.
        td, cs = FLIGHT.named(fd.end), STANCE.named(comp.start)
        opti.subject_to(td["y_ft"] == 0)
        opti.subject_to(td["y_ft_dot"] <= 0)
        opti.subject_to(td["x_ft_dot"] == 0)
        opti.subject_to(self.x_foot == td["x_ft"])
        opti.subject_to(ca.vertcat(*(cs[k] for k in legs), cs["y_rel_dot"])
                        == ca.vertcat(*(td[k] for k in legs), td["y_ft_dot"]))
        opti.subject_to(cs["y_rel"] == y_e_prev)   # y_rel = y_ft + y_e^0 with y_ft = 0

        # Maximum compression: ẏ_g = 0 (Eq. (21)); y_e^1 from Eq. (22) (generated).
        ce, rs = STANCE.named(comp.end), STANCE.named(rest.start)
        opti.subject_to(ce["y_rel_dot"] == 0)
        y_cmax = -(ce["y_rel"] - y_e_prev)
        opti.subject_to(y_e == self.fn["residual_depth"](y_cmax, y_e_prev, p.lambda_c,
                                                         p.lambda_r, p.terrain.n))
        same = legs + ("y_rel_dot",)
        opti.subject_to(ca.vertcat(*(rs[k] for k in same)) == ca.vertcat(*(ce[k] for k in same)))
        opti.subject_to(rs["y_rel"] - y_e == ce["y_rel"] - y_e_prev)   # y_ft continuous

        # Liftoff: y_g = y_e^1 (F_g = 0), ẏ_ft ≥ 0; foot still at the foothold.
        lo, us = STANCE.named(rest.end), FLIGHT.named(fu.start)
        opti.subject_to(lo["y_rel"] == 0)
        opti.subject_to(lo["y_rel_dot"] >= 0)
        after = {"l": lo["l"], "gamma": lo["gamma"], "x_ft": self.x_foot,
                 "y_ft": lo["y_rel"] - y_e, "l_dot": lo["l_dot"],
                 "gamma_dot": lo["gamma_dot"], "x_ft_dot": 0, "y_ft_dot": lo["y_rel_dot"]}
        opti.subject_to(ca.vertcat(*(us[k] for k in FLIGHT.names))
                        == ca.vertcat(*(after[k] for k in FLIGHT.names)))

    def _add_periodicity(self) -> None:
        """Every state but x_ft returns to its apex value (scaled by the state scales)."""
        start, end = self.phases[0].start, self.phases[-1].end
        keep = FLIGHT.indices(*(k for k in FLIGHT.names if k != "x_ft"))
        self.opti.subject_to(_scale_rows(1 / FLIGHT.scale[keep], end[keep] - start[keep]) == 0)

    # --- objective and solver ----------------------------------------------------------

    def _add_objective(self) -> None:
        """Effort or positive work (epigraph) by quadrature with the collocation weights."""
        opti, p = self.opti, self.problem
        effort, work, slack_cost = 0, 0, 0
        for ph in self.phases:
            h = ph.duration / ph.n_elements
            w = ca.repmat(self.scheme.weights, ph.n_elements, 1)   # (N d) column of weights
            effort += h * ca.mtimes(ph.tau ** 2, w)
            if ph.slack is not None:   # epigraph: s ≥ 0, s ≥ τγ̇
                opti.subject_to(ph.slack >= 0)
                opti.subject_to(POWER_SCALE * ph.slack - ph.power >= 0)
                slack_cost += h * ca.mtimes(POWER_SCALE * ph.slack, w)
            work += h * ca.mtimes(ca.fmax(ph.power, 0), w)   # evaluated, not optimised
        self.effort_expr, self.work_expr, self.slack_cost_expr = effort, work, slack_cost
        if p.objective == "effort":
            opti.minimize(effort)
        else:
            opti.minimize(slack_cost + self.settings.work_regularization * effort)

    def _configure_solver(self) -> None:
        """IPOPT with MUMPS; the NLP expanded to SX when every Function is SX or MX."""
        s = self.settings
        expand = all(self.fn[name].class_name() in ("SXFunction", "MXFunction")
                     for name in FUNCTION_NAMES)
        # MUMPS' own (permuting) scaling made each factorisation ~20x slower on this KKT
        # system; the variables and constraints are scaled by hand instead.
        self.opti.solver("ipopt", {"expand": expand, "print_time": False,
                                   "detect_simple_bounds": True},
                         {"max_iter": s.max_iter, "tol": s.tol, "print_level": s.print_level,
                          "max_wall_time": s.max_wall_time_s, "sb": "yes",
                          "mumps_permuting_scaling": 0, "mumps_scaling": 0})

    # --- initial guess -----------------------------------------------------------------

    def set_guess(self, guess: StrideGuess) -> None:
        """Interpolate a guess onto the mesh (states, torque knots, forces, durations).

        Parameters
        ----------
        guess : StrideGuess
            The guess; its samples are stretched to span sum(guess.durations) (s).
        """
        durations = np.asarray(guess.durations, dtype=float)
        if durations.shape != (4,) or np.any(durations <= 0):
            raise ValueError(f"guess.durations = {durations!r} must be 4 positive values (s)")
        opti, p = self.opti, self.problem
        edges = np.concatenate([[0.0], np.cumsum(durations)])
        span = guess.t[-1] - guess.t[0]
        t_guess = (guess.t - guess.t[0]) * edges[-1] / span  # stretch to the guess' period

        def sample(arr, times):
            arr = np.atleast_2d(np.asarray(arr, dtype=float).T).T
            return np.column_stack([np.interp(times, t_guess, arr[:, i])
                                    for i in range(arr.shape[1])])

        y_e = float(guess.y_e)
        opti.set_initial(self.y_e_var, y_e / Y_E_SCALE)
        knot_times = []
        y_rel = STANCE.index("y_rel")
        for i, ph in enumerate(self.phases):
            n = ph.n_elements
            h = durations[i] / n
            t_nodes = edges[i] + h * np.arange(n + 1)
            t_pts = np.concatenate([edges[i] + h * (k + self.scheme.points) for k in range(n)])
            opti.set_initial(ph.duration, durations[i])
            for var, times in ((ph.nodes, t_nodes), (ph.points, t_pts)):
                z = phase_state(ph.name, sample(guess.q, times), sample(guess.qdot, times),
                                p.surface(ph.name, y_e))
                if ph.is_stance:
                    z[:, y_rel] = np.minimum(z[:, y_rel], -2 * self.settings.min_penetration)
                opti.set_initial(var, (z / ph.scale).T)
            if ph.is_stance:
                opti.set_initial(ph.force_t_var, sample(guess.F_t, t_pts).T / FT_SCALE)
                if ph.name == "compression":
                    opti.set_initial(self.x_foot, float(sample(guess.q, [edges[1]])[0, 2]))
            if ph.slack is not None:
                power = sample(guess.tau, t_pts)[:, 0] * sample(guess.qdot, t_pts)[:, 1]
                opti.set_initial(ph.slack, np.maximum(power, 0.0)[None, :] / POWER_SCALE)
            knot_times.append(t_nodes[:-1] + 0.5 * h)   # element mid-points
        knots = sample(guess.tau, np.concatenate(knot_times))[:, 0]
        opti.set_initial(self.U, np.clip(knots / p.robot.tau_max, -1, 1)[None, :])
        self.guess_source = guess.source

    # --- solve -------------------------------------------------------------------------

    def solve(self, guess: StrideGuess) -> StrideSolution:
        """Solve from `guess`.

        Parameters
        ----------
        guess : StrideGuess
            The initial guess.

        Returns
        -------
        StrideSolution
            The optimum (not yet re-simulated).

        Raises
        ------
        OcpFailed
            IPOPT did not report success (status, iterations, the last iterate attached).
        """
        self.set_guess(guess)
        p = self.problem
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
                partial = self.extract(self.opti.debug.value, status, iterations, elapsed)
            except RuntimeError:
                partial = None
            raise OcpFailed(f"IPOPT failed ({status}) after {iterations} iterations, "
                            f"{elapsed:.2f} s, objective {p.objective} on "
                            f"{p.terrain.name} (h_des {p.h_des} m, xdot_des "
                            f"{p.xdot_des} m/s, guess {self.guess_source})", status,
                            iterations, elapsed, partial) from err
        elapsed = time.perf_counter() - started
        status = str(stats["return_status"])
        iterations = int(stats["iter_count"])
        result = self.extract(values, status, iterations, elapsed)
        if status not in SUCCESS_STATUSES:
            raise OcpFailed(f"IPOPT returned {status} after {iterations} iterations",
                            status, iterations, elapsed, result)
        return result

    def defects_at_guess(self, guess: StrideGuess) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Scaled collocation defects of a guess interpolated onto the mesh.

        Parameters
        ----------
        guess : StrideGuess
            A trajectory (e.g. a simulated one, to check the transcription).

        Returns
        -------
        dict
            Phase name → (dynamics defects in units of the weight / τ_max, kinematic
            defects in units of the state scales).
        """
        self.set_guess(guess)
        initial = self.opti.initial()
        return {ph.name: (np.asarray(self.opti.value(ph.dynamics_defect, initial)).ravel(),
                          np.asarray(self.opti.value(ph.kinematic_defect, initial)).ravel())
                for ph in self.phases}

    def extract(self, value, status: str, iterations: int, elapsed: float) -> StrideSolution:
        """Physical trajectories on the collocation grid from a (possibly partial) iterate.

        Parameters
        ----------
        value : callable
            Evaluates an expression at the iterate (OptiSol.value or opti.debug.value).
        status : str
            IPOPT's return status.
        iterations : int
            IPOPT iterations.
        elapsed : float
            IPOPT's wall time (s).

        Returns
        -------
        StrideSolution
        """
        p, d = self.problem, self.settings.degree
        durations = np.array([float(value(ph.duration)) for ph in self.phases])
        edges = np.concatenate([[0.0], np.cumsum(durations)])
        y_e = float(value(self.y_e))
        x_foot = float(value(self.x_foot))
        tau_knots = p.robot.tau_max * np.asarray(value(self.U)).ravel()
        ts, phs, qs, qds, taus, fts, fgs, knot_t = [], [], [], [], [], [], [], []
        for i, ph in enumerate(self.phases):
            n, nx = ph.n_elements, ph.layout.size
            h = durations[i] / n
            surface = p.surface(ph.name, y_e)
            nodes = np.asarray(value(ph.nodes)).reshape(nx, n + 1) * ph.scale[:, None]
            pts = np.asarray(value(ph.points)).reshape(nx, n * d) * ph.scale[:, None]
            tau_pts = np.atleast_1d(np.asarray(value(ph.tau)).ravel())
            knot_t.append(edges[i] + h * np.arange(n))
            i0 = ph.knot_range[0]
            if ph.is_stance:
                ft = FT_SCALE * np.asarray(value(ph.force_t_var)).ravel()
                fg = np.asarray(value(ph.force_g)).ravel()
            else:
                ft = fg = np.zeros(n * d)
            for k in range(n):
                for j in range(d + 1):
                    if j == 0:
                        zz, tt = nodes[:, k], edges[i] + k * h
                        tq = tau_knots[i0 + k]
                        ftv = fgv = math.nan if ph.is_stance else 0.0
                    else:
                        c = k * d + j - 1
                        zz, tt = pts[:, c], edges[i] + (k + self.scheme.points[j - 1]) * h
                        tq, ftv, fgv = tau_pts[c], ft[c], fg[c]
                    q, qd = dm_state(ph.name, zz, x_foot, surface)
                    ts.append(tt), phs.append(i), qs.append(q), qds.append(qd)
                    taus.append(tq), fts.append(ftv), fgs.append(fgv)
        # the stride's final apex state
        q, qd = dm_state(FLIGHT_PHASES[-1], nodes[:, -1], x_foot, y_e)
        ts.append(edges[-1]), phs.append(len(PHASES) - 1), qs.append(q), qds.append(qd)
        taus.append(tau_knots[-1]), fts.append(0.0), fgs.append(0.0)
        effort = float(value(self.effort_expr))
        work = float(value(self.work_expr))
        return StrideSolution(
            objective=p.objective, h_des=p.h_des, xdot_des=p.xdot_des,
            terrain=p.terrain.name, durations=durations, t=np.array(ts),
            phase=np.array(phs), q=np.array(qs), qdot=np.array(qds), tau=np.array(taus),
            F_t=np.array(fts), F_g=np.array(fgs), torque_t=np.concatenate(knot_t),
            torque=tau_knots, y_e=y_e, cost=effort if p.objective == "effort" else work,
            effort=effort, positive_work=work, status=status, iterations=iterations,
            solve_time_s=elapsed, build_time_s=self.build_time_s,
            guess_source=self.guess_source)
