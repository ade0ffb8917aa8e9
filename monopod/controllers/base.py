"""The controller interface: what the simulator gives a controller and what it gets back.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m) for both models (the SM has y_ft = 0 and
no leg dynamics in flight). A gait runs from one accepted liftoff to the next.

The simulator calls a controller
- once before the run (`initial_program`), and
- at every foot-off, i.e. when the ground force reaches zero with the foot moving up
  (`on_foot_off`). The controller sees only sensor quantities (`StanceMeasurement`:
  ground-force integrals, leg angle and length, body-state estimate), never terrain
  parameters. It returns the program for the next gait, or None to reject the foot-off as
  a rebound (Table 2, step 1): the stance program then stays active and the measurement
  of the next foot-off starts again from the same touchdown.

The program is applied by the simulator: in flight the PD law (5) towards `gamma_td`; after
touchdown `slip_torque` for `slip_duration` seconds (Table 2 (c)), then the constant
`stance_torque`. One rule bounds the stance torques of every controller (`check_torque`):
a stance or slip torque beyond the robot's τ_max is refused, by the controllers that are
given one (pd, raibert) and by the simulator for every program. The PD law (5) and an
open-loop τ(t) are saturated at τ_max by the simulator.

A program may also vary in time (Detailed Model only): in flight
τ = τ_ff,flight(s) + k_p (γ_ref(s) − γ) + k_d (γ̇_ref(s) − γ̇), s the time since the
foot-off that started the program, with γ_ref = γ_td and τ_ff,flight = 0 where not given
(then it is (5)); in stance the slip or stance torque plus τ_ff(t − t_td) and, with stance
gains, a PD on a stance leg-angle reference. Each is a `PiecewisePolynomial`; the simulator
evaluates its pieces inside the DAE (the generated `tracking_torque`), saturated at τ_max,
and makes every breakpoint a time event ('program_knot').
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from monopod.controllers.profiles import PiecewisePolynomial
from monopod.params import is_real_number

KP_FLIGHT = 150.0  # Nm/rad, Eq. (5)
KD_FLIGHT = 2.4    # Nms/rad, Eq. (5)


def check_torque(value, tau_max: float, parameter: str, controller: str) -> float:
    """The stance-torque rule of every controller: a torque (Nm) a controller is set up
    with or programs for the stance is a finite number with |τ| <= τ_max, the robot's hip
    torque limit (Nm; inf for the Simple Model, which has none).

    Parameters
    ----------
    value : float
        The torque (Nm); numpy scalars accepted, booleans refused.
    tau_max : float
        The robot's limit (Nm).
    parameter, controller : str
        Names for the message (e.g. "stance_torque", "pd").

    Returns
    -------
    float
        The torque, as a float.

    Raises
    ------
    ValueError
        Naming the parameter, the controller and the interval.
    """
    if not is_real_number(value):
        raise ValueError(f"controller {controller}: {parameter} = {value!r} must be a finite "
                         "number (Nm)")
    if abs(value) > tau_max:
        raise ValueError(f"controller {controller}: {parameter} = {value!r} Nm must lie in "
                         f"[-{tau_max:g}, {tau_max:g}] Nm (the robot's tau_max)")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class TorqueProgram:
    """The controller's command until its next call.

    The first six fields make the paper's program (module docstring); the others, all
    optional, make it vary in time (Detailed Model only). A program without them, or with
    their neutral values (no feed-forward torques, γ_ref the constant γ_td, no stance
    gains), is applied exactly as the paper's.

    Parameters
    ----------
    gamma_td : float
        Touchdown leg angle, the flight PD's target (rad, from the vertical); with
        `gamma_ref` given, the angle the reference means to land at (not applied).
    stance_torque : float
        Constant stance torque τ_s (Nm).
    slip_torque : float
        Torque applied during the first `slip_duration` after touchdown (Nm).
    slip_duration : float
        Duration of the slip compensation (s), Table 2 (c).
    kp, kd : float
        Gains of the flight PD (5) (Nm/rad, Nms/rad).
    gamma_ref : PiecewisePolynomial, optional
        The flight's leg-angle reference γ_ref(s) (rad) of the time s (s) since the foot-off
        that started the program (t = 0 for the initial program); its rate γ̇_ref is its
        derivative. None: the constant γ_td.
    flight_torque_ff : PiecewisePolynomial, optional
        Feed-forward torque τ_ff,flight(s) (Nm) of the flight, added to the PD; None: 0.
    stance_torque_ff : PiecewisePolynomial, optional
        Feed-forward torque τ_ff(t − t_td) (Nm) of the time since the controller's touchdown,
        added to the slip and stance torques in the whole stance; None: 0.
    stance_gamma_ref : PiecewisePolynomial, optional
        A leg-angle reference (rad) of the time since touchdown for the stance PD; needed
        when a stance gain is > 0.
    stance_kp, stance_kd : float
        Gains of that stance PD (Nm/rad, Nms/rad; 0: none).
    """

    gamma_td: float
    stance_torque: float = 0.0
    slip_torque: float = 0.0
    slip_duration: float = 0.0
    kp: float = KP_FLIGHT
    kd: float = KD_FLIGHT
    gamma_ref: PiecewisePolynomial | None = None
    flight_torque_ff: PiecewisePolynomial | None = None
    stance_torque_ff: PiecewisePolynomial | None = None
    stance_gamma_ref: PiecewisePolynomial | None = None
    stance_kp: float = 0.0
    stance_kd: float = 0.0

    #: the optional fields that hold a PiecewisePolynomial
    PROFILES = ("gamma_ref", "flight_torque_ff", "stance_torque_ff", "stance_gamma_ref")

    def check_torques(self, tau_max: float, controller: str) -> None:
        """Refuse a stance or slip torque beyond τ_max (Nm) by `check_torque` (the
        feed-forward profiles are saturated by the simulator, not refused)."""
        for parameter in ("stance_torque", "slip_torque"):
            check_torque(getattr(self, parameter), tau_max, parameter, controller)

    @property
    def varies_in_time(self) -> bool:
        """Whether any profile is given or a stance gain is set."""
        return (any(getattr(self, name) is not None for name in self.PROFILES)
                or self.stance_kp != 0.0 or self.stance_kd != 0.0)


@dataclass(frozen=True)
class Targets:
    """Set points active at the time of the call.

    Parameters
    ----------
    h_des : float
        Apex height of the body (m).
    xdot_des : float
        Forward speed at the apex (m/s).
    """

    h_des: float
    xdot_des: float

    #: set points beyond these (m, m/s) are refused as not physical for a hopping robot
    MAX_HEIGHT_M = 100.0
    MAX_SPEED_MPS = 100.0

    def __post_init__(self) -> None:
        for name, value, bound in (("h_des", self.h_des, self.MAX_HEIGHT_M),
                                   ("xdot_des", self.xdot_des, self.MAX_SPEED_MPS)):
            if not is_real_number(value) or abs(value) > bound:
                unit = "m" if name == "h_des" else "m/s"
                raise ValueError(f"Targets.{name} = {value!r} must be a finite number of "
                                 f"magnitude <= {bound:g} {unit}")
            object.__setattr__(self, name, float(value))
        if self.h_des <= 0.0:
            raise ValueError(f"Targets.h_des = {self.h_des!r} m must be > 0")


@dataclass(frozen=True, kw_only=True)
class StanceMeasurement:
    """Sensor data of the stance that just ended at foot-off (gait j−1 for the controller).

    Times in s, states q = [l, γ, x_ft, y_ft], qdot their rates. Body = the hip mass M
    (Eqs. (24)-(25)); body_* are [x, y] and [ẋ, ẏ] estimates. Energies in J, all ≥ 0 for
    dissipation: ground_work_* are the signed integrals of (32) before the absolute value.
    """

    t_prev_lo: float             # start of the gait (previous accepted liftoff)
    t_td: float                  # touchdown that started this stance
    t_lo: float                  # this foot-off
    q_td: np.ndarray
    qdot_td: np.ndarray
    q_lo: np.ndarray
    qdot_lo: np.ndarray
    body_pos_lo: np.ndarray
    body_vel_lo: np.ndarray
    y_body_min: float            # lowest body height during the stance, (29)
    ground_work_normal: float    # ∫ F_g ẏ_ft dt over the stance, (32)
    ground_work_tangential: float  # ∫ F_t ẋ_ft dt over the stance, (32)
    leg_damping_stance: float    # ∫ b_l l̇² dt over the stance, (33)
    hip_damping_stance: float    # ∫ b_h γ̇² dt over the stance, (33)
    leg_damping_flight: float    # ∫ b_l l̇² dt over the flight before this stance, (49)
    hip_damping_flight: float    # ∫ b_h γ̇² dt over that flight, (49)
    actuator_work_flight: float  # ∫ τ γ̇ dt over that flight, (48)
    actuator_work_stance: float  # ∫ τ γ̇ dt over the stance
    slip_duration: float         # time after touchdown before the foot first sticks (Table 2 (c))
    stride: float = float("nan")  # x_ft at this foot-off − x_ft at t_prev_lo (m); NaN: unknown

    @property
    def mean_speed(self) -> float:
        """The gait's mean forward speed, stride / (t_lo − t_prev_lo) (m/s), measured by its
        footholds (what the acceptance judges); NaN where the stride is unknown."""
        duration = float(self.t_lo - self.t_prev_lo)
        return float(self.stride) / duration if duration > 0.0 else float("nan")

    @property
    def stance_time(self) -> float:
        """Δt_s = t_lo − t_td, Eq. (28)."""
        return self.t_lo - self.t_td


class Controller(ABC):
    """A single-actuator hopping controller (flight PD, Raibert, MP, x-MP-II).

    A subclass implements the two methods below; the registry
    `monopod.controllers.CONTROLLERS` names it for the CLI and the studies.
    """

    name: str = "controller"

    @abstractmethod
    def initial_program(self, targets: Targets) -> TorqueProgram:
        """The program before the first gait (the paper's "approximate initial values").

        Parameters
        ----------
        targets : Targets
            The set points at t = 0 (m, m/s).

        Returns
        -------
        TorqueProgram
        """

    @abstractmethod
    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """The program for the next gait, at a foot-off.

        Parameters
        ----------
        m : StanceMeasurement
            Sensor data of the stance that just ended.
        targets : Targets
            The set points in force (m, m/s).

        Returns
        -------
        TorqueProgram or None
            None treats this foot-off as a rebound: the stance program stays on.
        """

    def commanded_torque(self, t: float) -> float | None:
        """A torque τ(t) (Nm) that replaces the program's laws in every mode, or None.

        Parameters
        ----------
        t : float
            Time since the start of the run (s).

        Returns
        -------
        float or None
            The hip torque (Nm, saturated at τ_max by the simulator), or None (the default:
            the program's flight PD and stance torques apply).
        """
        return None

    def next_command_change(self, t: float) -> float | None:
        """The first time (s) after t at which `commanded_torque` changes, or None.

        The simulator makes it a time event, so no integrator call straddles a torque step.
        """
        return None
