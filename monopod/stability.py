"""Floquet multipliers of a controller's steady gait: the apex-to-apex return map of the
closed loop, linearised by central finite differences on the hybrid simulator.

The state on the Poincaré section (the body's apex, ẏ = 0) is the robot's apex height and
forward speed (the whole robot shifted up, and in speed), the leg's angle and its rate (the
flight PD's state: the leg swung about the body, which stays where it is), the program the
controller handed the simulator for the gait in progress (touchdown angle γ_td, stance
torque τ_s and, if it compensates slip, the slip duration), and any further memory the
controller carries from gait to gait (`memory()` / `set_memory()`, e.g. the integral
corrections of xmp2_robust). The program and the leg angle must both be coordinates: a
program perturbed with the leg left where the old program put it is a different state,
and leaving the leg out gives wrong multipliers (for Raibert on soft ground, 1.65 where
gaits perturbed in the simulator decay by ≈ 0.8 per gait). The leg's extension and its
rate (the lightly damped ~330 rad/s oscillation) are taken as slaved to the rest;
`leg_state=True` adds them, to check that. One column of the Jacobian is two one-gait
simulations from the steady apex with one coordinate perturbed by ± its step; the
multipliers are its eigenvalues (section and units do not change them). |μ| < 1 for all
of them: the gait is orbitally stable. Where the map is only piecewise smooth at the steady
gait (x-MP-II's slip compensation, Table 2 (c), ends just as the foot sticks), the central
differences average the two one-sided derivatives. The map over k gaits (`gaits=k`) gives
a per-gait |μ| that would equal the one-gait map's if the section held the whole state and
the map were smooth; it does not (see floquet_multipliers: on soft ground the largest per
gait rises from 0.37 to 0.51 for xmp2 from k = 1 to 2), so k = 2 or 3 is the check.

A program that varies in time (its flight profiles indexed by the time since the foot-off
that started it, e.g. tracking's) is restarted at the apex with those profiles moved by the
time from that foot-off to the apex, and its leg-angle reference moved with the γ_td
coordinate (the reference lands at γ_td).

The controller only sees measurements taken at foot-off; a restart at the apex would show
it the flight losses of half a flight only. The restarted controller is therefore handed
the first measurement with the books of the steady gait from its liftoff to the apex added
(those happened before the perturbation, so they are the steady gait's exactly).
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from monopod.controllers import make_controller
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.params import TABLE4_ROBOT, DetailedModelParams, Terrain
from monopod.results import SimResult
from monopod.sim import DMState, SimOptions, flight_state, simulate

SETTLE_GAITS = 25
"""Gaits simulated from the set point before the steady apex is taken."""
STEPS = {"apex_height_m": 1e-4, "apex_speed_mps": 1e-3, "gamma_td_rad": 1e-4,
         "stance_torque_Nm": 1e-3, "slip_duration_s": 1e-5, "leg_angle_rad": 1e-4,
         "leg_angle_rate_radps": 1e-3, "leg_length_m": 1e-5, "leg_rate_mps": 1e-3}
"""Finite-difference steps of the section coordinates (their units)."""
MEMORY_STEP = 1e-4
"""Finite-difference step of each controller-memory coordinate (its own unit)."""
PERIODIC_TOLERANCE = (1e-4, 1e-3)
"""A gait is steady when one more gait moves its apex by less than this (m, m/s)."""
PREDICTION_WINDOW = 1.5
"""A perturbed run lasts this many steady gait periods (it needs the next apex only)."""


class NoSteadyGait(RuntimeError):
    """The settling run fell or ended without a complete gait: no orbit to linearise.
    `fell_at` (s) is the time of the fall (None if it did not fall)."""

    def __init__(self, message: str, fell_at: float | None = None):
        super().__init__(message)
        self.fell_at = fell_at


@dataclass(frozen=True, kw_only=True)
class StabilityResult:
    """Floquet multipliers of one steady gait.

    controller : str, registry name; terrain : str, terrain name; h_des (m), xdot_des (m/s):
    set points; apex_height (m), apex_speed (m/s): the steady apex linearised about;
    coordinates : names of the section coordinates (units in the names); jacobian : the
    return map's Jacobian in those units; multipliers : its eigenvalues, largest |μ| first;
    max_abs : the largest |μ| per gait (< 1: stable); gaits : the map spans this many
    gaits (multipliers are then its eigenvalues, μ^gaits); period_residual : the
    unperturbed map's next apex minus this one, [height (m), speed (m/s)]: a steady gait
    has it near zero (a gait that has not settled, or has none, is linearised where it
    stands: `periodic` False).
    """

    controller: str
    terrain: str
    h_des: float
    xdot_des: float
    apex_height: float
    apex_speed: float
    coordinates: tuple[str, ...]
    jacobian: np.ndarray
    multipliers: np.ndarray
    period_residual: tuple[float, float]
    gaits: int = 1

    @property
    def max_abs(self) -> float:
        """The largest |μ| per gait (of a `gaits`-gait map: the root of its largest |eig|)."""
        return float(np.max(np.abs(self.multipliers))) ** (1.0 / self.gaits)

    @property
    def periodic(self) -> bool:
        """The linearisation is about a steady gait: |period_residual| below
        PERIODIC_TOLERANCE (m, m/s)."""
        return bool(abs(self.period_residual[0]) < PERIODIC_TOLERANCE[0]
                    and abs(self.period_residual[1]) < PERIODIC_TOLERANCE[1])

    def to_dict(self) -> dict:
        """JSON-ready: the numbers above, multipliers as [real, imaginary] pairs."""
        return {"controller": self.controller, "terrain": self.terrain, "h_des_m": self.h_des,
                "xdot_des_mps": self.xdot_des, "apex_height_m": self.apex_height,
                "apex_speed_mps": self.apex_speed, "coordinates": list(self.coordinates),
                "max_abs_multiplier": self.max_abs, "periodic": self.periodic,
                "gaits": self.gaits,
                "period_residual": {"apex_height_m": self.period_residual[0],
                                    "apex_speed_mps": self.period_residual[1]},
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers]}


class _Recording(Controller):
    """Passes every call through to `inner`, hands the simulator `first` as the initial
    program, adds `books` to the first measurement, and records after each call the time,
    the program and a copy of the controller."""

    def __init__(self, inner: Controller, first: TorqueProgram | None = None,
                 books: dict[str, float] | None = None, snapshots: bool = False):
        self.inner, self.first, self.books, self.snapshots = inner, first, books, snapshots
        self.name = inner.name
        self.calls: list[tuple[float, TorqueProgram | None, Controller | None]] = []

    def initial_program(self, targets: Targets) -> TorqueProgram:
        program = self.inner.initial_program(targets) if self.first is None else self.first
        self.calls.append((0.0, program, copy.deepcopy(self.inner) if self.snapshots else None))
        return program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        if self.books is not None:
            m = replace(m, t_prev_lo=m.t_prev_lo - self.books["duration"],
                        stride=float(m.q_lo[2]) - self.books["x_ft_lo"],
                        hip_damping_flight=m.hip_damping_flight + self.books["hip_damping"],
                        leg_damping_flight=m.leg_damping_flight + self.books["leg_damping"],
                        actuator_work_flight=m.actuator_work_flight + self.books["actuator"])
            self.books = None
        program = self.inner.on_foot_off(m, targets)
        self.calls.append((m.t_lo, program, copy.deepcopy(self.inner) if self.snapshots else None))
        return program

    def state_before(self, t: float) -> tuple[TorqueProgram, Controller | None]:
        """The program in force and the controller copy after the last accepted call
        before time t (s)."""
        for t_call, program, ctrl in reversed(self.calls):
            if t_call < t and program is not None:
                return program, ctrl
        raise NoSteadyGait(f"no controller program before t = {t} s")


def _memory(ctrl: Controller) -> np.ndarray:
    return np.asarray(ctrl.memory(), dtype=float) if hasattr(ctrl, "memory") else np.zeros(0)


def _section(program: TorqueProgram, ctrl: Controller, slip: bool) -> list[float]:
    values = [program.gamma_td, program.stance_torque]
    if slip:
        values.append(program.slip_duration)
    return values + list(_memory(ctrl))


@dataclass
class _SteadyGait:
    """The steady apex of a settled run and how to restart the closed loop from it."""

    controller: str
    terrain: Terrain
    robot: DetailedModelParams
    targets: Targets
    options: SimOptions
    apex: object                  # the settling run's apex event (q, qdot, info)
    apex_height: float
    apex_speed: float
    period: float                 # s, apex to apex
    program: TorqueProgram
    ctrl: Controller
    books: dict
    slip: bool
    leg_state: bool
    coordinates: tuple[str, ...]

    @property
    def steps(self) -> np.ndarray:
        return np.array([STEPS.get(c, MEMORY_STEP) for c in self.coordinates])

    def advance(self, dx: np.ndarray, gaits: int = 1) -> np.ndarray:
        """The section state after each of the next `gaits` gaits from the steady apex
        perturbed by dx (in `coordinates`): array (gaits, len(coordinates))."""
        n_leg = 4 if self.leg_state else 2
        q, qdot = np.array(self.apex.q, dtype=float), np.array(self.apex.qdot, dtype=float)
        q[3] += dx[0]        # the whole robot up by dx[0]: body apex height
        qdot[2] += dx[1]     # the whole robot faster by dx[1]: body apex speed
        leg = np.zeros(4)    # [δγ, δγ̇, δl, δl̇]: the leg moved about the body, held
        leg[:n_leg] = dx[2:2 + n_leg]
        q, qdot = _leg_moved(q, qdot, *leg)
        section = np.array(_section(self.program, self.ctrl, self.slip)) + dx[2 + n_leg:]
        first = replace(self.program, gamma_td=section[0], stance_torque=section[1],
                        slip_duration=section[2] if self.slip else self.program.slip_duration)
        first = _restarted(first, self.books["duration"], section[0] - self.program.gamma_td)
        inner = copy.deepcopy(self.ctrl)
        if hasattr(inner, "set_memory"):
            inner.set_memory(section[3 if self.slip else 2:])
        run = _Recording(inner, first=first, books=dict(self.books), snapshots=True)
        result = simulate(self.robot, self.terrain, run, DMState(tuple(q), tuple(qdot)),
                          (gaits + PREDICTION_WINDOW - 1.0) * self.period, self.targets,
                          options=self.options)
        _check_standing(result, self.robot, "a perturbed run")
        liftoffs = [e.t for e in result.events if e.kind == "liftoff"][:gaits]
        states = []
        for t_lo in liftoffs:
            nxt = next((e for e in result.events if e.kind == "apex" and e.t > t_lo), None)
            if nxt is None:
                break
            prog, after = run.state_before(nxt.t)
            leg = [float(nxt.q[1]), float(nxt.qdot[1])] + (
                [float(nxt.q[0]), float(nxt.qdot[0])] if self.leg_state else [])
            states.append([nxt.info["height"], nxt.info["speed"], *leg,
                           *_section(prog, after, self.slip)])
        if len(states) < gaits:
            raise NoSteadyGait(f"{self.controller}: a perturbed run on {self.terrain.name} "
                               f"reached {len(states)} of {gaits} apexes after liftoffs")
        return np.array(states)


def _settle(controller: str, terrain: Terrain, h_des: float, xdot_des: float,
            robot: DetailedModelParams, settle_gaits: int, leg_state: bool,
            options: SimOptions | None) -> _SteadyGait:
    """Check the input, settle the closed loop, and take the apex of its last gait."""
    if terrain.model == "rigid":
        raise ValueError("terrain: the Floquet analysis runs on the Detailed Model; "
                         "give a compliant terrain")
    if not (isinstance(h_des, (int, float)) and math.isfinite(h_des) and h_des > robot.L):
        raise ValueError(f"h_des = {h_des!r} m must exceed the leg length L = {robot.L} m")
    if not (isinstance(xdot_des, (int, float)) and math.isfinite(xdot_des)):
        raise ValueError(f"xdot_des = {xdot_des!r} m/s must be finite")
    if not (isinstance(settle_gaits, int) and settle_gaits >= 5):
        raise ValueError(f"settle_gaits = {settle_gaits!r} must be an int >= 5")
    options = options or SimOptions()
    targets = Targets(float(h_des), float(xdot_des))
    recording = _Recording(make_controller(controller, robot, targets, terrain=terrain),
                           snapshots=True)
    settle = simulate(robot, terrain, recording, flight_state(robot, h_des, xdot_des), 60.0,
                      targets, options=replace(options, max_gaits=settle_gaits))
    _check_standing(settle, robot, "the settling run")
    gait = next((g for g in reversed(settle.gaits) if math.isfinite(g.t_apex)), None)
    previous = [g for g in settle.gaits if math.isfinite(g.t_apex) and g is not gait]
    if gait is None or not previous:
        raise NoSteadyGait(f"{controller}: no complete gait on {terrain.name}")
    program, ctrl = recording.state_before(gait.t_apex)
    apex = next(e for e in settle.events if e.kind == "apex" and abs(e.t - gait.t_apex) < 1e-12)
    i_lo, i_apex = (int(np.argmin(np.abs(settle.t - t))) for t in (gait.t_start, gait.t_apex))
    books = {name: float(settle.book(name)[i_apex] - settle.book(name)[i_lo])
             for name in ("actuator", "hip_damping", "leg_damping")}
    books["duration"] = gait.t_apex - gait.t_start
    lo = min((e for e in settle.events if e.kind == "foot_off"),
             key=lambda e: abs(e.t - gait.t_start))
    books["x_ft_lo"] = float(lo.q[2])   # the foothold the gait's stride starts from
    slip = program.slip_duration > 0.0
    coords = (["apex_height_m", "apex_speed_mps", "leg_angle_rad", "leg_angle_rate_radps"]
              + (["leg_length_m", "leg_rate_mps"] if leg_state else [])
              + ["gamma_td_rad", "stance_torque_Nm"] + (["slip_duration_s"] if slip else [])
              + list(getattr(ctrl, "MEMORY", ())))
    return _SteadyGait(controller, terrain, robot, targets, options, apex,
                       float(gait.apex_height), float(gait.apex_speed),
                       gait.t_apex - previous[-1].t_apex, program, ctrl, books, slip,
                       leg_state, tuple(coords))


def floquet_multipliers(controller: str, terrain: Terrain, h_des: float, xdot_des: float, *,
                        robot: DetailedModelParams = TABLE4_ROBOT,
                        settle_gaits: int = SETTLE_GAITS, leg_state: bool = False,
                        gaits: int = 1, options: SimOptions | None = None,
                        progress: Callable[[int, int], None] | None = None) -> StabilityResult:
    """The Floquet multipliers of `controller`'s steady gait at the set points (module
    docstring).

    Parameters
    ----------
    controller : str
        A registry name (monopod.controllers.CONTROLLERS) of a Detailed-Model controller.
    terrain : Terrain
        A compliant terrain (monopod.params), e.g. params.SOFT.
    h_des : float
        Apex-height set point (m), above the leg length.
    xdot_des : float
        Forward-speed set point (m/s).
    robot : DetailedModelParams
        The robot (default Table 4).
    settle_gaits : int
        Gaits simulated from the set point before the steady apex is taken (≥ 5).
    leg_state : bool
        Also perturb the leg's extension and its rate at the apex, the body's position and
        velocity held (two more coordinates, leg_length_m and leg_rate_mps): to check that
        the extension's oscillation is slaved (its multipliers small, the others unchanged).
    gaits : int
        Linearise the map over this many gaits k (≥ 1); StabilityResult.multipliers are
        then the k-gait map's eigenvalues and max_abs their largest modulus to the power
        1/k (per gait). Were the section the whole state and the map smooth at the orbit,
        the k-gait map would be the one-gait map applied k times and max_abs would not
        depend on k. It does: on soft ground at (0.33 m, 0.8 m/s), k = 1, 2, 3 give
        0.81, 0.80, 0.82 for xmp2_robust and 0.37, 0.51, 0.54 for xmp2, so the one-gait
        multipliers do not tell how fast a perturbation decays over several gaits (xmp2's
        understate how slowly: what the section leaves out, such as the leg's extension
        taken as slaved, and the slip compensation's kink, act across gaits). Compare
        k = 1 with k = 2 or 3 before trusting a margin.
    options : SimOptions, optional
        Simulator settings of every run (default settings when None).
    progress : callable, optional
        Called as progress(runs done, runs in all) after the settling run and after every
        perturbed run (a progress bar).

    Returns
    -------
    StabilityResult

    Raises
    ------
    ValueError
        Bad input (rigid terrain, h_des ≤ L, settle_gaits < 5, unknown controller).
    NoSteadyGait
        The settling run fell or has no complete gait with an apex.
    monopod.results.SimulationError
        The simulator stopped (carries the partial result).
    """
    if not (isinstance(gaits, int) and gaits >= 1):
        raise ValueError(f"gaits = {gaits!r} must be an int >= 1")
    steady = _settle(controller, terrain, h_des, xdot_des, robot, settle_gaits, leg_state,
                     options)
    steps = steady.steps
    total = 2 + 2 * len(steps)
    report = progress or (lambda done, total: None)
    report(1, total)
    columns = []
    for k, h in enumerate(steps):
        e = np.zeros(len(steps))
        e[k] = h
        ahead = steady.advance(e, gaits)[-1]
        report(2 + 2 * k, total)
        columns.append((ahead - steady.advance(-e, gaits)[-1]) / (2.0 * h))
        report(3 + 2 * k, total)
    unperturbed = steady.advance(np.zeros(len(steps)))[0]
    report(total, total)
    residual = (float(unperturbed[0] - steady.apex_height),
                float(unperturbed[1] - steady.apex_speed))
    jacobian = np.column_stack(columns)
    mu = np.linalg.eigvals(jacobian)
    mu = mu[np.argsort(-np.abs(mu))]
    return StabilityResult(controller=controller, terrain=terrain.name, h_des=float(h_des),
                           xdot_des=float(xdot_des), apex_height=steady.apex_height,
                           apex_speed=steady.apex_speed, coordinates=steady.coordinates,
                           jacobian=jacobian, multipliers=mu, period_residual=residual, gaits=gaits)


def perturbation_response(controller: str, terrain: Terrain, h_des: float, xdot_des: float,
                          coordinate: str, size: float, gaits: int, *,
                          robot: DetailedModelParams = TABLE4_ROBOT,
                          settle_gaits: int = SETTLE_GAITS,
                          options: SimOptions | None = None) -> tuple[tuple[str, ...],
                                                                      np.ndarray]:
    """How a perturbation of the steady apex evolves in the simulator over several gaits:
    the nonlinear counterpart of the multipliers (the linear map predicts it as J^k δ).

    Parameters
    ----------
    controller, terrain, h_des, xdot_des, robot, settle_gaits, options
        As for floquet_multipliers.
    coordinate : str
        One of the section coordinates (StabilityResult.coordinates), e.g. 'apex_height_m'.
    size : float
        The perturbation, in that coordinate's unit.
    gaits : int
        Gaits to follow it (≥ 1).

    Returns
    -------
    coordinates : tuple of str
    deviations : ndarray, shape (gaits, len(coordinates))
        The section state after each gait minus the unperturbed run's, in their units.
    """
    if not (isinstance(gaits, int) and gaits >= 1):
        raise ValueError(f"gaits = {gaits!r} must be an int >= 1")
    steady = _settle(controller, terrain, h_des, xdot_des, robot, settle_gaits, False, options)
    if coordinate not in steady.coordinates:
        raise ValueError(f"coordinate = {coordinate!r} must be one of "
                         f"{', '.join(steady.coordinates)}")
    dx = np.zeros(len(steady.coordinates))
    dx[steady.coordinates.index(coordinate)] = size
    return steady.coordinates, steady.advance(dx, gaits) - steady.advance(0 * dx, gaits)


def _restarted(program: TorqueProgram, elapsed: float, d_gamma: float) -> TorqueProgram:
    """A program that varies in time, restarted `elapsed` (s) after the foot-off that
    started it (its flight profiles' origin moved that much), with its leg-angle reference
    moved by d_gamma (rad) as γ_td is: the reference lands at γ_td."""
    changes = {name: getattr(program, name).advanced(elapsed)
               for name in ("gamma_ref", "flight_torque_ff") if getattr(program, name) is not None}
    if "gamma_ref" in changes:
        changes["gamma_ref"] = changes["gamma_ref"].shifted(d_gamma)
    return replace(program, **changes) if changes else program


def _check_standing(result: SimResult, robot: DetailedModelParams, what: str) -> None:
    fell = [e.t for e in result.events if e.kind == "fall"]
    if fell:
        raise NoSteadyGait(f"{what} fell at t = {fell[0]:.3f} s", fell_at=fell[0])


def _leg_moved(q: np.ndarray, qdot: np.ndarray, d_gamma: float, d_gammadot: float,
               d_l: float, d_ldot: float) -> tuple[np.ndarray, np.ndarray]:
    """The DM state with the leg's angle, extension and their rates changed by the given
    amounts (rad, rad/s, m, m/s) and the body's position and velocity unchanged: the foot
    moves, Eqs. (24), (25) and their rates."""
    l, gamma, x_ft, y_ft = q
    ldot, gammadot, xdot_ft, ydot_ft = qdot
    body = (x_ft - l * np.sin(gamma), y_ft + l * np.cos(gamma))                       # (24), (25)
    body_rate = (xdot_ft - ldot * np.sin(gamma) - l * gammadot * np.cos(gamma),
                 ydot_ft + ldot * np.cos(gamma) - l * gammadot * np.sin(gamma))
    l, gamma, ldot, gammadot = l + d_l, gamma + d_gamma, ldot + d_ldot, gammadot + d_gammadot
    q = np.array([l, gamma, body[0] + l * np.sin(gamma), body[1] - l * np.cos(gamma)])
    qdot = np.array([ldot, gammadot,
                     body_rate[0] + ldot * np.sin(gamma) + l * gammadot * np.cos(gamma),
                     body_rate[1] - ldot * np.cos(gamma) + l * gammadot * np.sin(gamma)])
    return q, qdot
