"""The Detailed Model's hip torque schedule: the controller's program over a gait.

The DAE's torque law is the generated `tracking_torque`,
τ = τ_ff + k_p (γ_ref − γ) + k_d (γ̇_ref − γ̇) saturated at robot.tau_max, with
τ_ff = τ_c + a polynomial piece and γ_ref a polynomial piece (γ̇_ref its derivative), each
evaluated in the DAE from the time since the piece's start (dm_dae.TORQUE_PARAMS). This
schedule says which constants and pieces are in force:

- in flight after an accepted foot-off (and at the start): τ_c = 0, the program's
  flight_torque_ff (default 0) and gamma_ref (default the constant γ_td) of the time since
  that foot-off, gains k_p, k_d: Eq. (5) when neither profile is given;
- after the controller's touchdown: τ_c = slip_torque for slip_duration, then
  stance_torque, plus stance_torque_ff of the time since touchdown, and the stance PD
  (stance_kp, stance_kd towards stance_gamma_ref; none by default).

A controller whose `commanded_torque(t)` is not None (an open-loop replay) sets the torque
in every mode instead, each of its steps a time event. Every breakpoint of a profile in
force where its piece changes is a time event ('program_knot'), so no integrator call
straddles two pieces.
"""
from __future__ import annotations

from bisect import bisect_right

from monopod.controllers.base import Controller, TorqueProgram
from monopod.controllers.profiles import PiecewisePolynomial
from monopod.sim.options import check_program

Piece = tuple[float, tuple[float, float, float, float]]
"""(start (s, the run's time), coefficients c_0 … c_3): a polynomial piece as the DAE takes
it, f(t) = Σ_k c_k (t − start)^k."""


def _piece(start: float, c: tuple[float, ...]) -> Piece:
    """The piece with a constant one's start at 0 s (where it starts does not change it),
    so that equal constants compare equal."""
    return (0.0, c) if c[1] == c[2] == c[3] == 0.0 else (start, c)


class Timeline:
    """A profile placed at an origin: the piece in force at each time of the run and the
    times at which it changes.

    Parameters
    ----------
    name : str
        The program's field (for the events table).
    profile : PiecewisePolynomial or None
        The profile, of the time since `origin`; None: the constant `default`.
    origin : float
        The run's time (s) at which the profile's time is 0.
    default : float
        The constant in force without a profile (its unit).
    """

    def __init__(self, name: str, profile: PiecewisePolynomial | None, origin: float,
                 default: float):
        self.name = name
        if profile is None:
            self.starts: tuple[float, ...] = ()
            self.pieces: list[Piece] = [_piece(0.0, (default, 0.0, 0.0, 0.0))]
            return
        # region 0 before the first breakpoint, region i + 1 piece i, the last after the end
        self.starts = tuple(origin + b for b in profile.breakpoints)
        c = profile.coefficients
        self.pieces = ([_piece(0.0, (c[0][0], 0.0, 0.0, 0.0))]
                       + [_piece(s, ci) for s, ci in zip(self.starts[:-1], c, strict=True)]
                       + [_piece(0.0, (profile.end_value(), 0.0, 0.0, 0.0))])

    def at(self, t: float) -> Piece:
        """The piece in force at t (s): a breakpoint belongs to the piece it starts."""
        return self.pieces[bisect_right(self.starts, t)]

    def knots(self) -> list[tuple[float, int]]:
        """(time (s), index of the piece it starts; the number of pieces for the hold after
        the last) of every breakpoint where the piece changes."""
        return [(s, i) for i, s in enumerate(self.starts)
                if self.pieces[i + 1] != self.pieces[i]]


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
        self._start_flight(0.0)

    def _start_flight(self, origin: float) -> None:
        """The flight program's (feed-forward, reference) from origin (s)."""
        p = self.program
        self._follow(origin, Timeline("flight_torque_ff", p.flight_torque_ff, origin, 0.0),
                     Timeline("gamma_ref", p.gamma_ref, origin, p.gamma_td))

    def _follow(self, t: float, *timelines: Timeline) -> None:
        """Follow `timelines` from t (s): their breakpoints up to t are past (the pieces in
        force at t start there), the later ones wait to be logged."""
        self.timelines = timelines
        self.pending = sorted((s, line.name, i) for line in timelines
                              for s, i in line.knots() if s > t)

    def torque_args(self, t: float) -> tuple[float, ...]:
        """The torque law's parameters at t (s), in the order of dm_dae.TORQUE_PARAMS:
        tau_c (Nm), kp (Nm/rad), kd (Nms/rad), then the feed-forward piece's start (s) and
        coefficients (Nm/s^k), the reference piece's start (s) and coefficients (rad/s^k)."""
        commanded = self.controller.commanded_torque(t)
        if commanded is not None:
            return (commanded, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        p = self.program
        ff, ref = (line.at(t) for line in self.timelines)
        if self.pd_active:
            tau_c, kp, kd = 0.0, p.kp, p.kd
        else:
            in_slip = self.t_touchdown is not None and t < self.t_touchdown + p.slip_duration
            tau_c = p.slip_torque if in_slip else p.stance_torque
            kp, kd = p.stance_kp, p.stance_kd
        return (tau_c, kp, kd, ff[0], *ff[1], ref[0], *ref[1])

    def time_events(self, t: float) -> list[tuple[float, str]]:
        """After t (s): the open-loop torque's next step ('torque_knot'), the switch from
        the slip torque to the stance torque after the controller's touchdown
        ('program_switch') and the breakpoints of the profiles in force ('program_knot')."""
        out = []
        step = self.controller.next_command_change(t)
        if step is not None:
            out.append((step, "torque_knot"))
        t_switch = self._switch_time()
        if t_switch is not None and t_switch > t:
            out.append((t_switch, "program_switch"))
        if self.pending:
            # now, for a breakpoint that a chunk reached without its event (a chunk's end
            # that rounds onto it): logged at once
            out.append((max(self.pending[0][0], t), "program_knot"))
        return out

    def _switch_time(self) -> float | None:
        """The end of the slip compensation (s) after the controller's touchdown, or None."""
        if not self.pd_active and self.t_touchdown is not None and self.program.slip_duration > 0:
            return self.t_touchdown + self.program.slip_duration
        return None

    def switches_at(self, t: float) -> bool:
        """Whether the slip torque gives way to the stance torque at t (s)."""
        return self._switch_time() == t

    def knots_due(self, t: float) -> list[tuple[str, int]]:
        """(profile, index of the piece it starts) of every breakpoint not yet logged up to
        t (s), now taken as logged."""
        due = [(name, i) for s, name, i in self.pending if s <= t]
        self.pending = [knot for knot in self.pending if knot[0] > t]
        return due

    def start_stance_program(self, t: float) -> None:
        """The controller's touchdown at t (s): the flight PD stops, the stance program starts."""
        self.t_touchdown = t
        self.pd_active = False
        p = self.program
        self._follow(t, Timeline("stance_torque_ff", p.stance_torque_ff, t, 0.0),
                     Timeline("stance_gamma_ref", p.stance_gamma_ref, t, 0.0))

    def accept(self, program: TorqueProgram, t: float) -> None:
        """A program the controller returned at an accepted foot-off at t (s): its flight
        starts (the PD towards its γ_td, or its profiles of the time since t)."""
        check_program(program, self.controller, self.tau_max)
        self.program = program
        self.pd_active = True
        self.t_touchdown = None
        self._start_flight(t)
