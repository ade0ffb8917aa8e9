"""The MultiPart controller (MP), Section 2 (b), Eqs. (10)-(15).

At every foot-off: the touchdown angle γ_td = f(liftoff state, ẋ_des, h_des) of (14) for the
apex target and a constant stance torque τ_s = g(liftoff state, ẋ_des, h_des, γ_td) of (15)
for the speed target, both derived in derive/mp.py and generated. MP knows only the nominal
Simple Model: m_b (the DM's body mass M), k, b (the DM's b_l), and its stance-time estimate
is the nominal half period π √(m_b/k) of (27), not a measurement; it assumes rigid ground
and no rebounds (no rejection), as in the paper. Torques saturate at τ_max. Below 0.1 m/s
(|ẋ_des| < gait.LOW_SPEED_GUARD_MPS), where (14), (15) are undefined, the program comes
from the low-speed guard (low_speed module).
"""
from __future__ import annotations

import math

from monopod.controllers import closed_forms
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import RobotConstants, ballistic_apex
from monopod.controllers.low_speed import LowSpeedGuard, flight_speed, is_low_speed
from monopod.params import DetailedModelParams, SimpleModelParams


class MPController(Controller):
    """MultiPart, Eqs. (10)-(15), from the generated mp_touchdown_angle and mp_stance_torque.

    Parameters
    ----------
    robot : DetailedModelParams or SimpleModelParams
        The nominal robot; MP uses its mass, spring, damping and the nominal stance time
        π √(m/k).

    Attributes
    ----------
    log : list of dict
        Per foot-off: t_lo (s), gamma_td (rad), clipped, tau_unsaturated (Nm), kept.
    """

    name = "mp"

    def __init__(self, robot: DetailedModelParams | SimpleModelParams):
        self.robot = RobotConstants.of(robot)
        # kg; the leg's mass enters only the low-speed guard's flight speed (0 on the SM)
        self.leg_mass = robot.m_l if isinstance(robot, DetailedModelParams) else 0.0
        self.stance_time = 0.5 * self.robot.natural_period  # π √(m_b/k), s
        self.log: list[dict] = []
        self._low_speed = LowSpeedGuard(self.robot)
        self._program: TorqueProgram | None = None

    def program(self, targets: Targets, xdot_lo: float, y_lo: float,
                ydot_lo: float) -> tuple[TorqueProgram, dict]:
        """γ_td (14) and τ_s (15) from the body's liftoff state; below the guard speed the
        low-speed guard's program (low_speed module).

        Parameters
        ----------
        targets : Targets
            The set points (m, m/s).
        xdot_lo, y_lo, ydot_lo : float
            The body's forward speed (m/s), height (m) and vertical speed (m/s) at liftoff.

        Returns
        -------
        (TorqueProgram, dict)
            The program (τ_s saturated at τ_max) and what was computed (gamma_td in rad,
            clipped, tau_unsaturated in Nm, kept: True when the apex estimate is outside the
            domain of (14) and the former program is kept).
        """
        r = self.robot
        common = dict(m_b=r.mass, k=r.k, b=r.b, L=r.L, g=r.g, xdot_des=targets.xdot_des,
                      dt_stance=self.stance_time, y_lo=y_lo, ydot_lo=ydot_lo)
        if is_low_speed(targets.xdot_des):
            # (14), (15) steer the height through the forward speed, which vanishes at rest
            # (there (14) asked for ~64° and (15) for −105 Nm): the low-speed guard
            prog = self._low_speed.program(targets.h_des, targets.xdot_des, y_lo, ydot_lo,
                                           xdot_lo)
            return prog, {"gamma_td": prog.gamma_td, "clipped": False,
                          "tau_unsaturated": prog.stance_torque, "kept": False,
                          "low_speed_guard": True}
        self._low_speed.stop()
        apex = ballistic_apex(y_lo, ydot_lo, r.g)                     # (37), the domain of (14)
        if not (apex > r.L and targets.h_des > r.L):
            if self._program is None:
                raise ValueError(f"targets.h_des = {targets.h_des} m and the apex estimate "
                                 f"{apex:.4f} m must exceed the leg length L = {r.L} m")
            return self._program, {"kept": True}
        td = closed_forms.call("mp_touchdown_angle", h_des=targets.h_des, **common)  # (14)
        gamma = td["gamma_td"]
        tau = closed_forms.call("mp_stance_torque", gamma_td=gamma, xdot_lo=xdot_lo,
                                **common)["tau_s"]                                # (15)
        info = {"gamma_td": gamma, "clipped": abs(td["r_over_R"]) > 1.0,
                "tau_unsaturated": tau, "kept": False}
        return TorqueProgram(gamma_td=gamma, stance_torque=r.saturate(tau)), info

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """Before the first gait: as if the last liftoff had left the body at the targets
        (apex h_des, speed ẋ_des): y_lo = L, ẏ_lo = √(2 g (h_des − L)); below the guard
        speed the neutral point (6) of ẋ_des with no stance torque (low_speed module)."""
        r = self.robot
        if not targets.h_des > r.L:
            raise ValueError(f"targets.h_des = {targets.h_des} m must exceed L = {r.L} m")
        if is_low_speed(targets.xdot_des):
            self._program = self._low_speed.start(targets.xdot_des)
            return self._program
        ydot = math.sqrt(2.0 * r.g * (targets.h_des - r.L))
        self._program, _ = self.program(targets, targets.xdot_des, r.L, ydot)
        return self._program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram:
        """(14), (15) from the measured liftoff; MP rejects no foot-off (see
        Controller.on_foot_off)."""
        xdot_lo = float(m.body_vel_lo[0])
        if is_low_speed(targets.xdot_des):
            # the guard's speed: the robot's centre of mass, which the leg's swing leaves alone
            xdot_lo = flight_speed(m, self.robot.mass, self.leg_mass)
        prog, info = self.program(targets, xdot_lo, float(m.body_pos_lo[1]),
                                  float(m.body_vel_lo[1]))
        self.log.append({"t_lo": m.t_lo, **info})
        self._program = prog
        return prog
