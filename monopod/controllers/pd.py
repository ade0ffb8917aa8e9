"""The fixed controller of tests and benchmarks: flight PD (5) to a constant touchdown angle
and a constant stance torque, no adaptation.

A foot-off is accepted as a liftoff when the measured body moves up (body_vel_lo[1] > 0);
otherwise it is rejected as a rebound and the stance torque stays on.
"""
from __future__ import annotations

import math

from monopod.controllers.base import (KD_FLIGHT, KP_FLIGHT, Controller, StanceMeasurement,
                                      Targets, TorqueProgram)


class FixedPDController(Controller):
    """gamma_td (rad): flight PD target; stance_torque (Nm); optional slip_torque (Nm) for
    slip_duration (s) after touchdown; kp (Nm/rad), kd (Nms/rad) of (5)."""

    name = "pd"

    def __init__(self, gamma_td: float = 0.0, stance_torque: float = 0.0,
                 slip_torque: float = 0.0, slip_duration: float = 0.0,
                 kp: float = KP_FLIGHT, kd: float = KD_FLIGHT):
        for label, v in (("gamma_td", gamma_td), ("stance_torque", stance_torque),
                         ("slip_torque", slip_torque)):
            if not math.isfinite(v):
                raise ValueError(f"{label} = {v!r} must be finite")
        if not abs(gamma_td) < math.pi / 2:
            raise ValueError(f"gamma_td = {gamma_td!r} must be in (-pi/2, pi/2) rad")
        for label, v in (("slip_duration", slip_duration), ("kp", kp), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{label} = {v!r} must be in [0, inf)")
        self.program = TorqueProgram(gamma_td=gamma_td, stance_torque=stance_torque,
                                     slip_torque=slip_torque, slip_duration=slip_duration,
                                     kp=kp, kd=kd)
        self.calls: list[StanceMeasurement] = []

    def initial_program(self, targets: Targets) -> TorqueProgram:
        return self.program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        self.calls.append(m)
        return self.program if m.body_vel_lo[1] > 0.0 else None
