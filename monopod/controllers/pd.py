"""The fixed controllers: FixedPDController (the `pd` controller of the CLI, the benchmarks
and tests: flight PD (5) to a constant touchdown angle and a constant stance torque, no
adaptation; `steady_gait_defaults` gives its defaults for a set point) and
OpenLoopController (a piecewise-constant torque τ(t), e.g. an optimal control solution).

FixedPDController: a foot-off is accepted as a liftoff when the measured body moves up
(body_vel_lo[1] > 0); otherwise it is rejected as a rebound and the stance torque stays on.
"""
from __future__ import annotations

import math

import numpy as np

from monopod.controllers.base import (
    KD_FLIGHT,
    KP_FLIGHT,
    Controller,
    StanceMeasurement,
    Targets,
    TorqueProgram,
    check_torque,
)
from monopod.controllers.gait import RobotConstants
from monopod.controllers.raibert import default_stance_torque
from monopod.params import DetailedModelParams, SimpleModelParams, is_real_number


def steady_gait_defaults(robot: DetailedModelParams | SimpleModelParams,
                         targets: Targets) -> dict[str, float]:
    """The fixed PD controller's defaults at the set points `targets`.

    gamma_td is the neutral point of Eq. (6) for ẋ_des with the nominal stance time
    0.5 T_n = π √(m/k), γ_td = asin(ẋ_des · 0.5 T_n / (2 L)) (Eq. (9)): the foot lands where
    a steady gait at ẋ_des would put it, so the speed neither grows nor shrinks to first
    order. stance_torque is the robot's energy-neutral constant stance torque at
    (0.33 m, 0.8 m/s) (`raibert.default_stance_torque`: −1.65 Nm on the DM, −0.39 Nm on the
    SM). Neither adapts: the pd controller has no feedback from gait to gait.

    Parameters
    ----------
    robot : DetailedModelParams or SimpleModelParams
        The nominal robot.
    targets : Targets
        The set points (h_des in m, xdot_des in m/s).

    Returns
    -------
    dict
        ``gamma_td`` (rad) and ``stance_torque`` (Nm).
    """
    r = RobotConstants.of(robot)
    dx_neutral = targets.xdot_des * 0.5 * r.natural_period / 2.0   # Eq. (6)
    if not abs(dx_neutral) < r.L:
        raise ValueError(f"xdot_des = {targets.xdot_des} m/s: the neutral point "
                         f"{dx_neutral:.3f} m is beyond the leg's reach L = {r.L} m")
    return {"gamma_td": math.asin(dx_neutral / r.L),                # Eq. (9)
            "stance_torque": default_stance_torque(robot)}


class FixedPDController(Controller):
    """A fixed program: the flight PD (5) to a constant touchdown angle, a constant stance
    torque; no feedback from gait to gait.

    Parameters
    ----------
    gamma_td : float
        Flight PD target (rad, in (−π/2, π/2)).
    stance_torque : float
        Constant stance torque (Nm).
    slip_torque : float
        Torque for `slip_duration` after touchdown (Nm).
    slip_duration : float
        (s).
    kp, kd : float
        Gains of (5) (Nm/rad, Nms/rad).
    tau_max : float
        The robot's hip torque limit (Nm) that the stance and slip torques must respect
        (`base.check_torque`; the registry passes the robot's; inf: checked by the
        simulator against its robot).

    Attributes
    ----------
    calls : list of StanceMeasurement
        Every foot-off the simulator reported.
    """

    name = "pd"

    def __init__(self, gamma_td: float = 0.0, *, stance_torque: float = 0.0,
                 slip_torque: float = 0.0, slip_duration: float = 0.0,
                 kp: float = KP_FLIGHT, kd: float = KD_FLIGHT, tau_max: float = math.inf):
        stance_torque = check_torque(stance_torque, tau_max, "stance_torque", self.name)
        slip_torque = check_torque(slip_torque, tau_max, "slip_torque", self.name)
        if not (is_real_number(gamma_td) and abs(gamma_td) < math.pi / 2):
            raise ValueError(f"controller pd: gamma_td = {gamma_td!r} must be a number in "
                             "(-pi/2, pi/2) rad")
        for label, v in (("slip_duration", slip_duration), ("kp", kp), ("kd", kd)):
            if not (is_real_number(v) and v >= 0):
                raise ValueError(f"controller pd: {label} = {v!r} must be a number in [0, inf)")
        self.program = TorqueProgram(gamma_td=float(gamma_td), stance_torque=stance_torque,
                                     slip_torque=slip_torque,
                                     slip_duration=float(slip_duration), kp=float(kp),
                                     kd=float(kd))
        self.calls: list[StanceMeasurement] = []

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """The fixed program (see Controller.initial_program)."""
        return self.program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """The fixed program if the body moves up, else None (a rebound); see
        Controller.on_foot_off."""
        self.calls.append(m)
        return self.program if m.body_vel_lo[1] > 0.0 else None


class OpenLoopController(Controller):
    """An open-loop hip torque τ(t) (Nm), piecewise constant, for replaying a computed
    torque (e.g. an optimal control solution) in the hybrid simulator (Detailed Model).

    Parameters
    ----------
    t_knots : array_like
        Knot times (s, from the start of the run), strictly increasing.
    values : array_like
        Torques (Nm), one per knot: τ = values[k] on [t_knots[k], t_knots[k+1]),
        values[-1] after the last knot and values[0] before the first.

    No flight PD. The simulator applies the profile in every mode, saturated at τ_max
    rather than refused (an optimal control solution lies on its bound ±τ_max up to
    IPOPT's bound relaxation, ~1e-8 relative), and makes each knot a time event, so no
    integrator call straddles a torque step. Foot-offs are all accepted (the simulator still
    tells liftoffs from rebounds by the CoM velocity).
    """

    name = "open_loop"

    def __init__(self, t_knots, values):
        t = np.asarray(t_knots, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)):
            raise ValueError(f"t_knots must be a non-empty 1-D array of finite times (s), "
                             f"got shape {t.shape}")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("t_knots must be strictly increasing (s)")
        if v.shape != t.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"values must be finite torques (Nm), one per knot: shape "
                             f"{v.shape}, t_knots {t.shape}")
        self.t_knots, self.values = t, v
        self.program = TorqueProgram(gamma_td=0.0, kp=0.0, kd=0.0)

    def commanded_torque(self, t: float) -> float:
        """τ (Nm) at time t (s); at a knot the new value."""
        k = int(np.searchsorted(self.t_knots, t, side="right")) - 1
        return float(self.values[min(max(k, 0), len(self.values) - 1)])

    def next_command_change(self, t: float) -> float | None:
        """The first knot after t (s), or None."""
        k = int(np.searchsorted(self.t_knots, t, side="right"))
        return float(self.t_knots[k]) if k < len(self.t_knots) else None

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """A program with no PD (the torque is τ(t)); see Controller.initial_program."""
        return self.program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """Every foot-off accepted; see Controller.on_foot_off."""
        return self.program
