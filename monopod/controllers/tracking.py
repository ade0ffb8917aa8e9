"""Stride tracking: the controller that holds the effort-optimal stride of its set point.

Unlike every other controller here it knows the terrain model: it is told the ground it
hops on (a Terrain, or the schedule of a study), and its reference is the periodic stride
of least effort ∫τ² dt that `monopod.ocp.solve_stride` returns for the set point on that
ground. It is the reference controller that answers "can the optimum be held, at what
effort": the others see only the nominal robot and their measurements.

This module holds no optimiser and no simulator (the controllers package imports
neither): the reference arrives as plain numbers (`TrackingReference`), planned and cached
by monopod.ocp.reference, which also builds the registry's `tracking` entry.

Per gait (foot-off j to foot-off j+1), s the time since the program's foot-off:

- feed-forward: in flight the stride's leg trajectory γ_ref(s) with its rate (a cubic
  Hermite through the stride's element boundaries) and its torque τ_ff,flight(s); in
  stance the stride's torque profile τ_ff(t − t_td) (piecewise constant, as optimised),
  indexed by the time since the touchdown;
- within the gait: the flight PD (5) on the reference, τ = τ_ff + k_p (γ_ref − γ) +
  k_d (γ̇_ref − γ̇) (the simulator's tracking law); the reference's rise (liftoff to
  apex) is stretched to the rise predicted at liftoff (ballistic, ẏ_lo/g), so that the
  reference passes its apex when the body does (without it the map's fast edge fell or
  hopped in period 2; stretching the fall too left a Floquet multiplier of 0.81 on soft
  ground against 0.64); no stance PD (the stance is the stride's torque plus the level
  below);
- gait to gait: at foot-off the apex of the flight that starts is predicted ballistically
  from the measured liftoff state (height, forward speed); its deviation e from the
  stride's own prediction, and the running sum ι of past deviations, set the two inputs
  of the gait by a discrete LQR, u = (δγ_td, δτ_s) = −K [e; ι]: δγ_td shifts γ_ref, ramped in
  from liftoff to the nominal apex (so the touchdown angle moves), δτ_s is added to the
  whole stance torque profile (its level). K is designed on the apex-to-apex map
  linearised at the stride (monopod.ocp.reference); ι is the controller's gait-to-gait
  memory (`memory()`), a coordinate of the Floquet analysis (monopod.stability).
- |τ| ≤ τ_max always: the level δτ_s is clipped to LEVEL_LIMIT_FRACTION τ_max and the
  simulator saturates every commanded torque (feed-forward plus feedback) at τ_max.
- A new terrain of the schedule at the time of the coming apex makes the controller
  re-plan at that foot-off: the program of the gait reaching that apex follows the new
  terrain's stride (its integral restarts at zero). A new set point is walked to by
  strides at most STEP_HEIGHT_M, STEP_SPEED_MPS apart, one per gait.
- Where no stride is found (the planner raises ValueError), the stride in force is kept,
  and the gait is flagged `unreachable` in `gait_log`.

Detailed Model only; set points with ẋ_des ≥ 0 (the strides are solved forward).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import (
    KeepsProgramOverShortContacts,
    RobotConstants,
    apex_estimate,
    short_contact,
)
from monopod.controllers.profiles import PiecewisePolynomial
from monopod.params import DetailedModelParams, Terrain

LEVEL_LIMIT_FRACTION = 0.5
"""The stance torque's level δτ_s is clipped to this fraction of τ_max (Nm)."""
ANGLE_LIMIT_RAD = math.radians(5.0)
"""The touchdown-angle shift δγ_td is clipped to this (rad)."""
STEP_HEIGHT_M = 0.005
STEP_SPEED_MPS = 0.1
"""A change of set point is walked through at most this much per gait (m, m/s), each step
a stride of its own: the stride of a far set point, started from the old gait, lies
outside the LQR's linear reach (Fig. 12's step from (0.34 m, 1.0 m/s) to (0.32 m,
0.7 m/s) in one gait fell)."""
FLIGHT_STRETCH = 0.3
"""The flight reference's rise is stretched or shrunk by at most this fraction (-)."""
TAIL_S = 0.1
"""After the stride's nominal touchdown the flight reference goes on at the touchdown rate
for this long (s), then holds, without feed-forward torque: a late touchdown meets the leg
still swinging as the stride's does."""


@dataclass(frozen=True, kw_only=True, eq=False)
class TrackingReference:
    """The stride a tracking controller holds, with its gains: plain arrays (SI).

    Parameters
    ----------
    h_des, xdot_des : float
        The set point the stride was solved for (m; m/s, its mean forward speed).
    terrain : str
        The terrain's name (for messages).
    knots : numpy.ndarray
        Element boundaries of the stride (s from its apex), strictly increasing, from 0 to
        the period.
    gamma, gamma_dot : numpy.ndarray
        The leg angle (rad) and its rate (rad/s) at the knots.
    torque : numpy.ndarray
        The optimal torque (Nm) on each element [knots[i], knots[i+1]).
    t_td, t_lo : float
        Touchdown and liftoff (s from the apex), at knots.
    apex_at_liftoff : numpy.ndarray
        [height (m), forward speed (m/s)] of the apex predicted ballistically from the
        stride's liftoff state as the controller measures it: the set point of the
        gait-to-gait feedback.
    gain : numpy.ndarray
        K (2 × 4): [δγ_td (rad), δτ_s (Nm)] = −K [e_h (m), e_v (m/s), ι_h, ι_v].
    effort : float
        The stride's ∫τ² dt (N² m² s).
    liftoff_rise_mps : float
        The body's vertical speed at the stride's liftoff as the controller measures it (m/s).
    """

    h_des: float
    xdot_des: float
    terrain: str
    knots: np.ndarray
    gamma: np.ndarray
    gamma_dot: np.ndarray
    torque: np.ndarray
    t_td: float
    t_lo: float
    apex_at_liftoff: np.ndarray
    gain: np.ndarray
    effort: float
    liftoff_rise_mps: float

    def __post_init__(self) -> None:
        k = np.asarray(self.knots, dtype=float)
        if k.ndim != 1 or k.size < 3 or np.any(np.diff(k) <= 0.0) or k[0] != 0.0:
            raise ValueError("TrackingReference.knots must be strictly increasing times (s) "
                             "from 0")
        for name, size in (("gamma", k.size), ("gamma_dot", k.size), ("torque", k.size - 1)):
            if np.asarray(getattr(self, name)).shape != (size,):
                raise ValueError(f"TrackingReference.{name} must hold {size} values")
        if not 0.0 < self.t_td < self.t_lo < k[-1]:
            raise ValueError(f"TrackingReference: 0 < t_td = {self.t_td} < t_lo = {self.t_lo} "
                             f"< period = {k[-1]} s is needed")
        if np.asarray(self.gain).shape != (2, 4):
            raise ValueError("TrackingReference.gain must be 2 × 4")
        if not self.liftoff_rise_mps > 0.0:
            raise ValueError("TrackingReference.liftoff_rise_mps must be > 0 (m/s)")

    @property
    def period(self) -> float:
        """Apex to apex (s)."""
        return float(self.knots[-1])

    def _index(self, t: float) -> int:
        return int(np.argmin(np.abs(self.knots - t)))

    def flight_reference(self, shift: float, *, from_apex: bool,
                         rise: float = 1.0) -> tuple[PiecewisePolynomial, PiecewisePolynomial]:
        """γ_ref(s) (rad) and τ_ff,flight(s) (Nm) of a flight, s from its start.

        Parameters
        ----------
        shift : float
            δγ_td (rad): added to the reference, ramped in (smoothstep) from liftoff to the
            apex; in full from the apex on.
        from_apex : bool
            The flight starts at the apex (the first program of a run started there), not
            at liftoff.
        rise : float
            The stride's rise (liftoff to apex) is stretched by this factor (-):
            `rise_factor`, so that the reference passes its apex when the body does.

        Returns
        -------
        (PiecewisePolynomial, PiecewisePolynomial)
        """
        i_td, i_lo = self._index(self.t_td), self._index(self.t_lo)
        k, g, gd, tau = self.knots, self.gamma, self.gamma_dot, self.torque
        t_up = k[-1] - k[i_lo]
        if from_apex:
            s = k[:i_td + 1]
            values, rates, torques = g[:i_td + 1], gd[:i_td + 1], tau[:i_td]
            ramp, ramp_rate = np.ones_like(s), np.zeros_like(s)
        else:
            up = slice(i_lo, len(k) - 1)   # liftoff to the apex, the apex then from 0
            s = np.concatenate([rise * (k[up] - k[i_lo]), rise * t_up + k[:i_td + 1]])
            values = np.concatenate([g[up], g[:i_td + 1]])
            scale = np.concatenate([np.full(len(k) - 1 - i_lo, rise), np.ones(i_td + 1)])
            scale[len(k) - 1 - i_lo] = 0.5 * (rise + 1.0)        # the apex: both sides
            rates = np.concatenate([gd[up], gd[:i_td + 1]]) / scale
            torques = np.concatenate([tau[up], tau[:i_td]])
            x = np.clip(s / (rise * t_up), 0.0, 1.0)
            ramp = x * x * (3.0 - 2.0 * x)
            ramp_rate = np.where(x < 1.0, 6.0 * x * (1.0 - x) / (rise * t_up), 0.0)
        # the tail: on at the touchdown rate, no feed-forward torque
        s = np.append(s, s[-1] + TAIL_S)
        values = np.append(values, values[-1] + TAIL_S * rates[-1])
        rates = np.append(rates, rates[-1])
        ramp, ramp_rate = np.append(ramp, 1.0), np.append(ramp_rate, 0.0)
        torques = np.append(torques, 0.0)
        gamma_ref = PiecewisePolynomial.hermite(s, values + shift * ramp,
                                                rates + shift * ramp_rate)
        feed_forward = PiecewisePolynomial(breakpoints=tuple(s),
                                           coefficients=tuple((v,) for v in torques))
        return gamma_ref, feed_forward

    def rise_factor(self, rise_speed: float) -> float:
        """The stretch of `flight_reference`'s rise for a liftoff rising at rise_speed (m/s):
        its ballistic rise time ẏ/g over the stride's, within 1 ± FLIGHT_STRETCH."""
        rise = max(rise_speed, 0.0) / self.liftoff_rise_mps
        return float(np.clip(rise, 1.0 - FLIGHT_STRETCH, 1.0 + FLIGHT_STRETCH))

    def stance_torque_profile(self) -> PiecewisePolynomial:
        """τ_ff(t − t_td) (Nm): the stride's torque from touchdown to liftoff, piecewise
        constant, held after the nominal liftoff."""
        i_td, i_lo = self._index(self.t_td), self._index(self.t_lo)
        return PiecewisePolynomial(breakpoints=tuple(self.knots[i_td:i_lo + 1] - self.knots[i_td]),
                                   coefficients=tuple((v,) for v in self.torque[i_td:i_lo]))

    def touchdown_angle(self) -> float:
        """The stride's leg angle at touchdown (rad)."""
        return float(self.gamma[self._index(self.t_td)])


@dataclass(frozen=True, kw_only=True)
class TrackingStep:
    """One accepted foot-off of the tracking controller (`TrackingController.gait_log`):
    t_lo (s); h_aim (m), xdot_aim (m/s), the set point of the stride in force; unreachable,
    no stride was found for the next step towards the set point."""

    t_lo: float
    h_aim: float
    xdot_aim: float
    unreachable: bool


Planner = Callable[[Terrain, Targets], TrackingReference]
"""planner(terrain, targets) -> the TrackingReference of that set point on that ground."""


class TrackingController(KeepsProgramOverShortContacts, Controller):
    """Holds the effort-optimal stride of its set point (module docstring).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (its τ_max bounds the torques).
    terrain : Terrain or sequence of (float, Terrain)
        The ground it is told: one terrain, or a schedule of (t_start (s), Terrain) from
        t = 0 (e.g. monopod.terrain.TerrainSchedule.entries).
    planner : callable
        planner(terrain, targets) -> TrackingReference (monopod.ocp.reference.planner);
        called at the first program and at every change of set point or terrain, never
        twice for the same pair in one controller.

    Attributes
    ----------
    reference : TrackingReference or None
        The stride in force.
    steps : list of dict
        Per accepted foot-off: t_lo (s), error_m, error_mps (the predicted apex's deviation),
        shift_rad (δγ_td), level_Nm (δτ_s), replanned (bool).
    gait_log : list of TrackingStep
        Per accepted foot-off, the set point aimed at and whether it was unreachable (no
        stride found: the stride in force kept).
    rejected, grazes : int
        Rebounds rejected, short contacts in flight (former program kept).
    """

    name = "tracking"
    MEMORY = ("integral_height_m", "integral_speed_mps")

    def __init__(self, robot: DetailedModelParams, *, terrain, planner: Planner):
        if not isinstance(robot, DetailedModelParams):
            raise ValueError(f"robot = {robot!r}: tracking runs on the Detailed Model "
                             "(DetailedModelParams)")
        if isinstance(terrain, Terrain):
            terrain = ((0.0, terrain),)
        if (isinstance(terrain, (str, bytes)) or not isinstance(terrain, Sequence) or not terrain
                or not all(isinstance(e, tuple) and len(e) == 2 and isinstance(e[1], Terrain)
                           for e in terrain)):
            raise ValueError(f"terrain = {terrain!r} must be a Terrain or a sequence of "
                             "(t_start (s), Terrain): tracking is told the ground it hops on")
        if any(tr.model == "rigid" for _, tr in terrain):
            raise ValueError("terrain: tracking plans on compliant ground (the Detailed Model)")
        self.robot = RobotConstants.of(robot)
        self.schedule = tuple((float(t), tr) for t, tr in terrain)
        self.planner = planner
        self.reference: TrackingReference | None = None
        self._planned: dict[tuple, TrackingReference] = {}
        self._key: tuple | None = None
        self._integral = np.zeros(2)
        self._program: TorqueProgram | None = None
        self._aim: Targets | None = None
        self.steps: list[dict] = []
        self.gait_log: list[TrackingStep] = []
        self.rejected = 0
        self.grazes = 0

    # --- memory: the Floquet analysis's coordinates (monopod.stability) --------------
    def memory(self) -> list[float]:
        """ι: the running sums of the predicted apex's deviations [m, m/s]."""
        return [float(v) for v in self._integral]

    def set_memory(self, values) -> None:
        """Set ι (as memory() returns it)."""
        self._integral = np.asarray(values, dtype=float).reshape(2).copy()

    # --- the reference in force ----------------------------------------------------
    def terrain_at(self, t: float) -> int:
        """The index of the schedule's terrain in force at time t (s)."""
        return max(i for i, (t0, _) in enumerate(self.schedule) if t0 <= t or i == 0)

    def _plan(self, index: int, targets: Targets) -> bool:
        """Make the stride of (the schedule's terrain `index`, targets) the reference;
        whether it changed."""
        key = (index, targets.h_des, targets.xdot_des)
        if key == self._key:
            return False
        if key not in self._planned:
            if targets.xdot_des < 0.0:
                raise ValueError(f"targets.xdot_des = {targets.xdot_des} m/s: tracking holds "
                                 "strides forward only (>= 0)")
            self._planned[key] = self.planner(self.schedule[index][1], targets)
        self.reference, self._key = self._planned[key], key
        self._integral = np.zeros(2)
        return True

    def _program_for(self, shift: float, level: float, *, from_apex: bool,
                     rise: float = 1.0) -> TorqueProgram:
        ref = self.reference
        gamma_ref, flight_ff = ref.flight_reference(shift, from_apex=from_apex, rise=rise)
        self._program = TorqueProgram(gamma_td=ref.touchdown_angle() + shift,
                                      stance_torque=level, gamma_ref=gamma_ref,
                                      flight_torque_ff=flight_ff,
                                      stance_torque_ff=ref.stance_torque_profile())
        return self._program

    # --- the controller ----------------------------------------------------------------
    def initial_program(self, targets: Targets) -> TorqueProgram:
        """The stride's program from its apex (the run starts at an apex), no feedback
        yet: the reference is planned here (solved, or read from the cache)."""
        self._key = None
        self._plan(self.terrain_at(0.0), targets)
        self._aim = targets
        return self._program_for(0.0, 0.0, from_apex=True)

    def program_from_apex(self, reference: TrackingReference, shift: float,
                          level: float) -> TorqueProgram:
        """The program of a gait started at `reference`'s apex with inputs δγ_td = shift
        (rad) and δτ_s = level (Nm), unclipped: what the map is linearised on."""
        self.reference, self._key = reference, ("given",)
        return self._program_for(shift, level, from_apex=True)

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """The next gait's program: re-planned if the set point or the terrain at the
        coming apex changed, inputs from the LQR on the predicted apex (module docstring)."""
        contact = short_contact(m, self.robot)
        if contact is not None:
            return self._answer_short_contact(contact)
        g = self.robot.g
        t_apex = m.t_lo + max(float(m.body_vel_lo[1]), 0.0) / g
        aim = self._aim if self._aim is not None else targets
        step = Targets(round(aim.h_des + float(np.clip(targets.h_des - aim.h_des,
                                                       -STEP_HEIGHT_M, STEP_HEIGHT_M)), 9),
                       round(aim.xdot_des + float(np.clip(targets.xdot_des - aim.xdot_des,
                                                          -STEP_SPEED_MPS, STEP_SPEED_MPS)), 9))
        try:
            replanned = self._plan(self.terrain_at(t_apex), step)
            self._aim, unreachable = step, False
        except ValueError:
            replanned, unreachable = False, True
        ref = self.reference
        error = np.array([apex_estimate(m, g), float(m.body_vel_lo[0])]) - ref.apex_at_liftoff
        shift, level = -ref.gain @ np.concatenate([error, self._integral])
        self._integral = self._integral + error
        shift = float(np.clip(shift, -ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD))
        bound = LEVEL_LIMIT_FRACTION * self.robot.tau_max
        level = float(np.clip(level, -bound, bound))
        self.steps.append({"t_lo": m.t_lo, "error_m": float(error[0]),
                              "error_mps": float(error[1]), "shift_rad": shift,
                              "level_Nm": level, "replanned": replanned})
        rise = ref.rise_factor(float(m.body_vel_lo[1]))
        self.gait_log.append(TrackingStep(t_lo=m.t_lo, unreachable=unreachable,
                                          h_aim=self._aim.h_des, xdot_aim=self._aim.xdot_des))
        return self._program_for(shift, level, from_apex=False, rise=rise)
