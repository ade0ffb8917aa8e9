"""Inputs of a simulation: numerical options, initial states, set-point schedules.

States use the notation of Eqs. (24)-(26): q = [l, γ, x_ft, y_ft] (m, rad, m, m) for the
Detailed Model, the body state [x, y, ẋ, ẏ] (m, m/s) for the Simple Model.
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.controllers.profiles import PiecewisePolynomial
from monopod.params import DetailedModelParams, SimpleModelParams, is_real_number
from monopod.sim.events import SOLVERS
from monopod.sim.sensors import SensorNoise
from monopod.terrain import CONTACT_RADIUS_M

INTEGRATOR_ENV = "MONOPOD_INTEGRATOR"
"""Environment variable naming the default of SimOptions.solver (unset: 'idas'); the
commands' --integrator sets it, for their own process and the sweep workers they start."""


def default_solver() -> str:
    """The default SimOptions.solver: $MONOPOD_INTEGRATOR, or 'idas' when unset or empty."""
    return os.environ.get(INTEGRATOR_ENV) or SOLVERS[0]


# --- inputs -------------------------------------------------------------------------------

RECORD_MODES = ("all", "events")


def _number(owner: str, name: str, value, lo: float, hi: float, *, lo_open: bool = True,
            allow_none: bool = False) -> float | None:
    """A real number in (lo, hi] (or [lo, hi] when lo_open is False), as a float; numpy
    scalars accepted, booleans refused."""
    if value is None and allow_none:
        return None
    ok = (is_real_number(value) and (lo < value if lo_open else lo <= value)
          and value <= hi)
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{owner}.{name} = {value!r} must be a number in {interval}"
                         + (" or None" if allow_none else ""))
    return float(value)


def _integer(owner: str, name: str, value, lo: int, hi: int | None = None, *,
             allow_none: bool = False) -> int | None:
    """An integer in [lo, hi], as an int; numpy integers accepted, booleans refused."""
    if value is None and allow_none:
        return None
    ok = (isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
          and lo <= value and (hi is None or value <= hi))
    if not ok:
        bound = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{owner}.{name} = {value!r} must be an integer {bound}"
                         + (" or None" if allow_none else ""))
    return int(value)


@dataclass(frozen=True, kw_only=True)
class SimOptions:
    """Numerical settings of a simulation.

    Parameters
    ----------
    rtol, atol : float
        Integrator tolerances (relative; absolute in the state's units), in (0, 1e-2]; atol
        1e-12 at rtol 1e-8 to 1e-10 works (tests). IDAS's algebraic variables (q̈, a stick
        force) take max(atol, events.ALGEBRAIC_ATOL_FLOOR) (docs/CASADI_NOTES.md).
    event_tol : float
        Event location accuracy (s).
    dt_flight, dt_contact : float
        Largest spacing (s) of the output grid on which guards are checked (and samples
        recorded) in flight and in contact.
    n_grid : int
        Grid points of the shortest integrator chunk (the Detailed Model's longer chunks,
        up to events.GRID_MULTIPLES[-1] times as long, take grids of proportionally more
        points, sized to the phase).
    stick_speed : float
        Slip→stick threshold of |ẋ_ft| (m/s; Section 5: 1e-4).
    contact_radius : float
        A touchdown this close (m) to a crater lands in it.
    max_events_per_stance : int
        Chattering bound (SimulationError beyond it; 100 times as many in a whole run).
    max_gaits : int or None
        Stop after this many liftoffs (None: run for the whole duration).
    max_num_steps : int
        Integrator step limit per output interval (beyond: SimulationError).
    fall_height_fraction : float or None
        The Detailed Model's run stops (status 'fell at …', event 'fall') when the body
        drops below this fraction of L, in (0, 1] (None: never).
    solver : {'idas', 'cvodes'}
        'idas' (the implicit DAE, BDF) or 'cvodes' (its explicit ODE form, Adams); the
        default is $MONOPOD_INTEGRATOR (INTEGRATOR_ENV, which the commands' --integrator
        sets), else 'idas'.
    contact_end_force : float
        0 (N) ends a contact where the paper's model does (the force reaches 0: the foot
        leaves the crater surface); > 0 also ends it when F_g falls to this force, the
        paper's Matlab criterion (5 N, docs/OPEN_POINTS.md, point 6), for the robustness
        check (the foot then leaves from slightly below the crater surface).
    count_steps : bool
        Report the integrator steps in SimResult.stats (reading them costs ~30 µs per
        integrator call, ~10 % of a hopping run; the benchmark times runs without).
    record : {'all', 'events'}
        What the time series keep: every grid sample and event point ('all', the
        default), or the event points only ('events': the events table and the gaits are
        complete either way).
    record_every : int or None
        Keep every n-th grid sample (event points always); None (default): every sample
        while the run's recording fits `record_budget_mb`, else the smallest n that fits.
    record_budget_mb : float
        Memory (MB) the recording of one run may take, estimated before the run from the
        duration and the densest grid (`recording_estimate_mb`); a run that cannot fit,
        even with record_every, is refused with a ValueError.
    sensor_noise : SensorNoise or None
        Gaussian errors on what the controller is told at each foot-off (monopod.sim.sensors:
        σ per quantity, seeded); the physics and the recorded result stay true. None (the
        default) or every σ 0: the controller is told the truth, bit for bit.
    """

    rtol: float = 1e-6
    atol: float = 1e-9
    event_tol: float = 1e-9
    dt_flight: float = 1e-3
    dt_contact: float = 1e-4
    n_grid: int = 100
    stick_speed: float = 1e-4
    contact_radius: float = CONTACT_RADIUS_M
    max_events_per_stance: int = 1000
    max_gaits: int | None = None
    max_num_steps: int = 200_000
    fall_height_fraction: float | None = 0.5
    solver: str = field(default_factory=default_solver)
    contact_end_force: float = 0.0
    count_steps: bool = True
    record: str = "all"
    record_every: int | None = None
    record_budget_mb: float = 500.0
    sensor_noise: SensorNoise | None = None

    def __post_init__(self) -> None:
        owner = "SimOptions"
        checked = {name: _number(owner, name, getattr(self, name), 0.0, hi)
                   for name, hi in (("rtol", 1e-2), ("atol", 1e-2), ("event_tol", 1e-3),
                                    ("dt_flight", 1.0), ("dt_contact", 1.0),
                                    ("stick_speed", 1.0), ("contact_radius", 1.0),
                                    ("record_budget_mb", 1e9))}
        checked["contact_end_force"] = _number(owner, "contact_end_force",
                                               self.contact_end_force, 0.0, 1e9, lo_open=False)
        checked["fall_height_fraction"] = _number(owner, "fall_height_fraction",
                                                  self.fall_height_fraction, 0.0, 1.0,
                                                  allow_none=True)
        checked["n_grid"] = _integer(owner, "n_grid", self.n_grid, 2, 10_000)
        checked["max_events_per_stance"] = _integer(owner, "max_events_per_stance",
                                                    self.max_events_per_stance, 1)
        checked["max_num_steps"] = _integer(owner, "max_num_steps", self.max_num_steps, 1)
        checked["max_gaits"] = _integer(owner, "max_gaits", self.max_gaits, 1, allow_none=True)
        checked["record_every"] = _integer(owner, "record_every", self.record_every, 1,
                                           allow_none=True)
        for name, allowed in (("solver", SOLVERS), ("record", RECORD_MODES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{owner}.{name} = {getattr(self, name)!r} must be one of "
                                 f"{allowed}")
        if not isinstance(self.count_steps, (bool, np.bool_)):
            raise ValueError(f"{owner}.count_steps = {self.count_steps!r} must be True or False")
        checked["count_steps"] = bool(self.count_steps)
        if self.sensor_noise is not None and not isinstance(self.sensor_noise, SensorNoise):
            raise ValueError(f"{owner}.sensor_noise = {self.sensor_noise!r} must be a "
                             "monopod.sim.sensors.SensorNoise or None")
        for name, value in checked.items():   # numpy scalars stored as Python numbers
            object.__setattr__(self, name, value)

    def recording_estimate_mb(self, duration: float, bytes_per_sample: int,
                              densest_dt: float) -> float:
        """Upper bound (MB) of the recording of a `duration` (s) run whose samples take
        `bytes_per_sample` (B, twice counted: the blocks and the joined result) on a grid no
        denser than `densest_dt` (s), at `record_every` 1, plus the events (~50 per second
        of hopping, ~1 kB each)."""
        samples = 0.0 if self.record == "events" else duration / densest_dt
        return (2.0 * samples * bytes_per_sample + 50.0 * duration * 1e3) / 1e6

    def sample_stride(self, duration: float, bytes_per_sample: int, densest_dt: float) -> int:
        """The n of "every n-th grid sample" for this run, or ValueError naming the duration
        when the recording cannot fit record_budget_mb."""
        estimate = self.recording_estimate_mb(duration, bytes_per_sample, densest_dt)
        events_only = self.recording_estimate_mb(duration, 0, densest_dt) if self.record == "all" \
            else estimate
        samples = estimate - events_only
        budget = self.record_budget_mb
        if events_only > budget:
            raise ValueError(f"duration = {duration!r} s cannot fit: even its events alone "
                             f"(~{events_only:.3g} MB) exceed SimOptions.record_budget_mb = "
                             f"{budget:g} MB")
        if self.record == "events" or samples <= 0.0:
            return 1
        if self.record_every is not None:
            if events_only + samples / self.record_every > budget:
                raise ValueError(
                    f"duration = {duration!r} s at SimOptions.record_every = "
                    f"{self.record_every} needs ~{events_only + samples / self.record_every:.3g}"
                    f" MB > record_budget_mb = {budget:g} MB: raise record_every, choose "
                    "record='events' or a larger budget")
            return self.record_every
        return max(1, math.ceil(samples / (budget - events_only)))


@dataclass(frozen=True)
class DMState:
    """Detailed Model state: q = [l, γ, x_ft, y_ft] (m, rad, m, m) and q̇."""

    q: tuple[float, float, float, float]
    qdot: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        for name in ("q", "qdot"):
            object.__setattr__(self, name, _state_tuple(f"DMState.{name}", getattr(self, name),
                                                        4))


@dataclass(frozen=True)
class SMState:
    """Simple Model body state [x, y, ẋ, ẏ] (m, m/s) in flight; the massless leg is at
    its PD target γ_td of the controller's initial program."""

    state: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", _state_tuple("SMState.state", self.state, 4))


def _state_tuple(name: str, values, size: int) -> tuple[float, ...]:
    """`values` as a tuple of `size` floats, or ValueError naming `name`: each a finite
    number (numpy scalars accepted, booleans refused)."""
    items = list(values) if isinstance(values, (tuple, list, np.ndarray)) else None
    if items is None or len(items) != size or not all(map(is_real_number, items)):
        raise ValueError(f"{name} = {values!r} must be {size} finite numbers")
    return tuple(float(v) for v in items)


def flight_state(robot: DetailedModelParams | SimpleModelParams, body_height: float,
                 forward_speed: float, *, gamma: float = 0.0,
                 vertical_speed: float = 0.0) -> DMState | SMState:
    """A flight state: body at (0, body_height) moving at (forward_speed, vertical_speed)
    (m, m/s), leg at free length L and angle gamma (rad), no relative motion. For the
    Simple Model gamma is not used (its massless leg sits at the program's γ_td)."""
    for name, v in (("body_height", body_height), ("forward_speed", forward_speed),
                    ("gamma", gamma), ("vertical_speed", vertical_speed)):
        if not is_real_number(v):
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


def controller_label(controller) -> str:
    """The controller's name and class, e.g. "pd (FixedPDController)" (the class of the
    controller a symmetry wrapper holds), or the class alone when it has no name."""
    cls = type(getattr(controller, "inner", controller)).__name__
    name = getattr(controller, "name", None)
    if not isinstance(name, str) or name in (Controller.name, cls):
        return cls
    return f"{name} ({cls})"


def check_program(p: TorqueProgram, controller, tau_max: float, *,
                  constant_only: bool = False) -> None:
    """Refuse what `controller` returned unless it is a TorqueProgram (TypeError), and a
    program with a non-finite field, a negative duration or gain, a profile that is not a
    PiecewisePolynomial, stance gains without a stance reference, a program that varies in
    time where `constant_only` (the Simple Model), or a stance or slip torque beyond the
    robot's limit `tau_max` (Nm; the rule of every controller,
    controllers.base.check_torque): ValueError naming the field and the controller."""
    label = controller_label(controller)
    if not isinstance(p, TorqueProgram):
        raise TypeError(f"controller {label} returned {p!r}, not a TorqueProgram (or None "
                        "to reject a foot-off)")
    for name in ("gamma_td", "slip_duration", "kp", "kd", "stance_kp", "stance_kd"):
        v = getattr(p, name)
        if (not isinstance(v, (int, float, np.integer, np.floating))
                or isinstance(v, (bool, np.bool_)) or not math.isfinite(v)):
            raise ValueError(f"controller {label}: TorqueProgram.{name} = {v!r} must be a "
                             "finite number")
        if name != "gamma_td" and v < 0:
            raise ValueError(f"controller {label}: TorqueProgram.{name} = {v!r} must be >= 0")
    for name in TorqueProgram.PROFILES:
        v = getattr(p, name)
        if v is not None and not isinstance(v, PiecewisePolynomial):
            raise ValueError(f"controller {label}: TorqueProgram.{name} = {v!r} must be a "
                             "PiecewisePolynomial or None")
    if constant_only and p.varies_in_time:
        varying = [name for name in (*TorqueProgram.PROFILES, "stance_kp", "stance_kd")
                   if getattr(p, name) not in (None, 0.0)]
        raise ValueError(f"controller {label}: TorqueProgram.{varying[0]} makes the program "
                         "vary in time, which only the Detailed Model applies (the Simple "
                         "Model's programs are constant)")
    if (p.stance_kp or p.stance_kd) and p.stance_gamma_ref is None:
        raise ValueError(f"controller {label}: TorqueProgram.stance_kp, stance_kd > 0 need "
                         "a stance_gamma_ref (rad)")
    p.check_torques(tau_max, label)
