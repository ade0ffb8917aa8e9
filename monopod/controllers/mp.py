"""The MultiPart controller (MP), Section 2 (b), Eqs. (10)-(15).

At every foot-off: the touchdown angle γ_td = f(liftoff state, ẋ_des, h_des) of (14) for the
apex target and a constant stance torque τ_s = g(liftoff state, ẋ_des, h_des, γ_td) of (15)
for the speed target, both derived in derive/mp.py and generated. MP knows only the nominal
Simple Model: m_b (the DM's body mass M), k, b (the DM's b_l), and its stance-time estimate
is the nominal half period π √(m_b/k) of (27), not a measurement; it assumes rigid ground
and no rebounds (no rejection), as in the paper. Torques saturate at τ_max.
"""
from __future__ import annotations

import math

from monopod.controllers import closed_forms
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import (
    LOW_SPEED_GUARD_MPS,
    RobotConstants,
    ballistic_apex,
    foot_placement_angle,
)
from monopod.controllers.raibert import RAIBERT_KX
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
        self.stance_time = 0.5 * self.robot.natural_period  # π √(m_b/k), s
        self.log: list[dict] = []
        self._program: TorqueProgram | None = None

    def program(self, targets: Targets, xdot_lo: float, y_lo: float,
                ydot_lo: float) -> tuple[TorqueProgram, dict]:
        """γ_td (14) and τ_s (15) from the body's liftoff state.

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
        apex = ballistic_apex(y_lo, ydot_lo, r.g)                     # (37), the domain of (14)
        if not (apex > r.L and targets.h_des > r.L):
            if self._program is None:
                raise ValueError(f"targets.h_des = {targets.h_des} m and the apex estimate "
                                 f"{apex:.4f} m must exceed the leg length L = {r.L} m")
            return self._program, {"kept": True}
        if abs(targets.xdot_des) < LOW_SPEED_GUARD_MPS:
            # (14) steers the height through the forward speed, which vanishes at rest: there
            # it asked for ~64° and (15) for −105 Nm. Guard: Raibert's foot placement (6)-(7),
            # no stance torque (see gait.LOW_SPEED_GUARD_MPS)
            gamma = foot_placement_angle(xdot_lo, targets.xdot_des, self.stance_time, r.L,
                                         RAIBERT_KX)
            return (TorqueProgram(gamma_td=gamma, stance_torque=0.0),
                    {"gamma_td": gamma, "clipped": False, "tau_unsaturated": 0.0,
                     "kept": False, "low_speed_guard": True})
        td = closed_forms.call("mp_touchdown_angle", h_des=targets.h_des, **common)  # (14)
        gamma = td["gamma_td"]
        tau = closed_forms.call("mp_stance_torque", gamma_td=gamma, xdot_lo=xdot_lo,
                                **common)["tau_s"]                                # (15)
        info = {"gamma_td": gamma, "clipped": abs(td["r_over_R"]) > 1.0,
                "tau_unsaturated": tau, "kept": False}
        return TorqueProgram(gamma_td=gamma, stance_torque=r.saturate(tau)), info

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """Before the first gait: as if the last liftoff had left the body at the targets
        (apex h_des, speed ẋ_des): y_lo = L, ẏ_lo = √(2 g (h_des − L))."""
        r = self.robot
        if not targets.h_des > r.L:
            raise ValueError(f"targets.h_des = {targets.h_des} m must exceed L = {r.L} m")
        ydot = math.sqrt(2.0 * r.g * (targets.h_des - r.L))
        self._program, _ = self.program(targets, targets.xdot_des, r.L, ydot)
        return self._program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram:
        """(14), (15) from the measured liftoff; MP rejects no foot-off (see
        Controller.on_foot_off)."""
        prog, info = self.program(targets, float(m.body_vel_lo[0]), float(m.body_pos_lo[1]),
                                  float(m.body_vel_lo[1]))
        self.log.append({"t_lo": m.t_lo, **info})
        self._program = prog
        return prog
