"""Direct collocation of the stride OCP with CasADi Opti (solved by IPOPT in monopod.ocp.solver).

- Each phase has N elements of Legendre–Gauss collocation of degree d on the implicit
  dynamics of the generated `dm_residual` (H q̈ + V − T = 0, Eqs. (26), (A.1)–(A.3)):
  states are polynomials per element through the element's start and its d collocation
  points, q̈ is the derivative of the q̇ polynomial, so H is never inverted. The
  coefficients (derivatives at the collocation points, the end-of-element value, the
  quadrature weights) are casadi.collocation_coeff's. Legendre points are interior, so the
  ground force y_g^n (Hessian ~ y_g^{n−2}) is never evaluated at the contact boundaries
  where y_g = 0.
- Stance: while the foot sticks, F_t is an algebraic unknown at each collocation point
  inside the static cone |F_t| ≤ μ_s F_g (Eq. (23)); while it slides (slip allowed),
  F_t = −σ μ_c F_g with the sliding direction σ = ±1 fixed for the phase and σ ẋ_ft ≥ 0.
  The vertical state is y_rel (monopod.ocp.layout), kept ≤ −min_penetration at
  collocation points by a simple bound IPOPT keeps strictly feasible, so the force law (18)
  is never evaluated outside contact.
- Problem data (targets, terrain k_g, b_g, n, μ_s, μ_c, λ_r, σ) are Opti parameters: the
  NLP of one structure (robot, mesh, objective, phases, plastic or not) is built once per
  thread (_NLP_CACHE, at most NLP_CACHE_SIZE of them) and re-solved for any data, so
  CasADi's solver construction (about 1 s: the SX expansion and the Lagrangian's Hessian)
  is paid once, not per solve. Per thread, because an Opti holds its initial values and
  parameters: two threads solving one structure at once would overwrite each other's.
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

import time
from dataclasses import dataclass
from itertools import pairwise

import casadi as ca
import numpy as np

from monopod.functions import PerThread, load_serialized
from monopod.ocp.design import RobotDesign
from monopod.ocp.layout import FLIGHT, STANCE, layout_of
from monopod.ocp.problem import (
    PER_METRE_OBJECTIVES,
    WORK_OBJECTIVES,
    StrideProblem,
    duration_bounds,
    impact_instance,
    is_stance,
    on_compression_branch,
)
from monopod.terrain import CONTACT_RADIUS_M

FT_SCALE = 50.0
"""Nominal scale of the stance's horizontal ground force F_t (N)."""
POWER_SCALE = 10.0
"""Nominal scale of the hip power τγ̇ and its epigraph slack (W)."""
Y_E_SCALE = 0.01
"""Nominal scale of the residual depth y_e (m)."""

IPOPT_OPTIONS = {"linear_solver": "mumps", "sb": "yes",
                 # MUMPS' own (permuting) scaling made each factorisation ~20x slower on this
                 # KKT system; the variables and constraints are scaled by hand instead.
                 "mumps_permuting_scaling": 0, "mumps_scaling": 0}
"""IPOPT options of every solve (besides OcpSettings' limits): exact Hessian (IPOPT's
default), the MUMPS linear solver."""

FUNCTION_NAMES = ("dm_residual", "dm_points", "viscoplastic_force", "residual_depth")
"""The generated functions the transcription evaluates."""


def solver_description() -> str:
    """How the NLP is solved: the linear solver and how IPOPT's callbacks are evaluated."""
    return ("IPOPT (exact Hessian) with the MUMPS linear solver; callbacks (objective, "
            "constraints, their Jacobian and the Lagrangian's Hessian, all by CasADi's AD) "
            "evaluated on CasADi's SX virtual machine (the NLP expanded to SX), not compiled "
            "(no jit, no generated C)")


_FUNCTIONS = PerThread()


def load_functions() -> dict[str, ca.Function]:
    """The generated CasADi Functions of FUNCTION_NAMES in their serialized (SX) form, the
    same dict at every call in one thread.

    IPOPT needs exact second derivatives, which the compiled externals do not provide, and
    SX Functions let the whole NLP be expanded to SX (fast evaluation).

    Returns
    -------
    dict
        Function name → casadi.Function.
    """
    return _FUNCTIONS.get("functions", lambda: {name: load_serialized(name)
                                                for name in FUNCTION_NAMES})


@dataclass(frozen=True)
class CollocationScheme:
    """Legendre collocation of one degree (casadi.collocation_coeff).

    Parameters
    ----------
    points, derivative, end, weights :
        As the attributes.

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


def scale_rows(scale: np.ndarray, matrix: ca.MX) -> ca.MX:
    """Row i of matrix (CasADi) times scale[i]."""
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
        The stick phases' scaled F_t decision variables.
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
        return layout_of(self.name)

    @property
    def scale(self) -> np.ndarray:
        """Nominal scales of the phase's states (SI)."""
        return self.layout.scale

    @property
    def is_stance(self) -> bool:
        """True for every phase with the foot on the ground."""
        return is_stance(self.name)

    @property
    def sticks(self) -> bool:
        """True when the foot sticks at the foothold (every stance phase but the slip)."""
        return self.is_stance and self.name != "slip"


PARAMETERS = ("h_des", "xdot_des", "k_g", "b_g", "n", "mu_s", "mu_c", "lambda_r",
              "slip_direction")
"""The Opti parameters of a CollocationNLP: targets (m, m/s), terrain (N/m^n, Ns/m^{n+1},
-, -, -, λ_r^i of every impact instance) and the slip direction σ (±1)."""
TERRAIN_PARAMETERS = PARAMETERS[2:]
"""The parameters one stride's mesh reads (terrain and slip direction)."""
NLP_CACHE_SIZE = 16
"""Structures whose NLP (and IPOPT solver) each thread keeps for re-use."""


class StrideMesh:
    """One stride's decision variables and collocation constraints inside an Opti: phases,
    torque, foothold, residual depth; the dynamics (26), the contact events; its costs.

    Parameters
    ----------
    opti : casadi.Opti
        The NLP it belongs to.
    robot : DetailedModelParams
        The robot (its parameters are constants of the NLP unless robot_vector is given;
        τ_max and the residuals' weight scale are always its own).
    settings : OcpSettings
        Mesh settings.
    objective : str
        One of problem.OBJECTIVES (those of positive work add the epigraph slacks).
    phases : tuple of str
        The phase sequence (PHASES or SLIP_PHASES).
    plastic : bool
        One impact instance per stance (sign constraints on ẏ_g), for λ_r > λ_c.
    functions : dict
        The generated Functions of FUNCTION_NAMES.
    param : dict
        Expressions of TERRAIN_PARAMETERS (the stride's terrain and slip direction).
    scheme : CollocationScheme
        The collocation coefficients.
    landing : None, 'own' or (casadi.MX, casadi.MX)
        The ground the stride lands on (crater memory, Eq. (19)): None, fresh ground
        (y_e^0 = 0, λ_c = 1); 'own', its own crater, a periodic hop in place at the limit of
        the impact sequence (λ_c = λ_r = λ_r^∞, the crater depth y_e that repeating this
        stride's peak depth y_c digs from fresh ground: λ_r^∞ (y_c − y_e)^n = y_c^n, Eqs.
        (21)-(22) telescoped); or (y_e^{prev}, λ_c): the crater an earlier stride left
        (its residual depth, m, and its λ_r).
    robot_vector : casadi.MX, optional
        The generated functions' robot parameters (design.RobotDesign.vector, some of them
        decision variables); default the robot's own, as constants.

    Attributes
    ----------
    start, end : casadi.MX
        The physical flight state (FLIGHT layout) at the stride's first and last apex.
    effort_expr, work_expr, slack_cost_expr : casadi.MX
        ∫τ² dt (N² m² s), ∫max(τγ̇, 0) dt (J), ∫ s dt of the epigraph slack (J).
    """

    def __init__(self, opti, robot, settings, objective: str, phases: tuple[str, ...],
                 plastic: bool, functions: dict[str, ca.Function], param: dict, scheme,
                 landing=None, robot_vector: ca.MX | None = None):
        self.opti, self.robot, self.settings, self.objective = opti, robot, settings, objective
        self.robot_vector = ca.DM(robot.vector()) if robot_vector is None else robot_vector
        self.phase_names, self.plastic, self.fn = phases, plastic, functions
        self.param, self.scheme, self.landing = param, scheme, landing
        self._add_variables()
        self._add_dynamics()
        self._add_contact_events()
        self._add_costs()
        self.start, self.end = self.phases[0].start, self.phases[-1].end

    def phase(self, name: str) -> PhaseMesh:
        """The PhaseMesh called `name`."""
        return self.phases[self.phase_names.index(name)]

    def elements_of(self, name: str) -> int:
        """Collocation elements of a phase."""
        if name == "slip" or name.startswith("unloading"):
            return int(self.settings.slip_elements)
        base = "compression" if name.startswith("recompression") else name
        return int(self.settings.elements[("flight_down", "compression", "restitution",
                                           "flight_up").index(base)])

    def instance(self, name: str) -> int:
        """The impact instance i of a stance phase (Eq. (19))."""
        return impact_instance(self.phase_names, name)

    @property
    def landing_depth(self):
        """Depth (m) of the surface the foot lands on: 0 on fresh ground, else the crater's
        residual depth."""
        if self.landing is None:
            return 0.0
        return self.y_e_list[0] if self.landing == "own" else self.landing[0]

    @property
    def landing_lambda(self):
        """λ_c of the touchdown's impact instance (Eq. (19)): 1 on fresh ground, else the
        crater's λ_r."""
        if self.landing is None:
            return 1.0
        return self.param["lambda_r"][0] if self.landing == "own" else self.landing[1]

    def crater_index(self, name: str) -> int:
        """Which crater a stance phase measures from: 0 for the surface the foot lands on
        (the compression branch of instance 1), else k for the crater of impact instance k
        (i − 1 on the compression branch of instance i, i on its restitution)."""
        i = self.instance(name)
        return i - 1 if on_compression_branch(name) else i

    def surface(self, name: str):
        """The equilibrium surface's depth (m) a stance phase measures y_rel from: y_e^{i−1}
        on the compression branch of instance i (landing_depth for i = 1), y_e^i on its
        restitution."""
        k = self.crater_index(name)
        return self.landing_depth if k == 0 else self.y_e_list[k - 1]

    def lam(self, name: str):
        """λ of (18) in a stance phase: λ_c^i = λ_r^{i−1} (landing_lambda for i = 1) on the
        compression branch, λ_r^i on the restitution branch (Eqs. (19)-(20))."""
        k = self.crater_index(name)
        return self.landing_lambda if k == 0 else self.param["lambda_r"][k - 1]

    # --- variables ---------------------------------------------------------------------

    def _add_variables(self) -> None:
        """Durations, states at nodes and collocation points, torque knots, foothold,
        residual depth, stick forces and epigraph slacks, with their simple bounds."""
        opti, d = self.opti, self.settings.degree
        self.phases = []
        for name in self.phase_names:
            n_elements, nx = self.elements_of(name), layout_of(name).size
            shortest, longest = duration_bounds(name)
            duration = opti.variable()
            opti.subject_to(opti.bounded(shortest, duration, longest))
            self.phases.append(PhaseMesh(name, n_elements, duration,
                                         opti.variable(nx, n_elements + 1),
                                         opti.variable(nx, n_elements * d)))
        # Torque: one value per element (piecewise constant in time), |τ| ≤ τ_max.
        self.U = opti.variable(1, sum(ph.n_elements for ph in self.phases))
        opti.subject_to(opti.bounded(-1.0, self.U, 1.0))
        self.x_foot = opti.variable()          # foothold (m)
        self.impacts = 1 + sum(n.startswith("recompression") for n in self.phase_names)
        self.y_e_var = opti.variable(self.impacts)   # residual depths y_e^i (scaled)
        self.y_e_list = [Y_E_SCALE * self.y_e_var[i] for i in range(self.impacts)]
        self.y_e = self.y_e_list[-1]           # the crater the foot leaves
        opti.subject_to(self.y_e_var >= 0)
        for ph in self.phases:
            if ph.sticks:
                ph.force_t_var = opti.variable(1, ph.n_elements * d)
        if self.objective in WORK_OBJECTIVES:
            for ph in self.phases:
                ph.slack = opti.variable(1, ph.n_elements * d)

    # --- dynamics ----------------------------------------------------------------------

    def _add_dynamics(self) -> None:
        """Continuity between elements, the collocation equations of (26) and the path
        constraints of each phase (foot above ground, contact, friction)."""
        d = self.settings.degree
        for ph in self.phases:
            self._add_continuity(ph)
        first = 0
        for ph in self.phases:
            ph.knot_range = (first, first + ph.n_elements)
            first += ph.n_elements
            ph.tau = self.robot.tau_max * ca.repmat(
                self.U[ph.knot_range[0]:ph.knot_range[1]], d, 1).reshape((1, ph.n_elements * d))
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
        ph.z = scale_rows(ph.scale, ca.horzcat(*z))
        ph.zdot_h = ca.horzcat(*zdot_h)
        ph.start = scale_rows(ph.scale, ph.nodes[:, 0])
        ph.end = scale_rows(ph.scale, ph.nodes[:, -1])

    def _dm_rows(self, ph: PhaseMesh, n: int):
        """q, q̇, q̈ (4 × n each) of the DM at a phase's collocation points."""
        layout, z, h = ph.layout, ph.z, ph.duration / ph.n_elements
        acc = scale_rows(ph.scale[layout.rates], ph.zdot_h[layout.rates, :]) / h
        row = {name: z[i, :] for i, name in enumerate(layout.names)}
        row.update({f"{name}_ddot": acc[i, :] for i, name in enumerate(layout.coordinates)})
        zeros = ca.MX.zeros(1, n)
        if "x_ft" not in row:                       # the foot sticks at the foothold
            row.update(x_ft=ca.repmat(self.x_foot, 1, n), x_ft_dot=zeros, x_ft_ddot=zeros)
        if "y_rel" in row:                          # height from the equilibrium surface
            row.update(y_ft=row["y_rel"] - self.surface(ph.name), y_ft_dot=row["y_rel_dot"],
                       y_ft_ddot=row["y_rel_ddot"])
        names = ("l", "gamma", "x_ft", "y_ft")
        return tuple(ca.vertcat(*(row[f"{k}{suffix}"] for k in names))
                     for suffix in ("", "_dot", "_ddot"))

    def _add_phase_dynamics(self, ph: PhaseMesh) -> None:
        """The implicit DM (26) at the collocation points, kinematics, path constraints."""
        opti, r, s, p = self.opti, self.robot, self.settings, self.param
        n = ph.n_elements * s.degree
        h = ph.duration / ph.n_elements
        layout = ph.layout
        q, qdot, qddot = self._dm_rows(ph, n)
        if not ph.is_stance:
            ph.force_t = ca.MX.zeros(1, n)
            ph.force_g = ca.MX.zeros(1, n)
            # foot above the surface it lands on (flight_down) or leaves (flight_up), in
            # units of the y_ft scale: y_ft + depth >= 0
            iy = FLIGHT.index("y_ft")
            depth = self.landing_depth if ph.name == "flight_down" else self.y_e
            opti.subject_to(ph.points[iy, :] + depth / ph.scale[iy] >= 0)
        else:
            ph.force_g = self.fn["viscoplastic_force"].map(n)(       # Eq. (18)
                -q[3, :], -qdot[3, :], self.surface(ph.name), self.lam(ph.name),
                ca.vertcat(p["k_g"], p["b_g"], p["n"]))
            iy = layout.index("y_rel")
            # strictly inside the contact: y_g − y_e ≥ min_penetration (a simple bound)
            opti.subject_to(ph.points[iy, :] <= -s.min_penetration / ph.scale[iy])
            if ph.sticks:   # Eq. (23), stick: |F_t| ≤ μ_s F_g
                ph.force_t = FT_SCALE * ph.force_t_var
                opti.subject_to(ph.force_t - p["mu_s"] * ph.force_g <= 0)
                opti.subject_to(-ph.force_t - p["mu_s"] * ph.force_g <= 0)
            else:           # Eq. (23), slip: Coulomb friction against the sliding direction σ
                ph.force_t = -p["slip_direction"] * p["mu_c"] * ph.force_g
                opti.subject_to(p["slip_direction"] * qdot[2, :] >= 0)
            rate = ph.points[layout.index("y_rel_dot"), :]
            if self.plastic and on_compression_branch(ph.name):
                opti.subject_to(rate <= 0)  # ẏ_g ≥ 0
            elif self.plastic:
                opti.subject_to(rate >= 0)  # ẏ_g ≤ 0
        kin = ph.zdot_h[layout.positions, :] - h * scale_rows(1 / ph.scale[layout.positions],
                                                               ph.z[layout.rates, :])
        res = self.fn["dm_residual"].map(n)(q, qdot, qddot, ph.tau, ph.force_t, ph.force_g,
                                            self.robot_vector)  # Eq. (26)
        # scaled collocation defects: dynamics (per weight / τ_max), kinematics (per scale)
        weight = (r.M + r.m_l) * r.g
        res_scale = np.array([weight, r.tau_max, weight, weight])
        ph.dynamics_defect = ca.vec(scale_rows(1 / res_scale, res))
        ph.kinematic_defect = ca.vec(kin)
        opti.subject_to(ph.dynamics_defect == 0)
        opti.subject_to(ph.kinematic_defect == 0)
        ph.power = ph.tau * qdot[1, :]   # τ γ̇ (W)

    # --- boundary conditions and periodicity -------------------------------------------

    def _add_contact_events(self) -> None:
        """Touchdown, the end of the slide, maximum compressions (21)–(22), the ends of the
        unloadings, liftoff."""
        opti, p = self.opti, self.param
        fd, fu = self.phases[0], self.phases[-1]
        first_stance = self.phases[1]
        comp, rest = self.phase("compression"), self.phase("restitution")
        y_e = self.y_e
        legs = ("l", "gamma", "l_dot", "gamma_dot")

        # Touchdown: y_ft = −y_e^0 (0 on fresh ground), ẏ_ft ≤ 0; without slip ẋ_ft = 0 and
        # the foothold is x_ft.
        td, cs = FLIGHT.named(fd.end), first_stance.layout.named(first_stance.start)
        opti.subject_to(td["y_ft"] + self.landing_depth == 0)
        opti.subject_to(td["y_ft_dot"] <= 0)
        if first_stance.sticks:
            opti.subject_to(td["x_ft_dot"] == 0)
            opti.subject_to(self.x_foot == td["x_ft"])
            same = legs
        else:
            opti.subject_to(p["slip_direction"] * td["x_ft_dot"] >= 0)
            same = (*legs, "x_ft", "x_ft_dot")
        opti.subject_to(ca.vertcat(*(cs[k] for k in same), cs["y_rel_dot"])
                        == ca.vertcat(*(td[k] for k in same), td["y_ft_dot"]))
        opti.subject_to(cs["y_rel"] == 0.0)   # y_rel = y_ft + y_e^0 = 0 at touchdown

        if not first_stance.sticks:
            # End of the slide: ẋ_ft = 0, the foot sticks where it stopped.
            se, ss = first_stance.layout.named(first_stance.end), STANCE.named(comp.start)
            opti.subject_to(se["x_ft_dot"] == 0)
            opti.subject_to(self.x_foot == se["x_ft"])
            kept = (*legs, "y_rel", "y_rel_dot")
            opti.subject_to(ca.vertcat(*(ss[k] for k in kept))
                            == ca.vertcat(*(se[k] for k in kept)))

        stuck = [ph for ph in self.phases if ph.sticks]
        for before, after in pairwise(stuck):
            end, start = STANCE.named(before.end), STANCE.named(after.start)
            if on_compression_branch(before.name):
                # Maximum compression of instance i: ẏ_g = 0 (Eq. (21)); y_e^i from
                # Eq. (22) (generated), on top of y_e^{i−1} with λ_c^i, λ_r^i.
                i, below = self.instance(before.name), self.surface(before.name)
                opti.subject_to(end["y_rel_dot"] == 0)
                y_cmax = below - end["y_rel"]
                if self.landing == "own":   # the limit crater of this peak, from fresh ground
                    opti.subject_to(self.y_e_list[0] == self.fn["residual_depth"](
                        y_cmax, 0.0, 1.0, p["lambda_r"][0], p["n"]))
                else:
                    opti.subject_to(self.y_e_list[i - 1] == self.fn["residual_depth"](
                        y_cmax, below, self.lam(before.name), p["lambda_r"][i - 1], p["n"]))
            else:
                # End of an unloading: ẏ_g = 0, the foot pushes down again (recompression).
                opti.subject_to(end["y_rel_dot"] == 0)
            same = (*legs, "y_rel_dot")
            opti.subject_to(ca.vertcat(*(start[k] for k in same))
                            == ca.vertcat(*(end[k] for k in same)))
            opti.subject_to(start["y_rel"] - self.surface(after.name)   # y_ft continuous
                            == end["y_rel"] - self.surface(before.name))

        # Liftoff: y_g = y_e of the last instance (F_g = 0), ẏ_ft ≥ 0; foot at the foothold.
        lo, us = STANCE.named(rest.end), FLIGHT.named(fu.start)
        opti.subject_to(lo["y_rel"] == 0)
        opti.subject_to(lo["y_rel_dot"] >= 0)
        after = {"l": lo["l"], "gamma": lo["gamma"], "x_ft": self.x_foot,
                 "y_ft": lo["y_rel"] - y_e, "l_dot": lo["l_dot"],
                 "gamma_dot": lo["gamma_dot"], "x_ft_dot": 0, "y_ft_dot": lo["y_rel_dot"]}
        opti.subject_to(ca.vertcat(*(us[k] for k in FLIGHT.names))
                        == ca.vertcat(*(after[k] for k in FLIGHT.names)))

    def _add_costs(self) -> None:
        """Effort, positive work and (positive_work) the epigraph slack's integral, by
        quadrature with the collocation weights; the slack's constraints."""
        opti = self.opti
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

    def objective_expr(self, work_regularization: float) -> ca.MX:
        """The stride's cost to minimise before any division by its advance: effort, or
        (objectives of positive work) the slack's integral plus work_regularization (J per
        N² m² s) times the effort."""
        if self.objective not in WORK_OBJECTIVES:
            return self.effort_expr
        return self.slack_cost_expr + work_regularization * self.effort_expr


def apex_body_state(fn: dict, robot, state: ca.MX, robot_vector: ca.MX | None = None):
    """Body position and velocity (m, m/s) of a FLIGHT state, from dm_points (Eq. (25));
    robot_vector as for StrideMesh."""
    vector = ca.DM(robot.vector()) if robot_vector is None else robot_vector
    return fn["dm_points"](state[FLIGHT.positions], state[FLIGHT.rates], vector)[0:2]


def configure_ipopt(opti, settings, functions: dict) -> None:
    """IPOPT with MUMPS (IPOPT_OPTIONS, settings' limits); the NLP expanded to SX when
    every Function is SX or MX."""
    expand = all(functions[name].class_name() in ("SXFunction", "MXFunction")
                 for name in FUNCTION_NAMES)
    opti.solver("ipopt", {"expand": expand, "print_time": False, "detect_simple_bounds": True},
                {**IPOPT_OPTIONS, "max_iter": settings.max_iter, "tol": settings.tol,
                 "print_level": settings.print_level, "max_wall_time": settings.max_wall_time_s})


class CollocationNLP:
    """The parametric NLP of one periodic stride: robot, mesh, objective, phases, plastic.

    Parameters
    ----------
    robot, settings, objective, phases, plastic, functions :
        As for StrideMesh.
    in_place : bool
        A hop in place in its own crater (StrideMesh landing 'own'; the foothold advances
        at most CONTACT_RADIUS_M).
    speed : str
        What xdot_des holds the stride to (problem.SPEEDS): 'mean', the stride's advance
        over its period, or 'apex', the body's forward speed at the apex.
    design : tuple of (str, float, float)
        Robot parameters that are decision variables (design.normalise_design); () none.
    design_regularization : float
        Weight of the design's pull towards `robot` (design.RobotDesign.regularisation).

    Attributes
    ----------
    opti : casadi.Opti
        The NLP; its parameters are `param` (PARAMETERS).
    mesh : StrideMesh
        The stride.
    design : design.RobotDesign or None
        The design variables (None without a design).
    """

    def __init__(self, robot, settings, objective: str, phases: tuple[str, ...],
                 plastic: bool, functions: dict[str, ca.Function], in_place: bool = False,
                 speed: str = "mean", design: tuple = (), design_regularization: float = 0.0):
        started = time.perf_counter()
        self.opti = opti = ca.Opti()
        self.robot, self.settings = robot, settings
        self.design = RobotDesign(opti, robot, design) if design else None
        vector = self.design.vector if self.design else None
        impacts = 1 + sum(n.startswith("recompression") for n in phases)
        self.param = {name: opti.parameter(impacts if name == "lambda_r" else 1)
                      for name in PARAMETERS}
        self.mesh = mesh = StrideMesh(opti, robot, settings, objective, phases, plastic,
                                      functions, {k: self.param[k] for k in TERRAIN_PARAMETERS},
                                      CollocationScheme.legendre(settings.degree),
                                      "own" if in_place else None, vector)
        # Apex at the start: body ẏ = 0, body y = h_des; x_ft(0) = 0. The speed: (speed
        # 'mean') the stride's advance ẋ_des times its period (every state but x_ft is
        # periodic, so the body advances as the foothold does), or body ẋ = ẋ_des at the apex
        body_pos, body_vel = apex_body_state(functions, robot, mesh.start, vector)
        opti.subject_to(body_vel[1] == 0)
        opti.subject_to(body_pos[1] == self.param["h_des"])
        if speed == "mean":
            period = sum(ph.duration for ph in mesh.phases)
            advance = FLIGHT.named(mesh.end)["x_ft"] - FLIGHT.named(mesh.start)["x_ft"]
            opti.subject_to(advance == self.param["xdot_des"] * period)
        else:
            opti.subject_to(body_vel[0] == self.param["xdot_des"])
        opti.subject_to(FLIGHT.named(mesh.start)["x_ft"] == 0)
        # Periodicity: every state but x_ft returns to its apex value (scaled); in place,
        # the foot lands within the contact radius of where it left, in its own crater.
        keep = FLIGHT.indices(*(k for k in FLIGHT.names if k != "x_ft"))
        if in_place:
            advance = FLIGHT.named(mesh.end)["x_ft"] - FLIGHT.named(mesh.start)["x_ft"]
            opti.subject_to(opti.bounded(-CONTACT_RADIUS_M, advance, CONTACT_RADIUS_M))
        opti.subject_to(scale_rows(1 / FLIGHT.scale[keep],
                                    mesh.end[keep] - mesh.start[keep]) == 0)
        opti.minimize(self._objective(objective, design_regularization))
        configure_ipopt(opti, settings, functions)
        self.build_time_s = time.perf_counter() - started
        self.solves = 0   # IPOPT runs so far; the first one also constructs the solver


    def _objective(self, objective: str, design_regularization: float):
        """The cost minimised: the mesh's (problem's module docstring), per metre of the
        stride's advance for PER_METRE_OBJECTIVES (and over the weight for the cost of
        transport), plus the design's regularisation."""
        mesh = self.mesh
        cost = mesh.objective_expr(self.settings.work_regularization)
        if objective in PER_METRE_OBJECTIVES:
            advance = FLIGHT.named(mesh.end)["x_ft"] - FLIGHT.named(mesh.start)["x_ft"]
            cost = cost / advance
        if objective == "cost_of_transport":
            r = self.robot
            cost = cost / (self.design.weight if self.design else (r.M + r.m_l) * r.g)
        if self.design:
            cost = cost + self.design.regularisation(design_regularization)
        return cost


_NLP_CACHE = PerThread()   # each thread's NLPs, least recently used first


def collocation_nlp(problem: StrideProblem, functions: dict[str, ca.Function]) -> CollocationNLP:
    """The parametric NLP of a problem's structure, cached per thread (module docstring).

    Parameters
    ----------
    problem : StrideProblem
        The problem; its robot, settings, objective, phases and plasticity select the NLP.
    functions : dict
        The generated Functions of FUNCTION_NAMES.

    Returns
    -------
    CollocationNLP
    """
    key = (problem.robot, problem.settings, problem.objective, problem.phases, problem.plastic,
           problem.in_place, problem.speed, tuple(id(functions[name]) for name in FUNCTION_NAMES),
           problem.design, problem.design_regularization)
    cache = _NLP_CACHE.mine()
    nlp = cache.pop(key, None)
    if nlp is None:
        nlp = CollocationNLP(problem.robot, problem.settings, problem.objective, problem.phases,
                             problem.plastic, functions, problem.in_place, problem.speed,
                             problem.design, problem.design_regularization)
        if len(cache) >= NLP_CACHE_SIZE:
            cache.pop(next(iter(cache)))   # the least recently used
    cache[key] = nlp
    return nlp
