"""Raibert's foot-placement speed controller with a constant stance torque, Eqs. (6)-(9).

With a single hip actuator and a passive leg spring, Raibert's thrust-based height control
is not available (Section 2 (a)): the controller regulates forward speed only, by foot
placement, and applies a moderate constant stance torque to make up for losses.
Like the paper's baseline it has no rebound rejection: every foot-off starts a new gait.
"""
from __future__ import annotations

import math

from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import RobotConstants
from monopod.params import DetailedModelParams, SimpleModelParams

# Open point 5: the paper gives neither value. Our choices, used by every study:
RAIBERT_KX = 0.03
"""Speed gain k_x of Eq. (7) (s, i.e. m of foot offset per m/s of speed error). About half
the nominal stance time π√(m/k) ≈ 0.054 s of the paper's robots, the usual order of
magnitude for Raibert's gain; with it the SM of Fig. 2 settles its speed in a few gaits."""

RAIBERT_STANCE_TORQUE = -0.5
"""Constant stance torque τ_s (Nm). Negative = positive actuator work, because γ decreases
in stance (Section 4 (b)). −0.5 Nm over the ≈ 0.15 rad stance sweep at 0.8 m/s supplies
≈ 0.07 J per stance: the order of the SM's leg-damping loss at 0.33 m and 0.8 m/s."""


class RaibertController(Controller):
    """Eqs. (6)-(9): foot placement from the previous gait's liftoff speed and stance time."""

    name = "raibert"

    def __init__(self, robot: DetailedModelParams | SimpleModelParams, *,
                 k_x: float = RAIBERT_KX, stance_torque: float = RAIBERT_STANCE_TORQUE):
        if not (math.isfinite(k_x) and k_x >= 0.0):
            raise ValueError(f"k_x = {k_x!r} must be a finite number in [0, inf) s")
        self.robot = RobotConstants.of(robot)
        if not (math.isfinite(stance_torque) and abs(stance_torque) <= self.robot.tau_max):
            raise ValueError(f"stance_torque = {stance_torque!r} must lie in "
                             f"[-{self.robot.tau_max}, {self.robot.tau_max}] Nm")
        self.k_x = k_x
        self.stance_torque = stance_torque
        self.log: list[dict] = []

    def touchdown_angle(self, xdot_lo: float, stance_time: float, xdot_des: float) -> float:
        """γ_td^j (rad) from the liftoff speed ẋ_lo^{j−1} (m/s) and stance time Δt_s^{j−1} (s)."""
        dx_neutral = xdot_lo * stance_time / 2.0        # Eq. (6)
        dx_delta = self.k_x * (xdot_lo - xdot_des)      # Eq. (7)
        dx_foot = dx_neutral + dx_delta                 # Eq. (8)
        # Eq. (9); the argument is clipped to the leg's reach |Δx_f| ≤ L.
        return math.asin(max(-1.0, min(1.0, dx_foot / self.robot.L)))

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """Before the first gait: the neutral point of ẋ_des with the nominal stance time
        0.5 T_n = π√(m/k) (no speed correction)."""
        gamma = self.touchdown_angle(targets.xdot_des, 0.5 * self.robot.natural_period,
                                     targets.xdot_des)
        return TorqueProgram(gamma_td=gamma, stance_torque=self.stance_torque)

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram:
        xdot_lo = float(m.body_vel_lo[0])
        gamma = self.touchdown_angle(xdot_lo, m.stance_time, targets.xdot_des)
        self.log.append({"t_lo": m.t_lo, "gamma_td": gamma, "tau_s": self.stance_torque})
        return TorqueProgram(gamma_td=gamma, stance_torque=self.stance_torque)
