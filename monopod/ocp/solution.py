"""What the stride OCP takes and returns: initial guesses, solutions, typed failures."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from monopod.ocp.design import on_bounds
from monopod.ocp.problem import PHASES, is_stance
from monopod.params import DetailedModelParams

GUESS_WEIGHTS = {"slip": 1.0, "compression": 4.0, "unloading": 0.5, "recompression": 4.0}
"""Relative shares of the compression-side stance phases when a guess's durations are
mapped onto phases it does not have."""


@dataclass(frozen=True, kw_only=True)
class StrideGuess:
    """An initial guess of the stride.

    Parameters
    ----------
    durations : numpy.ndarray
        Phase durations (s), 4 values in PHASES order.
    t : numpy.ndarray
        Sample times (s) from the stride's apex; stretched to span sum(durations).
    q, qdot : numpy.ndarray
        Samples (n × 4) of (l, γ, x_ft, y_ft) (m, rad, m, m) and their rates.
    tau : numpy.ndarray
        Hip torque samples (Nm).
    F_t : numpy.ndarray
        Horizontal ground force samples (N).
    y_e : float
        Residual depth after the stance (m).
    source : str
        Where the guess comes from ('xmp2', 'slip', 'user', ...).
    phases : tuple of str
        The phases the durations belong to (PHASES, or SLIP_PHASES: 5 durations).
    """

    durations: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    F_t: np.ndarray
    y_e: float = 0.0
    source: str = "user"
    phases: tuple[str, ...] = PHASES

    def durations_for(self, phases: tuple[str, ...]) -> np.ndarray:
        """The durations (s) mapped onto another phase sequence (problem.stride_phases):
        flights and restitution kept, the rest of the stance (slip, compression,
        unloadings, recompressions) shared by GUESS_WEIGHTS.

        Parameters
        ----------
        phases : tuple of str
            The target phases.
        """
        mine = dict(zip(self.phases, np.asarray(self.durations, dtype=float), strict=True))
        if tuple(phases) == tuple(self.phases):
            return np.array([mine[p] for p in phases])
        side = [p for p in phases if is_stance(p) and p != "restitution"]
        total = sum(d for p, d in mine.items() if is_stance(p) and p != "restitution")
        weights = {p: GUESS_WEIGHTS[p.split("_")[0]] for p in side}
        shares = {p: total * w / sum(weights.values()) for p, w in weights.items()}
        return np.array([shares[p] if p in shares else mine[p] for p in phases])


@dataclass(kw_only=True)
class StrideSolution:
    """An optimal stride.

    Attributes
    ----------
    objective, terrain : str
        The objective minimised and the terrain's name.
    phases : tuple of str
        The phases (PHASES, or SLIP_PHASES with slip allowed).
    h_des, xdot_des : float
        The targets (m, m/s).
    speed : str
        What xdot_des held the stride to (problem.SPEEDS): 'mean', its mean forward speed
        (`mean_speed`), or 'apex', the body's forward speed at the apex (`apex_speed`).
    durations : numpy.ndarray
        Phase durations (s) in the order of `phases`.
    t, phase, q, qdot, tau, F_t, F_g : numpy.ndarray
        On the collocation grid (element boundaries and collocation points): time (s) from
        the apex, phase index into `phases`, (l, γ, x_ft, y_ft) (m, rad, m, m) and rates,
        torque (Nm), ground forces (N). The stance forces are NaN at element boundaries,
        where the algebraic F_t has no value.
    torque_t, torque : numpy.ndarray
        The piecewise-constant torque profile: element start times (s) and values (Nm).
    y_e : float
        Residual depth (m).
    cost : float
        The objective's unregularised value (N² m² s for effort, J for positive work).
    effort, positive_work : float
        ∫τ² dt (N² m² s) and ∫max(τγ̇, 0) dt (J) of the stride.
    status, iterations, solve_time_s, build_time_s, guess_source :
        IPOPT's return status and iterations, its wall time and the transcription's
        build time (s), the initial guess's source.
    resimulation_defect, resimulation_detail :
        End-of-stride defect max |Δ(q, q̇)| (SI) of the open-loop replay, and its details.
    in_place : bool
        A hop in place landing in its own crater (StrideProblem.in_place): y_e is the
        crater's depth, the surface of both branches of (18).
    robot : DetailedModelParams or None
        The robot of the stride: the problem's, or with a design (StrideProblem.design)
        the optimised one; its replay in the simulator uses it. None for a stride loaded
        from a file without one.
    design : tuple of (str, float, float)
        The parameters optimised with the stride and their bounds (SI); () for none.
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
    phases: tuple[str, ...] = PHASES
    in_place: bool = False
    speed: str = "mean"
    robot: DetailedModelParams | None = None
    design: tuple[tuple[str, float, float], ...] = ()

    @property
    def effort_per_m(self) -> float:
        """∫τ² dt per metre of the stride's advance (N² m s); inf for no advance."""
        distance = self.stride_length
        return self.effort / distance if distance > 0 else math.inf

    @property
    def cost_of_transport(self) -> float:
        """Positive hip work per metre over the robot's weight (-); inf for no advance."""
        distance, r = self.stride_length, self.robot
        if r is None:
            raise ValueError("cost_of_transport needs the stride's robot (robot is None)")
        return self.positive_work / ((r.M + r.m_l) * r.g * distance) if distance > 0 else math.inf

    def objective_value(self) -> float:
        """The objective's unregularised value (cost's units, problem.OBJECTIVES)."""
        return float(getattr(self, self.objective))

    def on_bounds(self) -> dict[str, str]:
        """Which designed parameters of `robot` sit on a bound: name → 'lower' or 'upper'
        (design.on_bounds)."""
        return on_bounds(self.robot, self.design) if self.design else {}

    @property
    def period(self) -> float:
        """Stride duration, apex to apex (s)."""
        return float(np.sum(self.durations))

    @property
    def stance_time(self) -> float:
        """Δt_s, touchdown to liftoff (s): slip (if any), compression and restitution."""
        return float(sum(d for p, d in zip(self.phases, self.durations, strict=True)
                         if is_stance(p)))

    @property
    def slip_interval(self) -> tuple[float, float]:
        """Start and end (s from the apex) of the foot's slide after touchdown; (t_td, t_td)
        when slip is not allowed."""
        t_td = float(self.durations[0])
        slide = dict(zip(self.phases, self.durations, strict=True)).get("slip", 0.0)
        return t_td, t_td + float(slide)

    @property
    def peak_torque(self) -> float:
        """Max |τ| over the stride (Nm)."""
        return float(np.max(np.abs(self.torque)))

    @property
    def stride_length(self) -> float:
        """Forward displacement of the foothold per stride (m)."""
        return float(self.q[-1, 2] - self.q[0, 2])

    @property
    def mean_speed(self) -> float:
        """The stride's mean forward speed (m/s): its apex-to-apex distance (the foothold's,
        the stride being periodic) over its period."""
        return self.stride_length / self.period

    @property
    def apex_speed(self) -> float:
        """The body's forward speed at the stride's apex, its first sample (m/s):
        ẋ_ft − l̇ sin γ − l γ̇ cos γ, the rate of the body's x = x_ft − l sin γ (Eq. (24))."""
        (l, gamma, _, _), (l_dot, gamma_dot, x_ft_dot, _) = self.q[0], self.qdot[0]
        return float(x_ft_dot - l_dot * math.sin(gamma) - l * gamma_dot * math.cos(gamma))

    def torque_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """The optimal open-loop torque τ(t) (Nm), piecewise constant.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time (s) from the apex.
        """
        k = np.clip(np.searchsorted(self.torque_t, t, side="right") - 1, 0, len(self.torque) - 1)
        return self.torque[k]

    def plot(self, reference=None):
        """The stride's figure: torque, leg angle and body height over the stride, beside
        `reference` (a SimulatedStride, e.g. `xmp2_stride`'s) when given; the figure
        `monopod optimize --plot` saves.

        Parameters
        ----------
        reference : SimulatedStride, optional
            A simulated stride to draw beside the optimum.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from monopod.ocp.plots import stride_figure  # matplotlib only when a figure is asked
        return stride_figure(self, reference)

    def save(self, path: str | Path) -> None:
        """Write the stride to a .npz file (arrays plus scalar fields).

        Parameters
        ----------
        path : str or Path
            The .npz file to write.
        """
        np.savez(path, objective=self.objective, terrain=self.terrain, h_des=self.h_des,
                 xdot_des=self.xdot_des, durations=self.durations, t=self.t,
                 phase=self.phase, q=self.q, qdot=self.qdot, tau=self.tau, F_t=self.F_t,
                 F_g=self.F_g, torque_t=self.torque_t, torque=self.torque, y_e=self.y_e,
                 cost=self.cost, effort=self.effort, positive_work=self.positive_work,
                 status=self.status, iterations=self.iterations,
                 solve_time_s=self.solve_time_s, resimulation_defect=self.resimulation_defect,
                 phases=np.array(self.phases), in_place=self.in_place, speed=self.speed,
                 **robot_fields(getattr(self, "robot", None), getattr(self, "design", ())))


def robot_fields(robot: DetailedModelParams | None, design: tuple) -> dict:
    """A stride's robot parameters and its design's names and bounds as StrideSolution.save
    writes them (none when the robot is unknown)."""
    if robot is None:
        return {}
    r = robot
    return {"robot_parameters": np.array([*r.vector(), r.tau_max]),
            "robot_parameter_names": np.array(["M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g",
                                               "tau_max"]),
            "design_names": np.array([name for name, _, _ in design], dtype=str),
            "design_bounds": np.array([[lo, hi] for _, lo, hi in design],
                                      dtype=float).reshape(-1, 2)}


class WarmStartError(RuntimeError):
    """The simulated stride meant as a warm start does not exist (the controller fell, or
    its strides contain rebounds); the message carries the simulation's status."""


NOT_TRIED = "not_tried"
"""A route's outcome when the budget was spent before it."""
NO_GUESS = "no_guess"
"""A route's outcome when its initial guess could not be made (WarmStartError)."""
INFEASIBLE_STATUSES = ("Infeasible_Problem_Detected",)
"""IPOPT's statuses of a local infeasibility: evidence (from that start) that no stride
satisfies the constraints near it."""
ITERATION_STATUSES = ("Maximum_Iterations_Exceeded",)
"""IPOPT's status when the solve's iteration limit (OcpSettings.max_iter) ran out."""
FAILURE_CAUSES = {
    "infeasible": "IPOPT found the problem locally infeasible",
    "budget": "the route budget ran out before every route was tried",
    "iteration_limit": "a solve ran out of iterations",
    "other": "IPOPT stopped without a stride",
}
"""OcpFailed.cause's values and what each means, in the order they are judged."""


@dataclass(frozen=True, kw_only=True)
class RouteAttempt:
    """What one route of solve_stride did.

    Parameters
    ----------
    route : str
        Its name (stride.ROUTES).
    outcome : str
        IPOPT's status of its last solve, NOT_TRIED or NO_GUESS.
    iterations : int
        IPOPT iterations of all its solves.
    detail : str
        The failure's message, or why it was not tried.
    """

    route: str
    outcome: str
    iterations: int
    detail: str = ""

    def summary(self) -> str:
        """'route: outcome' (with why it was not tried or had no guess)."""
        if self.outcome == NOT_TRIED:
            return f"{self.route}: not tried ({self.detail})"
        if self.outcome == NO_GUESS:
            return f"{self.route}: {self.detail}"
        return f"{self.route}: {self.outcome}"


class OcpFailed(RuntimeError):
    """IPOPT did not return a solution.

    Parameters
    ----------
    message : str
        What failed.
    status : str
        IPOPT's return status (or the check that failed).
    iterations : int
        IPOPT iterations.
    solve_time_s : float
        IPOPT's wall time (s).
    partial : StrideSolution, optional
        The last iterate (without a re-simulation), for inspection.
    attempts : tuple of RouteAttempt
        Every route tried or skipped, in order (solve_stride's 'auto' and 'crude'); empty
        for a single solve.
    """

    def __init__(self, message: str, status: str, iterations: int, solve_time_s: float,
                 partial: StrideSolution | None = None, *,
                 attempts: tuple[RouteAttempt, ...] = ()):
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.solve_time_s = solve_time_s
        self.partial = partial
        self.attempts = tuple(attempts)

    @property
    def cause(self) -> str:
        """Why no stride was found, a key of FAILURE_CAUSES: 'infeasible' when a route
        ended in local infeasibility, else 'budget' when a route was left untried, else
        'iteration_limit' when a solve ran out of iterations, else 'other'."""
        outcomes = [a.outcome for a in self.attempts] or [self.status]
        if any(o in INFEASIBLE_STATUSES for o in outcomes):
            return "infeasible"
        if NOT_TRIED in outcomes:
            return "budget"
        if any(o in ITERATION_STATUSES for o in outcomes):
            return "iteration_limit"
        return "other"

    def explanation(self) -> str:
        """The cause in words with its evidence: which routes (starts) ended infeasible,
        which ran out of iterations, which were not tried."""
        attempts = self.attempts or (RouteAttempt(route="solve", outcome=self.status,
                                                  iterations=self.iterations),)

        def routes(test) -> str:
            return ", ".join(f"{a.route} ({a.iterations} iterations)" for a in attempts
                             if test(a.outcome))

        parts = [FAILURE_CAUSES[self.cause]]
        infeasible = routes(lambda o: o in INFEASIBLE_STATUSES)
        if infeasible:
            parts.append(f"locally infeasible from the start of {infeasible}")
        limited = routes(lambda o: o in ITERATION_STATUSES)
        if limited:
            parts.append(f"iteration limit reached by {limited}")
        skipped = [a.route for a in attempts if a.outcome == NOT_TRIED]
        if skipped:
            parts.append(f"not tried: {', '.join(skipped)} ({attempts[-1].detail})")
        return "; ".join(parts)


class ResimulationFailed(OcpFailed):
    """IPOPT succeeded but the optimal torque, replayed open-loop in the simulator, does not
    reproduce the stride. Never returned as a result.

    Parameters
    ----------
    message : str
        What failed.
    solution : StrideSolution
        The rejected solution (kept as `partial`).
    defect : float
        End-of-stride defect max |Δ(q, q̇)| (SI); inf when the replay did not finish.
    tolerance : float
        OcpSettings.max_resimulation_defect (SI).
    events : dict, optional
        The replay's event counts by kind.
    """

    def __init__(self, message: str, solution: StrideSolution, defect: float,
                 tolerance: float, events: dict | None = None):
        super().__init__(message, "Resimulation_Defect_Too_Large", solution.iterations,
                         solution.solve_time_s, solution)
        self.defect, self.tolerance, self.events = defect, tolerance, events or {}
