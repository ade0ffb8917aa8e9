"""Initial guesses of the stride OCP: the spring-mass stride from the set point alone, strides
cut from simulations, saved or earlier solutions."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import casadi as ca
import numpy as np

from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.functions import load_serialized
from monopod.ocp.problem import MAX_RECOMPRESSIONS, PHASES, SPEEDS, stride_phases
from monopod.ocp.solution import StrideGuess, WarmStartError
from monopod.params import DetailedModelParams, Terrain
from monopod.results import SimulationError
from monopod.sim import SimOptions, flight_state, simulate

SLIP_SAMPLES = 400
"""Samples of the spring-mass stance's integration grid."""


def _slip_stance_integrator(mass: float, k: float, L: float, g: float, horizon: float):
    """CVODES over [0, horizon] on SLIP_SAMPLES points of the conservative spring-mass
    stance with the foot pinned at the origin: state (x, y, ẋ, ẏ) of the body (m, m/s);
    mass m (kg), leg stiffness k (N/m), rest length L (m), gravity g (m/s²)."""
    state = ca.SX.sym("state", 4)
    x, y = state[0], state[1]
    length = ca.sqrt(x ** 2 + y ** 2)
    push = k * (L - length) / (mass * length)     # spring force along the leg, per mass
    rates = ca.vertcat(state[2], state[3], push * x, push * y - g)
    grid = np.linspace(0.0, horizon, SLIP_SAMPLES)
    return ca.integrator("slip_stance", "cvodes", {"x": state, "ode": rates}, 0.0, grid,
                         {"abstol": 1e-10, "reltol": 1e-10}), grid


def _slip_stance(integrator, grid, L: float, gamma_td: float, xdot: float, ydot: float):
    """The stance from touchdown at leg angle gamma_td (rad) with body velocity (xdot, ydot)
    (m/s) until the leg is back at L: times (s) and states (n × 4), foot at the origin;
    None if the leg never extends back to L within the horizon."""
    start = [-L * math.sin(gamma_td), L * math.cos(gamma_td), xdot, ydot]
    states = np.asarray(integrator(x0=start)["xf"]).T
    lengths = np.hypot(states[:, 0], states[:, 1])
    extended = np.flatnonzero((lengths[1:] >= L) & (lengths[:-1] < L))
    if extended.size == 0:
        return None
    end = extended[0] + 1
    return grid[:end + 1], states[:end + 1]


def slip_guess(robot: DetailedModelParams, terrain: Terrain, h_des: float,
               xdot_des: float) -> StrideGuess:
    """A stride from the set point alone: the spring-mass (SLIP) model's symmetric stride.

    The whole mass M + m_l rides the leg spring k (no damping, no torque) from an apex at
    (h_des, ẋ_des); the touchdown angle is found by bisection such that the stance is
    symmetric (liftoff speed = touchdown speed), so the stride is periodic. The foot sinks
    into the ground by the static penetration (F/k_g)^(1/n) of the leg force F (Eq. (18)),
    the leg swings back to the touchdown angle during the second flight, the torque is
    zero.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    terrain : Terrain
        The compliant terrain (k_g, n).
    h_des : float
        Apex height (m), above the leg length L.
    xdot_des : float
        Forward speed (m/s).

    Returns
    -------
    StrideGuess
        source 'slip'.
    """
    mass, L, g, k = robot.M + robot.m_l, robot.L, robot.g, robot.k
    horizon = 4.0 * math.pi * math.sqrt(mass / k)   # twice a spring-mass stance
    integrator, grid = _slip_stance_integrator(mass, k, L, g, horizon)

    def touchdown(gamma_td: float) -> tuple[float, float]:
        """Time of flight (s) and vertical speed (m/s) at touchdown from the apex."""
        drop = h_des - L * math.cos(gamma_td)
        return math.sqrt(2.0 * drop / g), -math.sqrt(2.0 * g * drop)

    def speed_gain(gamma_td: float) -> float:
        stance = _slip_stance(integrator, grid, L, gamma_td, xdot_des, touchdown(gamma_td)[1])
        return -math.inf if stance is None else float(stance[1][-1, 2] - xdot_des)

    low, high = 0.0, math.acos(min(1.0, (L - 1e-3) / h_des))  # the foot must reach the ground
    if xdot_des > 0:
        for _ in range(40):    # speed_gain falls with the touchdown angle
            middle = 0.5 * (low + high)
            low, high = (middle, high) if speed_gain(middle) > 0 else (low, middle)
    gamma_td = 0.5 * (low + high) if xdot_des > 0 else 0.0
    t_fd, ydot_td = touchdown(gamma_td)
    t_st, body = _slip_stance(integrator, grid, L, gamma_td, xdot_des, ydot_td)
    x_foot = xdot_des * t_fd + L * math.sin(gamma_td)
    t_mc = float(t_st[np.argmin(np.hypot(body[:, 0], body[:, 1]))])
    xdot_lo, ydot_lo = body[-1, 2], body[-1, 3]
    t_fu = max(ydot_lo / g, 0.01)
    durations = np.array([t_fd, t_mc, t_st[-1] - t_mc, t_fu])

    # flight down: ballistic from the apex, leg at gamma_td, l = L
    t1 = np.linspace(0.0, t_fd, 30)
    x1, y1 = xdot_des * t1, h_des - 0.5 * g * t1 ** 2
    gamma1 = np.full_like(t1, gamma_td)
    # stance: the spring-mass body, the foot at x_foot below the surface by its penetration
    x2, y2 = body[:, 0] + x_foot, body[:, 1]
    length = np.hypot(body[:, 0], body[:, 1])
    force = np.maximum(k * (L - length), 0.0)
    penetration = (force / terrain.k_g) ** (1.0 / terrain.n)
    gamma2 = np.arctan2(-body[:, 0], body[:, 1])
    # flight up: ballistic to the apex, the leg swinging back to gamma_td
    t3 = np.linspace(0.0, t_fu, 30)
    x3 = x2[-1] + xdot_lo * t3
    y3 = y2[-1] + ydot_lo * t3 - 0.5 * g * t3 ** 2
    gamma3 = gamma2[-1] + (gamma_td - gamma2[-1]) * 0.5 * (1 - np.cos(math.pi * t3 / t_fu))

    t = np.concatenate([t1, t_fd + t_st[1:], t_fd + t_st[-1] + t3[1:]])
    x = np.concatenate([x1, x2[1:], x3[1:]])
    gamma = np.concatenate([gamma1, gamma2[1:], gamma3[1:]])
    leg = np.concatenate([np.full_like(t1, L), np.hypot(body[1:, 0], body[1:, 1] + penetration[1:]),
                          np.full(len(t3) - 1, L)])
    y_ft = np.concatenate([y1 - L * np.cos(gamma1), -penetration[1:],
                           y3[1:] - L * np.cos(gamma3[1:])])
    x_ft = x + leg * np.sin(gamma)
    x_ft[len(t1) - 1:len(t1) + len(t_st) - 1] = x_foot
    q = np.column_stack([leg, gamma, x_ft, y_ft])
    qdot = np.column_stack([np.gradient(q[:, i], t) for i in range(4)])
    stance = slice(len(t1) - 1, len(t1) + len(t_st) - 1)
    qdot[stance, 2] = 0.0
    F_t = np.zeros_like(t)
    F_t[len(t1):len(t1) + len(t_st) - 1] = force[1:] * np.sin(-gamma2[1:])
    residual = load_serialized("residual_depth")
    y_e = float(residual(float(np.max(penetration)), 0.0, 1.0, terrain.lambda_r(1), terrain.n))
    return StrideGuess(durations=durations, t=t, q=q, qdot=qdot, tau=np.zeros_like(t), F_t=F_t,
                       y_e=y_e, source="slip")


STEADY_APEX_M = 0.005
"""A settled gait's apex heights agree within this (m): the closed-loop acceptance tolerance
of the closed-loop reproductions (README, 'What we found')."""
STEADY_SPEED_MPS = 0.05
"""A settled gait's apex speeds agree within this (m/s), as STEADY_APEX_M."""
SETTLED_STRIDES = 3
"""Apexes at the end of a simulation that must agree for the gait to count as settled."""
NEAR_APEX_M = 2 * STEADY_APEX_M
"""A reference stride's apex within this of h_des (m) is near enough to compare costs."""
NEAR_SPEED_MPS = 2 * STEADY_SPEED_MPS
"""A reference stride's speed (its mean speed, or its apex speed against an apex-speed
optimum) within this of ẋ_des (m/s) is near enough to compare costs."""
REFERENCE_LAST_APEX_PERIODS = 2.0
"""Hopping counts as stopped when the last apex is older than this many stride periods."""


@dataclass(kw_only=True)
class SimulatedStride:
    """One apex → apex stride cut from a simulation (times relative to its first apex).

    Attributes
    ----------
    guess : StrideGuess
        The stride as an OCP initial guess.
    effort, positive_work : float
        ∫τ² dt (N² m² s) and ∫max(τγ̇, 0) dt (J) of its torque.
    peak_torque : float
        max |τ| (Nm).
    stance_time : float
        Touchdown to foot-off (s).
    apex_height, apex_speed : float
        Body height (m) and forward speed (m/s) at its first apex.
    slip_duration : float
        Slip after touchdown (s).
    recompressions : int
        Recompressions in its stance.
    t, q, qdot, tau, body_pos : numpy.ndarray
        Samples for plots (s; m, rad; m/s, rad/s; Nm; m).
    apexes : numpy.ndarray
        Every apex of the simulation: rows (t (s), height (m), speed (m/s)).
    duration_s : float
        The simulated time (s).
    status : str
        The simulation's status ('complete' or the simulator's message).
    simulation_time_s : float
        Wall time of the simulation (s), when known.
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
    apexes: np.ndarray
    duration_s: float
    status: str = "complete"
    simulation_time_s: float = math.nan

    @property
    def period(self) -> float:
        """The stride's duration, apex to apex (s)."""
        return float(self.t[-1] - self.t[0])

    @property
    def mean_speed(self) -> float:
        """The stride's mean forward speed (m/s): the body's apex-to-apex distance over the
        period."""
        return float(self.body_pos[-1, 0] - self.body_pos[0, 0]) / self.period

    def held_speed(self, speed: str = "mean") -> float:
        """The stride's speed as an optimum held to `speed` (problem.SPEEDS) is: its mean
        speed ('mean') or its apex speed ('apex') (m/s)."""
        if speed not in SPEEDS:
            raise ValueError(f"speed = {speed!r} must be one of {SPEEDS}")
        return self.mean_speed if speed == "mean" else self.apex_speed

    def verdict(self, h_des: float, xdot_des: float, speed: str = "mean") -> str:
        """Whether this stride is a fair reference for an optimum at (h_des, ẋ_des).

        Parameters
        ----------
        h_des, xdot_des : float
            The optimum's apex height (m) and forward speed (m/s).
        speed : str
            What the optimum's xdot_des is (problem.SPEEDS): 'mean' (the default, as
            solve_stride's), the stride's mean forward speed, or 'apex', the body's
            forward speed at the apex; this stride is judged by the same speed.

        Returns
        -------
        str
            'fell': the hopping stopped before the end of the simulation (no apex in its
            last REFERENCE_LAST_APEX_PERIODS periods, or the simulator stopped);
            'not_settled': the last SETTLED_STRIDES apexes differ from this stride's by
            more than STEADY_APEX_M or STEADY_SPEED_MPS (apex height and apex speed);
            'beyond': settled, but its apex height misses h_des by more than NEAR_APEX_M or
            its speed (`held_speed`) misses ẋ_des by more than NEAR_SPEED_MPS (the set point
            is beyond the controller); 'comparable' otherwise.
        """
        last_apex = self.apexes[-1, 0] if len(self.apexes) else -math.inf
        if (self.status != "complete"
                or last_apex < self.duration_s - REFERENCE_LAST_APEX_PERIODS * self.period):
            return "fell"
        recent = self.apexes[-SETTLED_STRIDES:]
        if (len(recent) < SETTLED_STRIDES
                or np.any(np.abs(recent[:, 1] - self.apex_height) > STEADY_APEX_M)
                or np.any(np.abs(recent[:, 2] - self.apex_speed) > STEADY_SPEED_MPS)):
            return "not_settled"
        if (abs(self.apex_height - h_des) > NEAR_APEX_M
                or abs(self.held_speed(speed) - xdot_des) > NEAR_SPEED_MPS):
            return "beyond"
        return "comparable"

    def describe(self, h_des: float, xdot_des: float, speed: str = "mean") -> str:
        """One sentence on the verdict (see verdict, `speed` as there), with the stride's
        apex height, mean speed and apex speed."""
        apex = (f"apex {self.apex_height:.4f} m, mean speed {self.mean_speed:.3f} m/s, apex "
                f"speed {self.apex_speed:.3f} m/s")
        which = "mean speed" if speed == "mean" else "apex speed"
        return {"fell": "x-MP-II fell (its hopping stopped): no comparison",
                "not_settled": f"x-MP-II did not settle (last stride {apex}): no comparison",
                "beyond": (f"the set point ({h_des} m, {which} {xdot_des} m/s) is beyond "
                           f"x-MP-II: its steady stride reaches {apex}; no comparison"),
                "comparable": f"x-MP-II's steady stride: {apex}"}[
                    self.verdict(h_des, xdot_des, speed)]


def stride_from_simulation(result, source: str, *, which: int = -1) -> SimulatedStride:
    """Cut an apex → apex stride with a single stance out of a simulation.

    With recompressions (several maximum compressions) the last one bounds the guess's
    compression phase.

    Parameters
    ----------
    result : SimResult
        A Detailed-Model simulation.
    source : str
        The guess's source name.
    which : int
        Which of the single-stance strides (default the last complete one).

    Returns
    -------
    SimulatedStride

    Raises
    ------
    ValueError
        The result has no apex-to-apex stride with one touchdown and one foot-off.
    """
    apexes = result.events_of("apex")
    strides = []
    for start, end in pairwise(apexes):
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

    def times(kind: str) -> list[float]:
        return [e.t - a for e in inner if e.kind == kind]

    inside = (result.t >= a) & (result.t <= b)
    t, keep = np.unique(result.t[inside] - a, return_index=True)  # events duplicate times

    def sel(arr: np.ndarray) -> np.ndarray:
        return arr[inside][keep]

    q, qdot, tau, F_t = sel(result.q), sel(result.qdot), sel(result.tau), sel(result.F_t)
    t_td, t_mc, t_lo = times("touchdown")[0], times("max_compression")[-1], times("foot_off")[0]
    sticks = times("slip_to_stick")
    durations = np.array([t_td, t_mc - t_td, t_lo - t_mc, (b - a) - t_lo])
    y_e = float(max(-q[np.searchsorted(t, t_lo) - 1, 3], 0.0))
    guess = StrideGuess(durations=durations, t=t, q=q, qdot=qdot, tau=tau, F_t=F_t, y_e=y_e,
                        source=source)
    return SimulatedStride(
        guess=guess, effort=float(np.trapezoid(tau ** 2, t)),
        positive_work=float(np.trapezoid(np.maximum(tau * qdot[:, 1], 0.0), t)),
        peak_torque=float(np.max(np.abs(tau))), stance_time=float(t_lo - t_td),
        apex_height=float(apex.info["height"]), apex_speed=float(apex.info["speed"]),
        slip_duration=float(sticks[0] - t_td) if sticks and sticks[0] > t_td else 0.0,
        recompressions=len(times("recompression")), t=t, q=q, qdot=qdot, tau=tau,
        body_pos=sel(result.body_pos),
        apexes=np.array([[e.t, e.info["height"], e.info["speed"]] for e in apexes]),
        duration_s=float(result.t[-1]), status=result.status)


def xmp2_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                xdot_des: float, *, duration_s: float = 4.0,
                energy_model: str = "approximate") -> SimulatedStride:
    """x-MP-II's last stride: simulated from an apex at the targets, the last complete
    single-stance stride cut.

    The output grid is fine (0.2 ms in flight) for the cost quadrature. The stride is
    returned whether or not x-MP-II held the set point: it may have fallen after it
    (`status` 'fell at t = ...'), not settled, or settled elsewhere. Before comparing a cost
    with it, check ``stride.verdict(h_des, xdot_des) == "comparable"`` (`describe` says
    why not); as a warm start any stride serves.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    terrain : Terrain
        The terrain.
    h_des, xdot_des : float
        Apex height (m) and forward speed (m/s) targets, also the initial apex.
    duration_s : float
        Simulated time (s).
    energy_model : str
        XMP2Controller's: 'approximate' (Table 2's (45)-(46)) or 'full' ((43)-(44)).

    Returns
    -------
    SimulatedStride
        Its `status` is the simulation's ('complete', or 'fell at t = ...' when x-MP-II
        fell after this stride), `verdict` whether it is a fair reference.

    Raises
    ------
    WarmStartError
        The simulation has no complete single-stance stride at all (x-MP-II fell or
        rebounded before one, or the simulator stopped).
    """
    started = time.perf_counter()
    missing = f"no x-MP-II stride on {terrain.name} at h_des {h_des} m, xdot_des {xdot_des} m/s"
    result = _run_at_set_point(robot, terrain, XMP2Controller(robot, energy_model=energy_model),
                               h_des, xdot_des, duration_s, missing)
    try:
        stride = stride_from_simulation(result, "xmp2")
    except ValueError as exc:
        raise WarmStartError(f"{missing}: {exc}") from None
    stride.duration_s = float(duration_s)
    stride.simulation_time_s = time.perf_counter() - started
    return stride


def _run_at_set_point(robot: DetailedModelParams, terrain: Terrain, controller,
                      h_des: float, xdot_des: float, duration_s: float, missing: str):
    """A closed-loop run from an apex at the targets (h_des in m, xdot_des in m/s) on a fine
    output grid (0.2 ms in flight, for the cost quadrature and the guesses' samples); a
    simulator stop is a WarmStartError that starts with `missing`."""
    try:
        return simulate(robot, terrain, controller, flight_state(robot, h_des, xdot_des),
                        duration_s, Targets(h_des, xdot_des),
                        options=SimOptions(dt_flight=2e-4, n_grid=100))
    except SimulationError as exc:    # the stopped run has no stride
        raise WarmStartError(f"{missing}: the simulator stopped ({exc})") from None


HELD_GAIT_S = 4.0
"""Simulated time of a controller's gait before its last stride is cut (s)."""


def held_gait_guess(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                    xdot_des: float, *, controller: str = "xmp2_robust",
                    duration_s: float = HELD_GAIT_S) -> StrideGuess:
    """The last stride of a controller's closed-loop gait at a set point, cut at the
    simulator's own events with as many recompressions as its stance shows.

    Where the controller holds the set point, this is a periodic stride with |τ| ≤ τ_max
    in all but name: the OCP's start on stiff deforming ground, where the leg mass rings on
    the ground and a stance of one impact instance has no solution.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    terrain : Terrain
        The terrain.
    h_des, xdot_des : float
        Apex height (m) and forward speed (m/s): the controller's targets and its first apex.
    controller : str
        A name of monopod.controllers.CONTROLLERS.
    duration_s : float
        Simulated time (s).

    Returns
    -------
    StrideGuess
        phases stride_phases(False, recompressions); source the controller's name.

    Raises
    ------
    WarmStartError
        The simulator stopped, the last apex misses h_des by more than NEAR_APEX_M or the
        last stride's mean forward speed misses xdot_des by more than NEAR_SPEED_MPS (the
        controller does not hold it), the last stride has not one
        stance, or its stance recompresses more than MAX_RECOMPRESSIONS times.
    """
    where = f"{controller} on {terrain.name} at h_des {h_des} m, xdot_des {xdot_des} m/s"
    result = _run_at_set_point(robot, terrain,
                               make_controller(controller, robot, Targets(h_des, xdot_des)),
                               h_des, xdot_des, duration_s, f"no held gait of {where}")
    apexes = result.events_of("apex")
    if len(apexes) < 2:
        raise WarmStartError(f"no held gait of {where}: fewer than two apexes")
    last = apexes[-1].info
    start, end = apexes[-2].t, apexes[-1].t
    advance = np.interp([start, end], result.t, result.body_pos[:, 0])
    mean_speed = float(advance[1] - advance[0]) / (end - start)
    if (abs(last["height"] - h_des) > NEAR_APEX_M
            or abs(mean_speed - xdot_des) > NEAR_SPEED_MPS):
        raise WarmStartError(f"no held gait of {where}: its last apex is {last['height']:.4f} m "
                             f"and its last stride's mean speed {mean_speed:.3f} m/s")
    events = [e for e in result.events if start < e.t < end]
    kinds = [e.kind for e in events]
    recompressions = kinds.count("recompression")
    if kinds.count("touchdown") != 1 or kinds.count("foot_off") != 1:
        raise WarmStartError(f"no held gait of {where}: its last stride has not one stance")
    if recompressions > MAX_RECOMPRESSIONS:
        raise WarmStartError(f"no held gait of {where}: its stance recompresses "
                             f"{recompressions} times (at most {MAX_RECOMPRESSIONS} modelled)")
    inside = (result.t >= start) & (result.t <= end)
    stride = _ResultSlice(result.t[inside], result.q[inside], result.qdot[inside],
                          result.tau[inside], result.F_t[inside], events)
    return guess_from_replay(stride, recompressions, controller)


@dataclass
class _ResultSlice:
    """The samples and events of a SimResult between two times (guess_from_replay's input)."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    F_t: np.ndarray
    events: list


def _fill_gaps(values: np.ndarray) -> np.ndarray:
    """NaN samples (the stance forces at element boundaries) linearly interpolated."""
    values = np.asarray(values, dtype=float).copy()
    bad = ~np.isfinite(values)
    if bad.all():
        return np.zeros_like(values)
    index = np.arange(len(values))
    values[bad] = np.interp(index[bad], index[~bad], values[~bad])
    return values


def guess_from_solution(solution, *, source: str | None = None) -> StrideGuess:
    """An optimal stride (StrideSolution) as the initial guess of another solve.

    Parameters
    ----------
    solution : StrideSolution
        The stride.
    source : str, optional
        The guess's source name (default 'solution').

    Returns
    -------
    StrideGuess
    """
    return StrideGuess(durations=np.asarray(solution.durations, dtype=float),
                       t=np.asarray(solution.t), q=np.asarray(solution.q),
                       qdot=np.asarray(solution.qdot),
                       tau=np.asarray(solution.torque_at(solution.t)), F_t=_fill_gaps(solution.F_t),
                       y_e=float(solution.y_e), source=source or "solution",
                       phases=tuple(solution.phases))


GUESS_FILE_KEYS = ("durations", "t", "q", "qdot", "F_t", "y_e")


def load_guess(path) -> StrideGuess:
    """An initial guess from a stride saved by StrideSolution.save (.npz).

    Parameters
    ----------
    path : str or Path
        The .npz file.

    Returns
    -------
    StrideGuess
        source 'file:<path>'.

    Raises
    ------
    ValueError
        The file does not exist, is not a .npz, or lacks a stride's arrays.
    """
    path = Path(path)
    if path.suffix != ".npz" or not path.is_file():
        raise ValueError(f"guess = {str(path)!r} must be an existing .npz file written by "
                         "StrideSolution.save (monopod optimize --out)")
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"guess = {str(path)!r} is not a readable .npz file: {exc}") from None
    missing = [k for k in (*GUESS_FILE_KEYS, "torque_t", "torque") if k not in data]
    if missing:
        raise ValueError(f"guess = {str(path)!r} lacks the arrays {missing} of a saved stride")
    t = np.asarray(data["t"], dtype=float)
    knots, torque = np.asarray(data["torque_t"]), np.asarray(data["torque"])
    tau = torque[np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(torque) - 1)]
    phases = tuple(str(p) for p in data["phases"]) if "phases" in data else PHASES
    return StrideGuess(durations=np.asarray(data["durations"], dtype=float), t=t,
                       q=np.asarray(data["q"]), qdot=np.asarray(data["qdot"]), tau=tau,
                       F_t=_fill_gaps(data["F_t"]), y_e=float(data["y_e"]), source=f"file:{path}",
                       phases=phases)


def guess_from_replay(result, recompressions: int, source: str) -> StrideGuess:
    """A stride guess with recompressions from a simulation of one stride (an open-loop
    replay from the apex): its phases are cut at the simulator's own events.

    Parameters
    ----------
    result : SimResult
        The simulation, from an apex over one stride, with one touchdown and one foot-off.
    recompressions : int
        Recompressions to model (the result must have at least as many).
    source : str
        The guess's source name.

    Returns
    -------
    StrideGuess
        phases stride_phases(False, recompressions).

    Raises
    ------
    ValueError
        The result lacks the events.
    """
    def times(kind: str) -> list[float]:
        return [e.t for e in result.events if e.kind == kind]

    touchdown, lift, peaks, again = (times("touchdown"), times("foot_off"),
                                     times("max_compression"), times("recompression"))
    if not (touchdown and lift and len(again) >= recompressions
            and len(peaks) >= recompressions + 1):
        raise ValueError(f"the simulation lacks the events of a stance with "
                         f"{recompressions} recompressions")
    cuts = [touchdown[0]]
    for k in range(recompressions):
        cuts += [peaks[k], again[k]]
    cuts += [peaks[recompressions], lift[0], float(result.t[-1])]
    t, keep = np.unique(result.t, return_index=True)
    durations = np.diff(np.concatenate([[t[0]], cuts]))
    last_peak = next(e for e in result.events if e.kind == "max_compression"
                     and e.t == peaks[recompressions])
    return StrideGuess(durations=durations, t=t - t[0], q=result.q[keep], qdot=result.qdot[keep],
                       tau=result.tau[keep], F_t=result.F_t[keep], y_e=float(last_peak.info["y_e"]),
                       source=source, phases=stride_phases(False, recompressions))
