"""Raibert's foot-placement speed controller with a constant stance torque, Eqs. (6)-(9).

With a single hip actuator and a passive leg spring, Raibert's thrust-based height control
is not available (Section 2 (a)): the controller regulates forward speed only, by foot
placement, and applies a moderate constant stance torque to make up for losses.
Like the paper's baseline it has no rebound rejection: every foot-off starts a new gait.
"""
from __future__ import annotations

import math

from monopod.controllers.base import (
    Controller,
    StanceMeasurement,
    Targets,
    TorqueProgram,
    check_torque,
)
from monopod.controllers.gait import RobotConstants
from monopod.params import DetailedModelParams, SimpleModelParams, is_real_number

# Open point 5: the paper gives neither value. Our choices and the criterion behind them
# (chosen on the Simple Model of Fig. 2 and by the robot's own losses, never by looking at
# the Fig. 10 outcome on the Table-3 terrains):
RAIBERT_KX = 0.15
"""Speed gain k_x of Eq. (7) (s, m of foot offset per m/s of speed error). Criterion: the
smallest mean |ẋ_apex − ẋ_des| over all gaits of the Fig. 2 run (SM, rigid ground, from
0.32 m, 1.0 m/s to 0.33 m, 0.8 m/s; schedules.FIG2) over the grid k_x ∈ {0.02, 0.05, 0.1,
0.15, 0.2, 0.3} s with τ_s = RAIBERT_STANCE_TORQUE_SM. Mean errors: 0.151, 0.068, 0.035,
0.028, 0.062 m/s; 0.3 s falls in the second gait. Used unchanged on the DM."""

RAIBERT_STANCE_TORQUE_SM = -0.39
"""Constant stance torque τ_s of the SM (Nm; negative = positive actuator work, γ decreases
in stance). Criterion ("a moderate constant torque compensates losses", Section 2): the
torque that makes the SM's periodic Raibert gait at the Fig. 2 set points (0.33 m, 0.8 m/s)
energy-neutral, i.e. its apex settles at h_des (bisection; −0.36…−0.40 Nm for k_x 0.02–0.2)."""

RAIBERT_STANCE_TORQUE_DM = -1.65
"""τ_s of the DM (Nm), the same criterion on the Detailed Model (Table 4) on the firmest
Table-3 ground (stiff, the nearest to the SM's rigid floor) at (0.33 m, 0.8 m/s) with
k_x = RAIBERT_KX: apex 0.3287 m at −1.6 Nm, 0.3320 m at −1.7 Nm. The DM loses ≈ 4× more per
gait than the SM (hip damping b_h in flight and stance, the leg's mass, ground losses); the
SM's −0.39 Nm starves it: it falls on all three terrains (reproduction/REPORT.md, fig10)."""


def default_stance_torque(robot: DetailedModelParams | SimpleModelParams) -> float:
    """The energy-neutral constant stance torque of `robot` (Nm): RAIBERT_STANCE_TORQUE_DM for
    the Detailed Model, RAIBERT_STANCE_TORQUE_SM for the Simple Model."""
    if isinstance(robot, DetailedModelParams):
        return RAIBERT_STANCE_TORQUE_DM
    return RAIBERT_STANCE_TORQUE_SM


class RaibertController(Controller):
    """Raibert, Eqs. (6)-(9): foot placement from the previous gait's liftoff speed and
    stance time, and a constant stance torque.

    Parameters
    ----------
    robot : DetailedModelParams or SimpleModelParams
        The nominal robot.
    k_x : float
        Speed gain of Eq. (7) (s).
    stance_torque : float, optional
        Constant stance torque (Nm, |τ| ≤ τ_max); None for default_stance_torque(robot).

    Attributes
    ----------
    log : list of dict
        Per foot-off: t_lo (s), gamma_td (rad), tau_s (Nm).
    """

    name = "raibert"

    def __init__(self, robot: DetailedModelParams | SimpleModelParams, *,
                 k_x: float = RAIBERT_KX, stance_torque: float | None = None):
        if stance_torque is None:
            stance_torque = default_stance_torque(robot)
        if not (is_real_number(k_x) and k_x >= 0.0):
            raise ValueError(f"controller raibert: k_x = {k_x!r} must be a finite number in "
                             "[0, inf) s")
        self.robot = RobotConstants.of(robot)
        self.k_x = float(k_x)
        self.stance_torque = check_torque(stance_torque, self.robot.tau_max, "stance_torque",
                                          self.name)
        self.log: list[dict] = []

    def touchdown_angle(self, xdot_lo: float, stance_time: float, xdot_des: float) -> float:
        """γ_td^j of Eqs. (6)-(9), the foot's offset clipped to the leg's reach.

        Parameters
        ----------
        xdot_lo : float
            The liftoff speed ẋ_lo^{j−1} (m/s).
        stance_time : float
            The stance time Δt_s^{j−1} (s).
        xdot_des : float
            The speed set point (m/s).

        Returns
        -------
        float
            γ_td^j (rad).
        """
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
        """Foot placement (6)-(9) from the measured liftoff; like the paper's baseline,
        Raibert rejects no foot-off (see Controller.on_foot_off)."""
        xdot_lo = float(m.body_vel_lo[0])
        gamma = self.touchdown_angle(xdot_lo, m.stance_time, targets.xdot_des)
        self.log.append({"t_lo": m.t_lo, "gamma_td": gamma, "tau_s": self.stance_torque})
        return TorqueProgram(gamma_td=gamma, stance_torque=self.stance_torque)
