"""What the gait-feedback controllers (Raibert, MP, x-MP-II) share.

`RobotConstants`: the nominal robot numbers a controller may know (masses, leg, limits),
never terrain parameters. The helpers turn a `StanceMeasurement` of gait j−1 into the
quantities of Section 4: estimated apex (37), rebound test (51), ground and damping losses
(32), (33), (49) and the flight actuator work (48). The closed forms themselves (42), (27),
(31), (45)-(50) are generated (monopod/controllers/closed_forms.py).

Notation as in base.py: q = [l, γ, x_ft, y_ft] (m, rad, m, m), body = hip mass; energies J.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from monopod.controllers.base import StanceMeasurement, TorqueProgram
from monopod.params import DetailedModelParams, SimpleModelParams


@dataclass(frozen=True, kw_only=True)
class RobotConstants:
    """Nominal robot data available to a controller.

    Parameters
    ----------
    mass : float
        M of the DM (= M', Section 4) or m_b of the SM (kg).
    L : float
        Leg free length (m).
    k : float
        Leg spring (N/m).
    b : float
        Leg damping (Ns/m).
    I_l : float
        Leg inertia (kg m², 0 for the SM).
    tau_max : float
        Hip torque limit (Nm, inf for the SM, which has none).
    g : float
        Gravity (m/s²).
    """

    mass: float
    L: float
    k: float
    b: float
    I_l: float
    tau_max: float
    g: float

    @classmethod
    def of(cls, robot: DetailedModelParams | SimpleModelParams) -> RobotConstants:
        """The nominal data of a Detailed Model (Table 4) or Simple Model robot.

        Parameters
        ----------
        robot : DetailedModelParams or SimpleModelParams

        Returns
        -------
        RobotConstants
        """
        if isinstance(robot, DetailedModelParams):
            return cls(mass=robot.M, L=robot.L, k=robot.k, b=robot.b_l, I_l=robot.I_l,
                       tau_max=robot.tau_max, g=robot.g)
        if isinstance(robot, SimpleModelParams):
            return cls(mass=robot.m_b, L=robot.L, k=robot.k, b=robot.b, I_l=0.0,
                       tau_max=math.inf, g=robot.g)
        raise ValueError(f"robot = {robot!r} must be DetailedModelParams or SimpleModelParams")

    @property
    def natural_period(self) -> float:
        """T_n = 2π √(M/k), Eq. (51) (s)."""
        return 2.0 * math.pi * math.sqrt(self.mass / self.k)

    def saturate(self, tau: float) -> float:
        """The torque `tau` (Nm) clipped to |τ| ≤ τ_max (Nm)."""
        return max(-self.tau_max, min(self.tau_max, tau))


def is_rebound(m: StanceMeasurement, robot: RobotConstants) -> bool:
    """Table 2 step 1 / (d): a contact of Δt_s ≤ 0.5 T_n was a rebound, Eq. (51)."""
    return m.stance_time <= 0.5 * robot.natural_period


def short_contact(m: StanceMeasurement, robot: RobotConstants) -> str | None:
    """Table 2 step 1 and (d), (51): what a contact of Δt_s ≤ 0.5 T_n was.

    Parameters
    ----------
    m : StanceMeasurement
        The contact that just ended.
    robot : RobotConstants
        The nominal robot (its natural period T_n).

    Returns
    -------
    str or None
        None for a stance; 'graze' with the body rising (the foot only touched the ground
        in flight, e.g. a crater's rim: the former program should stay, so that the flight
        PD (5) keeps servoing the leg); 'rebound' with the body coming down (the foot-off
        is rejected: the stance goes on).
    """
    if not is_rebound(m, robot):
        return None
    return "graze" if float(m.body_vel_lo[1]) > 0.0 else "rebound"


class KeepsProgramOverShortContacts:
    """What a controller that keeps its program in force answers to a short contact
    (`short_contact`, Table 2 step 1 and (d), (51)): a graze hands back the program in force
    (`_program`, None before the first), so that the flight PD (5) keeps servoing the leg; a
    rebound, or a graze before any program, is rejected (None: the stance goes on).
    `grazes` and `rejected` count them; the controller sets both to 0 and `_program`."""

    grazes: int
    rejected: int
    _program: TorqueProgram | None

    def _answer_short_contact(self, contact: str) -> TorqueProgram | None:
        """The answer to a short contact of kind `contact` ('graze' or 'rebound')."""
        if contact == "graze" and self._program is not None:
            self.grazes += 1
            return self._program
        self.rejected += 1
        return None


def ballistic_apex(y_lo: float, ydot_lo: float, g: float) -> float:
    """y_apex,est = y_lo + ẏ_lo² / (2g), Eq. (37) (m), from the body's liftoff height (m) and
    vertical speed (m/s)."""
    return float(y_lo + ydot_lo ** 2 / (2.0 * g))


def apex_estimate(m: StanceMeasurement, g: float) -> float:
    """y_apex,est^j of Eq. (37) (m) from the measured liftoff of gait j−1."""
    return ballistic_apex(m.body_pos_lo[1], m.body_vel_lo[1], g)


def ground_dissipation(m: StanceMeasurement) -> float:
    """E_gdis^{j−1} = |∫ F_g ẏ_ft dt| + |∫ F_t ẋ_ft dt| over the stance, Eq. (32) (J)."""
    return abs(m.ground_work_normal) + abs(m.ground_work_tangential)


def stance_damping(m: StanceMeasurement) -> float:
    """E_damp,s^{j−1} = ∫ b_l l̇² dt + ∫ b_h γ̇² dt over the stance, Eq. (33) (J)."""
    return m.leg_damping_stance + m.hip_damping_stance


def gait_damping(m: StanceMeasurement) -> float:
    """E_damp^{j−1}: the viscous losses over the whole gait t_lo^{j−2} … t_lo^{j−1},
    Eq. (49) (J)."""
    return stance_damping(m) + m.leg_damping_flight + m.hip_damping_flight


def flight_actuator_work(m: StanceMeasurement) -> float:
    """E_m,f^{j−1} = ∫ τ γ̇ dt over the flight phase of gait j−1, Eq. (48) (J).

    Open point 2: the printed limits t_lo^{j−2} … t_lo^{j−1} span the whole gait, the text
    says "during the flight phase". We read it as the flight phase only: the stance work of
    gait j−1 is already paid for in E_lo^{j−1}, and subtracting it again would break the
    energy balance (47) (tests/controllers/test_closed_loop.py shows the flight reading
    closes the balance on simulated gaits and the whole-gait reading misses by the stance work).
    """
    return m.actuator_work_flight


# below this speed set point (m/s) x-MP-II's (42) and MP's (14) steer the apex height
# through a forward-speed coupling that vanishes: the paper's controllers then take their
# program from the low-speed guard (controllers/low_speed.py)
LOW_SPEED_GUARD_MPS = 0.1
