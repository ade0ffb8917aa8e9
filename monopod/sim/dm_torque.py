"""The Detailed Model's hip torque schedule: the controller's program over a gait.

The PD law (5) towards γ_td after an accepted foot-off (and at the start); after the
controller's touchdown the program's slip_torque for slip_duration, then stance_torque;
saturated at robot.tau_max inside the DAE. A controller whose `commanded_torque(t)` is not
None (an open-loop replay) sets the torque in every mode instead, each of its steps a time
event.
"""
from __future__ import annotations

from monopod.controllers.base import Controller, TorqueProgram
from monopod.sim.options import check_program


class TorqueSchedule:
    """The torque program in force and where the gait is in it.

    Parameters
    ----------
    controller : Controller
        Gives the programs (and possibly an open-loop torque).
    program : TorqueProgram
        The controller's initial program.
    tau_max : float
        The robot's torque limit (Nm) the programs must respect.
    """

    def __init__(self, controller: Controller, program: TorqueProgram, tau_max: float):
        check_program(program, controller, tau_max)
        self.controller, self.program, self.tau_max = controller, program, tau_max
        self.pd_active = True   # flight PD (after an accepted foot-off / at start)
        # the controller's touchdown (s): the first after its accepted foot-off, None before
        self.t_touchdown: float | None = None

    def torque_args(self, t: float) -> tuple[float, float, float, float]:
        """(tau_c (Nm), kp (Nm/rad), kd (Nms/rad), gamma_td (rad)) of the torque law at t (s)."""
        commanded = self.controller.commanded_torque(t)
        if commanded is not None:
            return commanded, 0.0, 0.0, 0.0
        p = self.program
        if self.pd_active:
            return 0.0, p.kp, p.kd, p.gamma_td
        if self.t_touchdown is not None and t < self.t_touchdown + p.slip_duration:
            return p.slip_torque, 0.0, 0.0, 0.0
        return p.stance_torque, 0.0, 0.0, 0.0

    def time_events(self, t: float) -> list[tuple[float, str]]:
        """After t (s): the open-loop torque's next step ('torque_knot') and the switch from
        the slip torque to the stance torque after the controller's touchdown
        ('program_switch')."""
        out = []
        step = self.controller.next_command_change(t)
        if step is not None:
            out.append((step, "torque_knot"))
        if not self.pd_active and self.t_touchdown is not None and self.program.slip_duration > 0:
            t_switch = self.t_touchdown + self.program.slip_duration
            if t_switch > t:
                out.append((t_switch, "program_switch"))
        return out

    def start_stance_program(self, t: float) -> None:
        """The controller's touchdown at t (s): the flight PD stops, the stance program starts."""
        self.t_touchdown = t
        self.pd_active = False

    def accept(self, program: TorqueProgram) -> None:
        """A program the controller returned at an accepted foot-off: the flight PD towards
        its γ_td starts."""
        check_program(program, self.controller, self.tau_max)
        self.program = program
        self.pd_active = True
        self.t_touchdown = None
