"""Closed-loop studies: one controller on a schedule of terrains and set points.

A `Study` is an initial apex state and a tuple of `Segment`s (a stretch of time on one
terrain with one pair of set points). `run_study(controller, study)` simulates it (the
Detailed Model of Table 4 on compliant ground, the Simple Model of Fig. 2 on rigid ground)
and returns a `ClosedLoopRun` with the per-gait apex table; `segment_errors` scores it
against the acceptance below (mean absolute apex-height and mean-speed errors over the last
gaits of each segment, gaits to settle, falls). `closed_loop` is the single-terrain run behind
`monopod simulate` (its verdict, gait table and files: monopod.run_report); `demo` is `make
demo`. The paper's schedules (Figs. 2, 10, 12) are in
`monopod.reproduce.schedules`. Units: m, m/s, s, rad, Nm.

The paper states no acceptance criterion; ours (the README's "What we found" uses it) is:
within SETTLE_GAITS gaits after each change of terrain or set point, every later apex of the
segment is within APEX_TOLERANCE_M of h_des, the mean forward speed of the stride ending at
it (apex-to-apex distance over its period, `mean_speed_mps`) within SPEED_TOLERANCE_MPS of
ẋ_des, and the robot does not fall (body below FALL_HEIGHT_FRACTION · L or |γ| beyond
FALL_ANGLE_RAD). The speed judged is the mean one, not the body's speed at the apex
(`apex_speed_mps`, reported beside it): the leg swings through the apex, so the body's
apex speed is not the speed the gait travels at. The controllers still aim at the apex
speed, the paper's ẋ_des; only the judgement is by the mean speed.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from monopod import sim
from monopod.controllers import make_controller
from monopod.controllers.base import Controller, Targets
from monopod.params import (
    FIG2_ROBOT,
    TABLE3_TERRAINS,
    TABLE4_ROBOT,
    DetailedModelParams,
    SimpleModelParams,
    Terrain,
)
from monopod.results import SimResult, SimulationError
from monopod.terrain import TerrainSchedule


@dataclass(frozen=True)
class Segment:
    """A stretch of a study on one terrain with one pair of set points.

    Parameters
    ----------
    key : str
        Names the segment (gait rows, summary.json).
    terrain : Terrain
        The ground of the whole segment.
    duration : float
        Length of the segment (s).
    h_des : float
        Apex-height set point (m).
    xdot_des : float
        Forward-speed set point (m/s).
    """

    key: str
    terrain: Terrain
    duration: float
    h_des: float
    xdot_des: float


@dataclass(frozen=True)
class Study:
    """A closed-loop run: an initial apex state, then segments back to back.

    Parameters
    ----------
    h0 : float
        Initial apex height of the body (m).
    xdot0 : float
        Initial forward speed (m/s).
    segments : tuple of Segment
        In time order; the first starts at t = 0, each next one where the previous ends.
    """

    h0: float
    xdot0: float
    segments: tuple[Segment, ...]

    @property
    def duration(self) -> float:
        """Total simulated time (s)."""
        return sum(s.duration for s in self.segments)

    def start_times(self) -> list[float]:
        """Start time of every segment (s), in order."""
        starts, t = [], 0.0
        for s in self.segments:
            starts.append(t)
            t += s.duration
        return starts

    def segment_at(self, t: float) -> Segment:
        """The segment in force at time `t`.

        Parameters
        ----------
        t : float
            Time from the start of the run (s); a time within 1e-12 s of a segment's start
            belongs to the segment starting there.

        Returns
        -------
        Segment
        """
        k = max(i for i, t0 in enumerate(self.start_times()) if t >= t0 - 1e-12)
        return self.segments[k]


SETTLE_GAITS = 8
"""Acceptance: errors must be within bounds within this many gaits after a change."""
TAIL_GAITS = 5
"""Errors are the mean absolute error over the last TAIL_GAITS gaits of a segment."""
APEX_TOLERANCE_M = 0.005
"""Acceptance bound on |apex height − h_des| (m)."""
SPEED_TOLERANCE_MPS = 0.05
"""Acceptance bound on |mean forward speed − ẋ_des| (m/s), the mean speed of the stride
ending at each apex (`mean_speed_mps`)."""
FALL_HEIGHT_FRACTION = 0.5
"""Fell: the body below 0.5 L ..."""
FALL_ANGLE_RAD = math.radians(60.0)
"""... or the leg beyond |γ| = 60° (rad)."""


def first_settled(ok: list[bool]) -> int | None:
    """Gaits to settle: the first index k from which every ok[k:] holds.

    Parameters
    ----------
    ok : list of bool
        Per gait, in order, whether the gait is within bounds.

    Returns
    -------
    int or None
        k, or None if never (also for an empty list).
    """
    return next((k for k in range(len(ok)) if all(ok[k:])), None)


def speed_within(row: dict, xdot_des: float, tolerance: float = SPEED_TOLERANCE_MPS) -> bool:
    """Whether a gait row's mean forward speed is within `tolerance` of `xdot_des`.

    Parameters
    ----------
    row : dict
        A gait row (GAIT_ROW_FIELDS).
    xdot_des : float
        The forward-speed set point (m/s).
    tolerance : float
        The bound on |mean_speed_mps − xdot_des| (m/s).

    Returns
    -------
    bool
        True also for the run's first row, which has no stride before it whose mean speed
        could be judged (`mean_speed_mps` None): it is judged by its apex height alone.
    """
    speed = row["mean_speed_mps"]
    return speed is None or abs(speed - xdot_des) < tolerance


def plural(n: int, word: str) -> str:
    """`n` and `word` with an English plural s: '1 gait', '3 gaits'."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def targets_schedule(study: Study) -> Callable[[float], Targets]:
    """The set points of `study` as the simulator asks for them.

    Parameters
    ----------
    study : Study

    Returns
    -------
    callable
        t (s) -> Targets of the segment in force at t (the simulator asks at t = 0 and at
        every foot-off).
    """
    def at(t: float) -> Targets:
        seg = study.segment_at(t)
        return Targets(seg.h_des, seg.xdot_des)
    return at


GAIT_ROW_FIELDS = {
    "gait": ("index j of the SimResult's gait: the flight after liftoff j-1 with its apex, then "
             "the stance up to liftoff j (gait 0 starts at t = 0)"),
    "t_apex_s": "time of the apex in the gait's flight (s)",
    "apex_height_m": "body height at that apex (m)",
    "apex_speed_mps": "body forward speed at that apex (m/s): what the controllers aim at",
    "mean_speed_mps": ("mean forward speed of the stride ending at that apex: the body's "
                       "apex-to-apex distance over the time since the previous apex (m/s), "
                       "the speed the acceptance judges; null for the first apex"),
    "h_des_m": "apex-height set point in force (m)",
    "xdot_des_mps": "forward-speed set point in force (m/s)",
    "segment": "segment key of the study",
    "terrain": "terrain name",
    "stance_time_s": "duration of the gait's stance (s)",
    "rebounds": "foot-offs inside the stance treated as rebounds",
    "slip_duration_s": "time after touchdown before the foot first sticks (s)",
    "unreachable": ("the controller's flag on the program of this gait: true when the set "
                    "point was beyond τ_max gait after gait and the controller aims at the "
                    "nearest gait it can hold (xmp2_robust's gait_log); null for controllers "
                    "that do not flag; never true in a run that held its set point "
                    "(run_report.reported_rows)"),
}
"""The keys of ClosedLoopRun.gait_rows() (and of `monopod simulate --json`)."""


@dataclass(frozen=True, kw_only=True)
class ClosedLoopRun:
    """One closed-loop run of a study.

    Parameters
    ----------
    controller_name : str
        Its name in the registry `monopod.controllers.CONTROLLERS`.
    controller : Controller
        The controller object after the run (its logs, e.g. x-MP-II's steps).
    study : Study
    result : SimResult
        The simulator's result; the partial result when the simulator stopped.
    fell_at : float or None
        Time of the fall (s, `fall_time`), None if the robot did not fall.
    error : str or None
        The simulator's error message when it stopped early, else None.
    """

    controller_name: str
    controller: Controller
    study: Study
    result: SimResult
    fell_at: float | None
    error: str | None = None

    @property
    def fell(self) -> bool:
        """Whether the robot fell during the run."""
        return self.fell_at is not None

    @property
    def interrupted(self) -> bool:
        """Whether the run was interrupted (Ctrl-C or SIGTERM) before its end."""
        return self.result.status.startswith("interrupted")

    @property
    def status(self) -> str:
        """The run's status: the simulator's ('complete', 'error: ...', 'interrupted at t =
        ... s'), except that a fall is reported at `fell_at`, the one fall time of the
        study (`fall_time`): 'fell at t = ... s'. The simulator itself stops a fallen run a
        little later, where the body passes below SimOptions.fall_height_fraction · L."""
        if self.fell and not self.interrupted:
            return f"fell at t = {self.fell_at:.6f} s"
        return self.result.status

    def gait_rows(self) -> list[dict]:
        """One row per gait with an apex in its flight, up to a fall.

        Returns
        -------
        list of dict
            The keys and units of GAIT_ROW_FIELDS.
        """
        rows = []
        flags = {round(step.t_lo, 9): bool(step.unreachable)
                 for step in getattr(self.controller, "gait_log", ())}
        r = self.result
        previous = None   # (t, x) of the body at the previous apex
        for g in r.gaits:
            if not math.isfinite(g.apex_height):
                continue
            if self.fell_at is not None and g.t_apex > self.fell_at:
                break
            seg = self.study.segment_at(g.t_apex)
            x = float(np.interp(g.t_apex, r.t, r.body_pos[:, 0]))  # apexes are samples
            mean_speed = (None if previous is None
                          else (x - previous[1]) / (g.t_apex - previous[0]))
            previous = (g.t_apex, x)
            rows.append({"gait": g.index, "t_apex_s": g.t_apex, "apex_height_m": g.apex_height,
                         "apex_speed_mps": g.apex_speed, "mean_speed_mps": mean_speed,
                         "h_des_m": seg.h_des,
                         "xdot_des_mps": seg.xdot_des, "segment": seg.key,
                         "terrain": seg.terrain.name, "stance_time_s": g.stance_time,
                         "rebounds": g.rebounds, "slip_duration_s": g.slip_duration,
                         "unreachable": flags.get(round(g.t_start, 9))})
        return rows


def robot_for(terrain: Terrain) -> DetailedModelParams | SimpleModelParams:
    """The robot a study runs on `terrain`: the Simple Model of Fig. 2 (FIG2_ROBOT) on rigid
    ground, the Detailed Model of Table 4 (TABLE4_ROBOT) otherwise."""
    return FIG2_ROBOT if terrain.model == "rigid" else TABLE4_ROBOT


def fall_time(result: SimResult, L: float) -> float | None:
    """When the robot fell: the body below FALL_HEIGHT_FRACTION · L or |γ| > FALL_ANGLE_RAD.

    Parameters
    ----------
    result : SimResult
    L : float
        The leg's free length (m).

    Returns
    -------
    float or None
        The first recorded time of a fall (s), None if never.
    """
    bad = ((result.body_pos[:, 1] < FALL_HEIGHT_FRACTION * L)
           | (np.abs(result.q[:, 1]) > FALL_ANGLE_RAD))
    idx = np.flatnonzero(bad)
    return float(result.t[idx[0]]) if idx.size else None


def run_study(controller_name: str, study: Study, *, options=None,
              robot: DetailedModelParams | SimpleModelParams | None = None,
              controller_robot: DetailedModelParams | SimpleModelParams | None = None,
              told_terrain: Terrain | TerrainSchedule | None = None,
              **controller_options) -> ClosedLoopRun:
    """Simulate `study` under the named controller.

    The robot is `robot`, by default `robot_for` the study's terrain (all segments rigid, or
    all compliant). A simulator failure is kept as the partial result with its message; a
    failure after a fall counts as the fall.

    Parameters
    ----------
    controller_name : str
        A key of `monopod.controllers.CONTROLLERS`.
    study : Study
    options : SimOptions, optional
        Simulator settings (defaults when None).
    robot : DetailedModelParams or SimpleModelParams, optional
        The robot simulated (default: `robot_for` the terrain), of the terrain's model (a
        Detailed Model on compliant ground, the Simple Model on rigid ground); e.g. a
        co-designed `StrideSolution.robot`.
    controller_robot : DetailedModelParams or SimpleModelParams, optional
        The robot the controller is designed for (default: `robot`): the nominal robot
        where the simulated one is a perturbed draw of it.
    told_terrain : Terrain or TerrainSchedule, optional
        What a controller that knows the terrain model (tracking) is told (default: the
        study's own terrains); the others measure the ground and ignore it.
    **controller_options
        Constructor options of the controller (`monopod.controllers.make_controller`).

    Returns
    -------
    ClosedLoopRun
    """
    terrains = {s.terrain.model == "rigid" for s in study.segments}
    if len(terrains) != 1:
        raise ValueError("study.segments must be all rigid (SM) or all compliant (DM)")
    nominal = robot_for(study.segments[0].terrain)
    robot = nominal if robot is None else robot
    controller_robot = robot if controller_robot is None else controller_robot
    for name, value in (("robot", robot), ("controller_robot", controller_robot)):
        if type(value) is not type(nominal):
            raise ValueError(f"{name} = {value!r} must be a {type(nominal).__name__} on this "
                             f"study's {'rigid' if next(iter(terrains)) else 'compliant'} "
                             f"ground")
    first = study.segments[0]
    schedule = TerrainSchedule(tuple((t0, s.terrain) for t0, s in
                                     zip(study.start_times(), study.segments, strict=True)))
    controller = make_controller(controller_name, controller_robot,
                                 Targets(first.h_des, first.xdot_des),
                                 terrain=schedule if told_terrain is None else told_terrain,
                                 **controller_options)
    initial = sim.flight_state(robot, study.h0, study.xdot0)
    error = None
    try:
        result = sim.simulate(robot, schedule, controller, initial, study.duration,
                              targets_schedule(study), options=options)
    except SimulationError as exc:
        result, error = exc.result, str(exc)
    return ClosedLoopRun(controller_name=controller_name, controller=controller, study=study,
                         result=result, fell_at=fall_time(result, robot.L), error=error)


def closed_loop(controller_name: str, terrain: Terrain, *, h_des: float, xdot_des: float,
                h0: float | None = None, xdot0: float | None = None,
                duration: float = 5.0, options=None,
                robot: DetailedModelParams | SimpleModelParams | None = None,
                controller_robot: DetailedModelParams | SimpleModelParams | None = None,
                told_terrain: Terrain | None = None, **controller_options) -> ClosedLoopRun:
    """One terrain with fixed set points (the run behind `monopod simulate`).

    Parameters
    ----------
    controller_name : str
        A key of `monopod.controllers.CONTROLLERS`.
    terrain : Terrain
    h_des : float
        Apex-height set point (m).
    xdot_des : float
        Forward-speed set point (m/s).
    h0 : float, optional
        Initial apex height (m); default h_des.
    xdot0 : float, optional
        Initial forward speed (m/s); default xdot_des.
    duration : float
        Simulated time (s).
    options : SimOptions, optional
        Simulator settings (defaults when None).
    robot, controller_robot : DetailedModelParams or SimpleModelParams, optional
        The robot simulated and the robot the controller is designed for (run_study).
    told_terrain : Terrain, optional
        What a controller that knows the terrain model is told (default: `terrain`).
    **controller_options
        Constructor options of the controller (`monopod.controllers.make_controller`).

    Returns
    -------
    ClosedLoopRun
        With a one-segment study whose key is the terrain's name.
    """
    study = Study(h0=h_des if h0 is None else h0, xdot0=xdot_des if xdot0 is None else xdot0,
                  segments=(Segment(terrain.name, terrain, duration, h_des, xdot_des),))
    return run_study(controller_name, study, options=options, robot=robot,
                     controller_robot=controller_robot, told_terrain=told_terrain,
                     **controller_options)


def segment_errors(run: ClosedLoopRun) -> dict[str, dict]:
    """Score every segment of a run against the acceptance (module docstring).

    Parameters
    ----------
    run : ClosedLoopRun

    Returns
    -------
    dict
        Per segment key a dict: ``apex_error_m`` (m), ``speed_error_mps`` (m/s, the mean
        forward speed's: what is judged) and ``apex_speed_error_mps`` (m/s, the apex
        speed's, reported beside it), the mean absolute errors over the segment's last
        TAIL_GAITS gaits (the speed error over those with a stride before them: not the
        run's first; None with fewer gaits); ``settle_gaits``, the gaits after the change
        until every later gait of the segment is within APEX_TOLERANCE_M and its mean speed
        within SPEED_TOLERANCE_MPS (`speed_within`; None if never, or after a fall);
        ``gaits``, the segment's gait rows; ``fell``, during or before the segment;
        ``accepted``, settled within SETTLE_GAITS gaits and no fall.
    """
    rows = run.gait_rows()
    out = {}
    for t0, seg in zip(run.study.start_times(), run.study.segments, strict=True):
        mine = [r for r in rows if r["segment"] == seg.key]
        fell = run.fell_at is not None and run.fell_at < t0 + seg.duration
        entry = {"gaits": len(mine), "fell": bool(fell)}
        if len(mine) >= TAIL_GAITS:
            tail = mine[-TAIL_GAITS:]
            entry["apex_error_m"] = float(np.mean([abs(r["apex_height_m"] - seg.h_des)
                                                   for r in tail]))
            entry["speed_error_mps"] = float(np.mean(
                [abs(r["mean_speed_mps"] - seg.xdot_des) for r in tail
                 if r["mean_speed_mps"] is not None]))
            entry["apex_speed_error_mps"] = float(np.mean(
                [abs(r["apex_speed_mps"] - seg.xdot_des) for r in tail]))
        else:
            entry["apex_error_m"] = entry["speed_error_mps"] = None
            entry["apex_speed_error_mps"] = None
        ok = [abs(r["apex_height_m"] - seg.h_des) < APEX_TOLERANCE_M
              and speed_within(r, seg.xdot_des) for r in mine]
        settle = first_settled(ok)
        entry["settle_gaits"] = settle if (mine and not fell) else None
        entry["accepted"] = bool(settle is not None and settle <= SETTLE_GAITS and not fell)
        out[seg.key] = entry
    return out


DEMO_SET_POINTS = (0.33, 0.8)  # h_des (m), ẋ_des (m/s), the paper's mid set point
DEMO_DURATION = 4.0            # s per terrain
DEMO_CONTROLLERS = ("xmp2_robust", "xmp2", "xmp2_full")
"""The default controller first, then the paper's x-MP-II as printed and with full energies."""


def demo(plot_path: Path) -> list[ClosedLoopRun]:
    """`make demo`: x-MP-II on each Table-3 terrain from h0 = 0.32 m, ẋ0 = 1.0 m/s (Fig. 10's
    start) to (0.33 m, 0.8 m/s): the robust x-MP-II (the default controller) beside the
    paper's, per Table 2 (energies (45), (46)) and with the full energies (43), (44); prints a
    table and saves a figure of all runs. An interrupted run (Ctrl-C) stops the demo with
    KeyboardInterrupt before anything is printed."""
    from monopod import plotting  # matplotlib only for the demo: `monopod --help` imports studies

    h_des, xdot_des = DEMO_SET_POINTS
    runs = []
    for name in DEMO_CONTROLLERS:
        for terrain in ("stiff", "moderate", "soft"):
            run = closed_loop(name, TABLE3_TERRAINS[terrain], h_des=h_des, xdot_des=xdot_des,
                              h0=0.32, xdot0=1.0, duration=DEMO_DURATION)
            if run.interrupted:   # a cut run is no result: stop, print nothing
                raise KeyboardInterrupt
            runs.append(run)
    plotting.plot_demo(runs, plot_path)
    print(f"x-MP-II, Table 4 robot, h0 = 0.32 m, xdot0 = 1.0 m/s -> h_des = {h_des} m, "
          f"xdot_des = {xdot_des} m/s, {DEMO_DURATION:g} s per terrain "
          "(xmp2_robust: the default; xmp2: Table 2; xmp2_full: full energies (43), (44))")
    print("(mean-speed err: the mean forward speed over the stride, judged by the acceptance)")
    print(f"{'controller':>11} {'terrain':>9} {'gaits':>5} {'apex err mm':>11} "
          f"{'mean-speed err m/s':>18} {'settle':>6} {'max|tau| Nm':>11} {'fell':>5}")
    for run in runs:
        e = next(iter(segment_errors(run).values()))
        apex = "-" if e["apex_error_m"] is None else f"{1e3 * e['apex_error_m']:.2f}"
        speed = "-" if e["speed_error_mps"] is None else f"{e['speed_error_mps']:.4f}"
        settle = "-" if e["settle_gaits"] is None else str(e["settle_gaits"])
        tau = float(np.max(np.abs(run.result.tau))) if len(run.result.tau) else float("nan")
        print(f"{run.controller_name:>11} {run.study.segments[0].key:>9} {e['gaits']:>5} "
              f"{apex:>11} {speed:>18} {settle:>6} {tau:11.2f} {run.fell!s:>5}")
    print(f"figure: {plot_path}")
    return runs
