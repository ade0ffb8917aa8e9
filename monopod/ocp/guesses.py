"""Initial guesses of the stride OCP: a crude one, and strides cut from simulations."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.ocp.solution import StrideGuess, WarmStartError
from monopod.params import DetailedModelParams, Terrain
from monopod.sim import SimOptions, flight_state, simulate


def crude_guess(robot: DetailedModelParams, h_des: float, xdot_des: float) -> StrideGuess:
    """A deliberately crude guess: the robot frozen at its apex pose.

    l = L, γ = 0, the foot below the hip, moving forward at ẋ_des; zero torque; nominal
    phase durations (flights 0.1 s, stance halves π/2 √(M/k) each).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    h_des : float
        Apex height (m).
    xdot_des : float
        Forward speed (m/s).

    Returns
    -------
    StrideGuess
    """
    half_stance = 0.5 * math.pi * math.sqrt(robot.M / robot.k)
    durations = np.array([0.1, half_stance, half_stance, 0.1])
    t = np.linspace(0.0, durations.sum(), 50)
    q = np.column_stack([np.full_like(t, robot.L), np.zeros_like(t), xdot_des * t,
                         np.full_like(t, h_des - robot.L)])
    qdot = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.full_like(t, xdot_des),
                            np.zeros_like(t)])
    return StrideGuess(durations, t, q, qdot, np.zeros_like(t), np.zeros_like(t), 0.0, "crude")


@dataclass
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
    guess = StrideGuess(durations, t, q, qdot, tau, F_t, y_e, source)
    return SimulatedStride(
        guess=guess, effort=float(np.trapezoid(tau ** 2, t)),
        positive_work=float(np.trapezoid(np.maximum(tau * qdot[:, 1], 0.0), t)),
        peak_torque=float(np.max(np.abs(tau))), stance_time=float(t_lo - t_td),
        apex_height=float(apex.info["height"]), apex_speed=float(apex.info["speed"]),
        slip_duration=float(sticks[0] - t_td) if sticks and sticks[0] > t_td else 0.0,
        recompressions=len(times("recompression")), t=t, q=q, qdot=qdot, tau=tau,
        body_pos=sel(result.body_pos))


def xmp2_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                xdot_des: float, duration_s: float = 4.0,
                energy_model: str = "approximate") -> SimulatedStride:
    """x-MP-II's steady stride: simulated from an apex at the targets, the last stride cut.

    The output grid is fine (0.2 ms in flight) for the cost quadrature.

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

    Raises
    ------
    WarmStartError
        The simulation has no single-stance stride (x-MP-II fell or rebounded).
    """
    result = simulate(robot, terrain, XMP2Controller(robot, energy_model=energy_model),
                      flight_state(robot, h_des, xdot_des), duration_s,
                      Targets(h_des, xdot_des), SimOptions(dt_flight=2e-4, n_grid=100))
    try:
        return stride_from_simulation(result, "xmp2")
    except ValueError as exc:
        raise WarmStartError(f"no x-MP-II stride on {terrain.name} at h_des {h_des} m, "
                             f"xdot_des {xdot_des} m/s: {exc}") from None
