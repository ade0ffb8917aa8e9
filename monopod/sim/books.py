"""Gait books: the marks at the controller's liftoff and touchdown, the measurement a
controller gets at a foot-off, and the per-gait summaries with their energy balance.

A gait runs from one liftoff (the robot leaves the ground with its CoM moving up,
Section 3) to the next. The books (results.BOOKS, J) are cumulative quadratures; a gait's
works are their differences between marks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import StanceMeasurement
from monopod.results import BOOKS, GaitSummary, net_work
from monopod.sim.sensors import SensorModel

BOOK = {name: k for k, name in enumerate(BOOKS)}


@dataclass
class Mark:
    """The run at a bookkeeping instant: time t (s), q = [l, γ, x_ft, y_ft] and q̇,
    cumulative books Q (J, results.BOOKS) and mechanical energy (J)."""

    t: float
    q: np.ndarray
    qdot: np.ndarray
    Q: np.ndarray
    energy: float


def _book(Q: np.ndarray, name: str) -> float:
    return float(Q[BOOK[name]])


class GaitBook:
    """The bookkeeping of one run, gait by gait.

    Parameters
    ----------
    start : Mark
        The run's initial state (the first gait starts there, as after a liftoff).
    sensor : sensors.SensorModel, optional
        The noise on what the controller is told (`measurement`); None: the truth.
    """

    def __init__(self, start: Mark, sensor: SensorModel | None = None):
        self.sensor = sensor
        self.gaits: list[GaitSummary] = []
        self.gait = GaitSummary(index=0, t_start=start.t, energy_start=start.energy)
        self.gait_start_Q = start.Q.copy()
        self.stance_start_Q: np.ndarray | None = None
        self.last_liftoff = start         # the controller's last accepted foot-off
        self.touchdown: Mark | None = None   # the controller's touchdown after it
        self.in_stance = False            # a physical stance (Section 3) in progress
        self.y_body_min = math.inf        # lowest body height since the touchdown (m)
        self.rebounds = 0
        self.recompressions = 0

    def on_apex(self, t: float, height: float, speed: float) -> None:
        """The body's apex (m, m/s) at t (s): the gait's own if it is its first one in flight."""
        g = self.gait
        if math.isnan(g.t_apex) and math.isnan(g.t_td):
            g.t_apex, g.apex_height, g.apex_speed = t, height, speed

    def begin_stance(self, t: float, Q: np.ndarray) -> None:
        """A physical stance starts at t (s) with books Q."""
        self.in_stance = True
        self.gait.t_td = t
        self.stance_start_Q = Q.copy()

    def measurement(self, now: Mark, body_pos: np.ndarray, body_vel: np.ndarray,
                    slip_duration: float) -> StanceMeasurement:
        """What the controller sees at the foot-off `now` (Table 2: sensor data only),
        through the sensor model when the run has one.

        Parameters
        ----------
        now : Mark
            The foot-off.
        body_pos, body_vel : numpy.ndarray
            Body position (m) and velocity (m/s) estimates at the foot-off.
        slip_duration : float
            Time (s) after the controller's touchdown before the foot first stuck.
        """
        td, lo = self.touchdown, self.last_liftoff
        stance, flight = now.Q - td.Q, td.Q - lo.Q
        measured = StanceMeasurement(
            t_prev_lo=lo.t, t_td=td.t, t_lo=now.t,
            q_td=td.q.copy(), qdot_td=td.qdot.copy(), q_lo=now.q.copy(),
            qdot_lo=now.qdot.copy(), body_pos_lo=body_pos, body_vel_lo=body_vel,
            y_body_min=self.y_body_min,
            ground_work_normal=_book(stance, "ground_normal"),
            ground_work_tangential=_book(stance, "ground_tangential"),
            leg_damping_stance=_book(stance, "leg_damping"),
            hip_damping_stance=_book(stance, "hip_damping"),
            leg_damping_flight=_book(flight, "leg_damping"),
            hip_damping_flight=_book(flight, "hip_damping"),
            actuator_work_flight=_book(flight, "actuator"),
            actuator_work_stance=_book(stance, "actuator"),
            slip_duration=slip_duration, stride=float(now.q[2] - lo.q[2]))
        return measured if self.sensor is None else self.sensor.measure(measured)

    def finish_gait(self, now: Mark, slip_duration: float) -> None:
        """Close the current gait at the liftoff `now`; slip_duration (s) after the gait's
        touchdown before the foot first stuck."""
        g = self.gait
        g.t_lo = now.t
        g.stance_time = g.t_lo - g.t_td
        g.slip_duration = slip_duration
        g.rebounds, g.recompressions = self.rebounds, self.recompressions
        start, touchdown, end = self.gait_start_Q, self.stance_start_Q, now.Q
        g.actuator_work_flight = _book(touchdown - start, "actuator")
        g.actuator_work_stance = _book(end - touchdown, "actuator")
        works = end - start
        g.ground_work_normal = _book(works, "ground_normal")
        g.ground_work_tangential = _book(works, "ground_tangential")
        g.leg_damping = _book(works, "leg_damping")
        g.hip_damping = _book(works, "hip_damping")
        g.energy_end = now.energy
        g.balance_residual = float(g.energy_end - g.energy_start - net_work(works))
        self.gaits.append(g)
        self.gait = GaitSummary(index=len(self.gaits), t_start=now.t, energy_start=now.energy)
        self.gait_start_Q = now.Q.copy()
        self.in_stance = False
        self.rebounds = self.recompressions = 0
