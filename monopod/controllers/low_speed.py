"""The low-speed guard of the paper's controllers (x-MP-II, MP): hopping in place and slowly.

Where it applies: |ẋ_des| < gait.LOW_SPEED_GUARD_MPS (0.1 m/s). There MP's (14), (15) and
x-MP-II's (41), (42) steer the apex height through the forward speed's coupling, which
vanishes at rest (they asked for touchdown angles up to ~1 rad), and x-MP-II's (50) divides
the stance energy by a leg sweep γ_lo − γ_td that tends to zero (1e19 Nm asked). Neither the
paper's angle nor its torque is defined there.

Why the guard keeps hopping: without a stance torque nothing replaces the losses, the hop
dies out within 2-5 s and the robot is left standing on its leg with no torque, an inverted
pendulum about the foot (tilt growing at 5.54 s⁻¹, the closed form
I λ² + b_h λ = g (M l + m_l l / 2) gives 5.55 s⁻¹) that turns round-off (1e-15 rad) into a
fall within ~8 s on soft ground; with a forward speed left (0.05 m/s) it tips forward
within ~1 s. The controller is called at foot-offs only, so a standing robot cannot be
balanced.

Why not in place: a constant stance torque does the work τ_s (γ_lo − γ_td), and the sweep
needs the body to travel over the foot (≈ ẋ Δt_s / L). At τ_max the losses of a ~0.31 m
hop need |ẋ| of a few cm/s: the guard hops at no less than CREEP_SPEED_MPS, in the
direction of ẋ_des (forward at ẋ_des = 0).

The guard, in physical terms (sensor data only, no terrain parameter):
- Foot placement for speed: Raibert's neutral point (6) plus the correction (7), plus an
  integral offset on the speed error, through (8), (9). The speed is the robot's centre of
  mass at liftoff (`flight_speed`), which nothing changes in flight (the body's own speed
  is shifted by the leg's swing); the stance time is the nominal half period π √(M/k) of
  (27): the measured one (0.11 s on soft ground, twice the nominal) made the placement
  oscillate gait to gait into a fall. The integral offset brakes the stance torque's push.
- The stance torque replaces the losses: a constant τ_s ≤ 0 (γ decreasing, the leg
  pushes the body forward: positive work), set gait by gait by an integral law on the apex
  energy estimated from the measured liftoff (37): the work asked for moves by ENERGY_GAIN
  times M (g (y_apex,est − h_des) + (ẋ² − v²) / 2), v the guard's speed, spread over the
  reference sweep REFERENCE_SWEEP_RAD, by at most TORQUE_STEP_FRACTION of the bound per
  gait; bounded by `torque_bound` (τ_max). Counting the kinetic energy keeps the torque
  from pushing a robot that is already too fast. The sign is fixed by the direction of
  travel: for ẋ_des < 0 the model's mirror image is used (see `program`).

Above the guard speed nothing of this runs: the controllers are the paper's.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m); energies J; torques Nm.
"""
from __future__ import annotations

import math

from monopod.controllers.base import StanceMeasurement, TorqueProgram
from monopod.controllers.gait import LOW_SPEED_GUARD_MPS, RobotConstants, ballistic_apex
from monopod.controllers.raibert import RAIBERT_KX

CREEP_SPEED_MPS = 0.075
"""Smallest forward speed (m/s) the guard hops at, the sweep's travel (module docstring).
Criterion: the smallest of {0.05, 0.075, 0.1} m/s at which the hop stays 5 mm clear of the
ground (apex > L + 5 mm) on all three Table-3 grounds. Measured over 10 s from a 0.33 m
apex (Table 4 robot, h_des 0.33 m, τ ≤ τ_max), apex on soft / moderate / stiff ground: at
0.05 m/s 0.3026 / 0.3086 / 0.3110 m (on soft ground the speed ran down to 0.00-0.015 m/s),
at 0.075 m/s 0.3066 / 0.3142 / 0.3174 m, at 0.1 m/s 0.3105 / 0.3192 / 0.3237 m."""
ENERGY_GAIN = 0.5
"""Integral gain of the apex-energy law (−, per gait)."""
REFERENCE_SWEEP_RAD = 0.05
"""Leg sweep (rad) over which the work asked for is taken to be done (the stance sweep of
τ_max from a nearly vertical leg is 0.02-0.06 rad); it scales the integral law only."""
TORQUE_STEP_FRACTION = 0.25
"""Largest change of the guard's stance torque per gait, as a fraction of its bound (−): a
start far below h_des asked for τ_max at once, and the push threw the robot over."""
SPEED_ERROR_LIMIT_MPS = 0.3
"""The speed error the foot placement acts on is clipped to this size (m/s): entering the
guard from 0.8 m/s, (7) placed the foot 0.39 rad ahead and the robot pitched over (at
0.1 m/s the placement could no longer brake the torque's push from a low start)."""
PLACEMENT_GAIN_S = RAIBERT_KX
"""Proportional foot-placement gain of (7) (s)."""
PLACEMENT_INTEGRAL_S = 0.5 * RAIBERT_KX
"""Integral foot-placement gain (s per gait): the offset that brakes the stance torque."""


def is_low_speed(xdot_des: float) -> bool:
    """Whether the speed set point (m/s) is in the guard's range, |ẋ_des| < 0.1 m/s."""
    return abs(xdot_des) < LOW_SPEED_GUARD_MPS


def flight_speed(m: StanceMeasurement, body_mass: float, leg_mass: float) -> float:
    """The robot's centre-of-mass forward speed at liftoff (m/s), conserved in flight.

    Parameters
    ----------
    m : StanceMeasurement
        The stance that just ended (its liftoff state q_lo, q̇_lo and body speed).
    body_mass, leg_mass : float
        M and m_l (kg; m_l = 0 for a massless leg gives the body's speed).

    Returns
    -------
    float
        (M ẋ + m_l ẋ_l) / (M + m_l), with the leg's centre at half the leg:
        ẋ_l = ẋ_ft − (l̇ s_γ + l c_γ γ̇) / 2.
    """
    l, gamma = float(m.q_lo[0]), float(m.q_lo[1])
    ldot, gammadot, xdot_ft = float(m.qdot_lo[0]), float(m.qdot_lo[1]), float(m.qdot_lo[2])
    xdot_leg = xdot_ft - 0.5 * (ldot * math.sin(gamma) + l * math.cos(gamma) * gammadot)
    xdot_body = float(m.body_vel_lo[0])
    return (body_mass * xdot_body + leg_mass * xdot_leg) / (body_mass + leg_mass)


class LowSpeedGuard:
    """The program of a paper controller below the guard speed (module docstring).

    Parameters
    ----------
    robot : RobotConstants
        The nominal robot (mass M, leg L, spring k, τ_max, g).

    Attributes
    ----------
    torque : float
        The stance torque of the last program along the direction of travel (Nm, ≤ 0:
        pushing the body along it).
    placement_offset : float
        The integral foot offset along the direction of travel (m).
    """

    def __init__(self, robot: RobotConstants):
        self.robot = robot
        self.torque = 0.0
        self.placement_offset = 0.0
        self._active = False

    @property
    def stance_time(self) -> float:
        """The nominal stance time π √(M/k) of (27) (s)."""
        return 0.5 * self.robot.natural_period

    def torque_bound(self) -> float:
        """The guard's largest |τ_s| (Nm): τ_max, and no more than M g L, the torque that
        holds the body's weight at the leg's length (the Simple Model has no τ_max)."""
        r = self.robot
        return min(r.tau_max, r.mass * r.g * r.L)

    @staticmethod
    def speed_target(xdot_des: float) -> float:
        """The guard's speed (m/s): ẋ_des, at least CREEP_SPEED_MPS in size, in the
        direction of ẋ_des (forward at 0)."""
        return math.copysign(max(abs(xdot_des), CREEP_SPEED_MPS), xdot_des)

    @classmethod
    def direction(cls, xdot_des: float) -> float:
        """+1 for travel forward (ẋ_des ≥ 0), −1 backward: the sign that mirrors the
        forward program (angles, torques) for ẋ_des < 0."""
        return math.copysign(1.0, cls.speed_target(xdot_des))

    def start(self, xdot_des: float) -> TorqueProgram:
        """The first guarded program (before any measured gait): the neutral point (6) of
        the guard's speed for ẋ_des (m/s), no stance torque."""
        self.torque, self.placement_offset, self._active = 0.0, 0.0, True
        speed = self.speed_target(xdot_des)
        return TorqueProgram(gamma_td=self._angle(speed * self.stance_time / 2.0),
                             stance_torque=0.0)

    def program(self, h_des: float, xdot_des: float, y_lo: float, ydot_lo: float,
                xdot_flight: float) -> TorqueProgram:
        """The program of the next gait from the measured liftoff.

        Parameters
        ----------
        h_des, xdot_des : float
            The set points (m, m/s).
        y_lo, ydot_lo : float
            The body's height (m) and vertical speed (m/s) at liftoff.
        xdot_flight : float
            The forward speed of the flight that starts (m/s): the robot's centre of mass
            (`flight_speed`).

        Returns
        -------
        TorqueProgram
            γ_td (rad) from (6)-(9) with the integral offset; τ_s (Nm) in
            [−torque_bound, 0] (in [0, torque_bound] for ẋ_des < 0).
        """
        r = self.robot
        if not self._active:
            self.torque, self.placement_offset, self._active = 0.0, 0.0, True
        # in the frame of the direction of travel (the model's mirror image for ẋ_des < 0):
        # speeds, the foot offset and the torque's push are counted along it
        direction = self.direction(xdot_des)
        speed, xdot = abs(self.speed_target(xdot_des)), direction * xdot_flight
        y_apex = ballistic_apex(y_lo, ydot_lo, r.g)                          # (37)
        energy_error = r.mass * (r.g * (y_apex - h_des) + 0.5 * (xdot ** 2 - speed ** 2))  # J
        bound = self.torque_bound()
        step = TORQUE_STEP_FRACTION * bound
        change = max(-step, min(step, ENERGY_GAIN * energy_error / REFERENCE_SWEEP_RAD))
        self.torque = max(-bound, min(0.0, self.torque + change))
        speed_error = max(-SPEED_ERROR_LIMIT_MPS, min(SPEED_ERROR_LIMIT_MPS, xdot - speed))
        self.placement_offset = max(-0.5 * r.L, min(0.5 * r.L, self.placement_offset
                                                    + PLACEMENT_INTEGRAL_S * speed_error))
        offset = (xdot * self.stance_time / 2.0 + PLACEMENT_GAIN_S * speed_error  # (6)-(8)
                  + self.placement_offset)
        return TorqueProgram(gamma_td=direction * self._angle(offset),
                             stance_torque=direction * self.torque)

    def stop(self) -> None:
        """Leave the guard's range (its integral state starts afresh when it is re-entered)."""
        self._active = False

    def _angle(self, foot_offset: float) -> float:
        """(9): γ_td = asin(Δx_f / L) (rad), the offset (m) clipped to the leg's reach."""
        return math.asin(max(-1.0, min(1.0, foot_offset / self.robot.L)))
