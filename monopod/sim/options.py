"""Inputs of a simulation: numerical options, initial states, set-point schedules.

States use the notation of Eqs. (24)-(26): q = [l, γ, x_ft, y_ft] (m, rad, m, m) for the
Detailed Model, the body state [x, y, ẋ, ẏ] (m, m/s) for the Simple Model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from monopod.controllers.base import Targets, TorqueProgram
from monopod.params import DetailedModelParams, SimpleModelParams
from monopod.sim.events import SOLVERS

FUNCTION_SOURCES = ("serialized", "compiled")   # SimOptions.functions


# --- inputs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class SimOptions:
    """Numerical settings.

    rtol, atol: integrator tolerances; event_tol (s): event location accuracy; dt_flight,
    dt_contact (s): largest spacing of the output grid on which guards are checked (and
    samples recorded) in flight and in contact; n_grid: grid points of the shortest
    integrator chunk (the DM's longer chunks, up to events.GRID_MULTIPLES[-1] times as long,
    take grids of proportionally more points, sized to the phase by the Detailed Model);
    stick_speed (m/s): slip→stick threshold of |ẋ_ft| (Section 5: 1e-4);
    contact_radius (m): a touchdown this close to a crater lands in it;
    max_events_per_stance: chattering bound (SimulationError beyond it);
    max_gaits: stop after this many liftoffs (None: run for the whole duration);
    max_num_steps: integrator step limit per output interval (beyond: SimulationError);
    fall_height_fraction: the DM run stops (status 'fell at …', event 'fall') when the body
    drops below this fraction of L (None: never);
    solver: 'idas' (default: the implicit DAE, BDF) or 'cvodes' (its explicit ODE form,
    Adams);
    contact_end_force (N, >= 0): 0 ends a DM contact where the paper's model does (the
    force reaches 0: the foot leaves the crater surface); > 0 also ends it when F_g falls
    to this force, the paper's Matlab criterion (5 N, docs/OPEN_POINTS.md, point 6), for the
    robustness check (the foot then leaves from slightly below the crater surface);
    functions: what the DM integrators evaluate: 'serialized' (default: the serialized
    generated SX Functions inlined into SX expression graphs) or 'compiled' (MX graphs
    calling the compiled generated C through casadi.external, monopod.functions.load;
    where no compiler works, load falls back to the serialized Functions, called from MX);
    both give the same events to 1e-9 s at rtol 1e-10 (tests), benchmarks/sim_vs_scipy
    times both. Known limit: IDAS on the MX form stops with IDA_CONV_FAIL in the first
    flight step at atol 1e-12 (rtol 1e-9 or 1e-10) where the SX form runs; it does so with
    the serialized Functions called from MX too, so it is the MX graph, not the C code;
    count_steps: report the DM's integrator steps in SimResult.stats (reading them costs
    ~30 µs per integrator call, ~10 % of a hopping run; the benchmark times runs without).
    """

    rtol: float = 1e-6
    atol: float = 1e-9
    event_tol: float = 1e-9
    dt_flight: float = 1e-3
    dt_contact: float = 1e-4
    n_grid: int = 100
    stick_speed: float = 1e-4
    contact_radius: float = 5e-3
    max_events_per_stance: int = 1000
    max_gaits: int | None = None
    max_num_steps: int = 200_000
    fall_height_fraction: float | None = 0.5
    solver: str = "idas"
    functions: str = "serialized"
    contact_end_force: float = 0.0
    count_steps: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.contact_end_force, (int, float))
                and math.isfinite(self.contact_end_force) and self.contact_end_force >= 0):
            raise ValueError(f"SimOptions.contact_end_force = {self.contact_end_force!r} "
                             "must be in [0, inf) N")
        if self.functions not in FUNCTION_SOURCES:
            raise ValueError(f"SimOptions.functions = {self.functions!r} must be one of "
                             f"{FUNCTION_SOURCES}")
        if self.solver not in SOLVERS:
            raise ValueError(f"SimOptions.solver = {self.solver!r} must be one of {SOLVERS}")
        for name, lo, hi in (("rtol", 0.0, 1e-2), ("atol", 0.0, 1e-2),
                             ("event_tol", 0.0, 1e-3), ("dt_flight", 0.0, 1.0),
                             ("dt_contact", 0.0, 1.0), ("stick_speed", 0.0, 1.0),
                             ("contact_radius", 0.0, 1.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"SimOptions.{name} = {v!r} must be in ({lo}, {hi}]")
        if not (isinstance(self.n_grid, int) and 2 <= self.n_grid <= 10_000):
            raise ValueError(f"SimOptions.n_grid = {self.n_grid!r} must be an int in [2, 10000]")
        if not (isinstance(self.max_events_per_stance, int) and self.max_events_per_stance >= 1):
            raise ValueError("SimOptions.max_events_per_stance = "
                             f"{self.max_events_per_stance!r} must be an int >= 1")
        if not (isinstance(self.max_num_steps, int) and self.max_num_steps >= 1):
            raise ValueError(f"SimOptions.max_num_steps = {self.max_num_steps!r} must be >= 1")
        if self.max_gaits is not None and not (isinstance(self.max_gaits, int)
                                               and self.max_gaits >= 1):
            raise ValueError(f"SimOptions.max_gaits = {self.max_gaits!r} must be None or >= 1")


@dataclass(frozen=True)
class DMState:
    """Detailed Model state: q = [l, γ, x_ft, y_ft] (m, rad, m, m) and q̇."""

    q: tuple[float, float, float, float]
    qdot: tuple[float, float, float, float]


@dataclass(frozen=True)
class SMState:
    """Simple Model body state [x, y, ẋ, ẏ] (m, m/s) in flight; the massless leg is at
    its PD target γ_td of the controller's initial program."""

    state: tuple[float, float, float, float]


def flight_state(robot: DetailedModelParams | SimpleModelParams, body_height: float,
                 forward_speed: float, gamma: float = 0.0,
                 vertical_speed: float = 0.0) -> DMState | SMState:
    """A flight state: body at (0, body_height) moving at (forward_speed, vertical_speed)
    (m, m/s), leg at free length L and angle gamma (rad), no relative motion. For the
    Simple Model gamma is not used (its massless leg sits at the program's γ_td)."""
    for name, v in (("body_height", body_height), ("forward_speed", forward_speed),
                    ("gamma", gamma), ("vertical_speed", vertical_speed)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"{name} = {v!r} must be a finite number")
    if not abs(gamma) < math.pi / 2:
        raise ValueError(f"gamma = {gamma!r} must be in (-pi/2, pi/2) rad")
    if isinstance(robot, SimpleModelParams):
        return SMState((0.0, float(body_height), float(forward_speed), float(vertical_speed)))
    L = robot.L
    q = (L, float(gamma), L * math.sin(gamma), body_height - L * math.cos(gamma))  # (24)-(25)
    return DMState(q, (0.0, 0.0, float(forward_speed), float(vertical_speed)))


def targets_schedule(targets) -> Callable[[float], Targets]:
    """The set points as a function of time.

    Parameters
    ----------
    targets : Targets, callable or sequence of (float, Targets)
        Constant set points, a callable t (s) -> Targets, or a list of (t_start (s),
        Targets) whose first entry starts at t = 0.

    Returns
    -------
    callable
        t (s) -> the Targets active at t.
    """
    if isinstance(targets, Targets):
        return lambda t: targets
    if callable(targets):
        return targets
    items = sorted((float(t), tg) for t, tg in targets)
    if not items or items[0][0] != 0.0 or not all(isinstance(tg, Targets) for _, tg in items):
        raise ValueError("targets must be a Targets, a callable t -> Targets or a list of "
                         "(t_start, Targets) starting at t = 0")

    def at(t: float) -> Targets:
        cur = items[0][1]
        for t0, tg in items:
            if t >= t0:
                cur = tg
        return cur
    return at


def check_program(p: TorqueProgram) -> None:
    """Refuse a TorqueProgram with a non-finite field or a negative duration or gain."""
    for name in ("gamma_td", "stance_torque", "slip_torque", "slip_duration", "kp", "kd"):
        v = getattr(p, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"TorqueProgram.{name} = {v!r} must be a finite number")
    if p.slip_duration < 0 or p.kp < 0 or p.kd < 0:
        raise ValueError(f"TorqueProgram slip_duration, kp, kd = {p.slip_duration}, {p.kp}, "
                         f"{p.kd} must be >= 0")
