"""The effort-optimal stride beside closed-loop controllers at one set point and ground.

`compare(robot, terrain, h_des, xdot_des)` solves the periodic minimum-effort stride
(monopod.ocp.solve_stride, route 'auto', held to the mean forward speed ẋ_des) and runs every
named controller (default: every
controller of the registry monopod.controllers.CONTROLLERS that runs on the Detailed Model)
from an apex at the set point for `duration` seconds (monopod.studies.closed_loop), and puts
them in one table: effort per stride ∫τ² dt (N² m² s, the measure the OCP minimises), peak
torque, the apex height, the mean forward speed (apex-to-apex distance over the period) and
the apex speed held, fell or not, the acceptance of monopod.studies, and the ratio to the
optimum where it is comparable.

A controller's numbers are those of its steady gait: means over its last TAIL_GAITS
apex-to-apex strides (effort, apex height, mean and apex speeds), the largest |τ| over them.
It holds the set point when it does not fall and the mean apex-height and mean-speed errors
of those strides are within APEX_TOLERANCE_M and SPEED_TOLERANCE_MPS (the speed the
optimum is held to); only then is its effort compared with the optimum's (ratio = effort /
optimal effort). The optimum holds the set point by construction (its apex and mean-speed
constraints); the acceptance (settled within SETTLE_GAITS gaits) is a closed-loop criterion
and is not given for it.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from itertools import pairwise

import numpy as np

from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Targets
from monopod.ocp import OcpFailed, StrideSolution, solve_stride
from monopod.params import DetailedModelParams, Terrain
from monopod.studies import (
    APEX_TOLERANCE_M,
    SPEED_TOLERANCE_MPS,
    TAIL_GAITS,
    ClosedLoopRun,
    closed_loop,
    segment_errors,
)

COMPARE_DURATION_S = 6.0
"""Simulated time of each controller's run from an apex at the set point (s)."""
OPTIMUM = "optimal"
"""The optimum's name in the table."""
JSON_KEYS = {"name": "name", "effort": "effort_N2m2s", "ratio": "ratio",
             "peak_torque": "peak_torque_Nm", "apex_height": "apex_height_m",
             "mean_speed": "mean_speed_mps", "apex_speed": "apex_speed_mps", "held": "held",
             "fell": "fell",
             "fell_at": "fell_at_s", "accepted": "accepted", "note": "note"}
"""ComparisonRow's fields and their keys (with units) in Comparison.to_dict."""


def dm_controllers(robot: DetailedModelParams, h_des: float, xdot_des: float,
                   terrain: Terrain | None = None) -> tuple[str, ...]:
    """The registry's controllers, in its order, that can be built for `robot`, a Detailed
    Model, at the set point h_des (m), xdot_des (m/s) on `terrain` (one that refuses the
    robot raises a ValueError; one told the terrain, tracking, needs it)."""
    names = []
    for name in CONTROLLERS:
        try:
            make_controller(name, robot, Targets(h_des, xdot_des), terrain=terrain)
        except ValueError:
            continue
        names.append(name)
    return tuple(names)


@dataclass(frozen=True, kw_only=True)
class ComparisonRow:
    """One line of a comparison.

    Parameters
    ----------
    name : str
        OPTIMUM or the controller's registry name.
    effort : float or None
        ∫τ² dt per stride (N² m² s); for a controller the mean over its last TAIL_GAITS
        strides; None without a stride (the OCP failed, or fewer strides before a fall).
    peak_torque : float or None
        Largest |τ| over the stride(s) (Nm).
    apex_height, mean_speed, apex_speed : float or None
        The apex height (m), the mean forward speed over the stride (m/s, the speed held to
        ẋ_des) and the body's forward speed at the apex (m/s): the optimum's, a controller's
        means over its last TAIL_GAITS gaits.
    fell : bool
        The robot fell (monopod.studies.fall_time); False for the optimum.
    fell_at : float or None
        When it fell (s).
    held : bool
        The set point is held: no fall, the mean apex-height and mean-speed errors within
        APEX_TOLERANCE_M and SPEED_TOLERANCE_MPS (for the optimum: a stride was found).
    accepted : bool or None
        The acceptance of monopod.studies.segment_errors (settled within SETTLE_GAITS gaits,
        no fall); None for the optimum.
    ratio : float or None
        effort / the optimum's effort, where both exist and the set point is held.
    note : str
        Why a number is missing (the OCP's failure, the simulator's stop, a fall), or the
        route that found the optimum.
    """

    name: str
    effort: float | None
    peak_torque: float | None
    apex_height: float | None
    mean_speed: float | None
    apex_speed: float | None
    fell: bool
    fell_at: float | None
    held: bool
    accepted: bool | None
    ratio: float | None
    note: str = ""


@dataclass(kw_only=True)
class Comparison:
    """The optimum and the controllers at one set point.

    Attributes
    ----------
    terrain : Terrain
        The ground.
    h_des, xdot_des : float
        The set point: apex height (m) and forward speed (m/s).
    rows : list of ComparisonRow
        The optimum first, then the controllers in the order asked.
    solution : StrideSolution or None
        The optimum (None when the OCP failed).
    failure : OcpFailed or None
        Why the OCP failed.
    runs : dict
        Controller name → its ClosedLoopRun.
    """

    terrain: Terrain
    h_des: float
    xdot_des: float
    rows: list[ComparisonRow]
    solution: StrideSolution | None
    failure: OcpFailed | None
    runs: dict[str, ClosedLoopRun] = field(default_factory=dict)

    def row(self, name: str) -> ComparisonRow:
        """The row of OPTIMUM or of a controller."""
        return next(r for r in self.rows if r.name == name)

    def to_dict(self) -> dict:
        """The comparison as plain JSON values: each row's fields under JSON_KEYS (SI)."""
        return {"terrain": self.terrain.name, "h_des_m": self.h_des,
                "xdot_des_mps": self.xdot_des, "ocp_failed": self.failure is not None,
                "ocp_status": (self.failure.status if self.failure is not None
                               else self.solution.status),
                "rows": [{key: asdict(r)[name] for name, key in JSON_KEYS.items()}
                         for r in self.rows]}

    def table(self) -> str:
        """The rows as an aligned text table (one header line, one line per row)."""
        def number(value, width: int, digits: str) -> str:
            return f"{'-':>{width}}" if value is None else f"{value:{width}{digits}}"

        def flag(value) -> str:
            return "-" if value is None else ("yes" if value else "no")

        lines = [f"{'':12} {'effort':>9} {'ratio':>6} {'peak τ':>7} {'apex':>7} {'mean':>7} "
                 f"{'apex':>7} {'held':>5} {'fell':>6} {'accepted':>8}  note",
                 f"{'':12} {'N²m²s':>9} {'':>6} {'Nm':>7} {'m':>7} {'m/s':>7} {'m/s':>7} "
                 f"{'':>5} {'at s':>6} {'':>8}"]
        for r in self.rows:
            fell = "no" if not r.fell else f"{r.fell_at:.2f}"
            lines.append(f"{r.name:12} {number(r.effort, 9, '.4g')} {number(r.ratio, 6, '.3g')} "
                         f"{number(r.peak_torque, 7, '.3f')} {number(r.apex_height, 7, '.4f')} "
                         f"{number(r.mean_speed, 7, '.3f')} {number(r.apex_speed, 7, '.3f')} "
                         f"{flag(r.held):>5} {fell:>6} "
                         f"{flag(r.accepted):>8}  {r.note}")
        return "\n".join(lines)


def stride_efforts(run: ClosedLoopRun) -> list[tuple[float, float]]:
    """(∫τ² dt in N² m² s, max |τ| in Nm) of every apex-to-apex stride of a run, in order, up
    to a fall (the recorded torque, trapezoidal rule on the output grid)."""
    r = run.result
    apexes = [row["t_apex_s"] for row in run.gait_rows()]
    out = []
    for start, end in pairwise(apexes):
        inside = (r.t >= start) & (r.t <= end)
        tau = r.tau[inside]
        out.append((float(np.trapezoid(tau ** 2, r.t[inside])), float(np.max(np.abs(tau)))))
    return out


def controller_row(run: ClosedLoopRun, optimal_effort: float | None) -> ComparisonRow:
    """A controller's row from its run (module docstring).

    Parameters
    ----------
    run : ClosedLoopRun
        A one-segment run at the set point.
    optimal_effort : float or None
        The optimum's ∫τ² dt (N² m² s), for the ratio.

    Returns
    -------
    ComparisonRow
    """
    segment = run.study.segments[0]
    errors = segment_errors(run)[segment.key]
    tail = run.gait_rows()[-TAIL_GAITS:]
    strides = stride_efforts(run)[-TAIL_GAITS:]
    steady = len(tail) == TAIL_GAITS and len(strides) == TAIL_GAITS and not run.fell
    held = bool(steady and errors["apex_error_m"] < APEX_TOLERANCE_M
                and errors["speed_error_mps"] < SPEED_TOLERANCE_MPS)
    effort = float(np.mean([e for e, _ in strides])) if steady else None
    notes = [run.error] if run.error else []
    if run.fell:
        notes.append(f"fell at {run.fell_at:.2f} s")
    elif not steady:
        notes.append(f"fewer than {TAIL_GAITS} strides")
    elif not held:
        notes.append("does not hold the set point: no ratio")
    return ComparisonRow(
        name=run.controller_name, effort=effort,
        peak_torque=max(p for _, p in strides) if steady else None,
        apex_height=float(np.mean([g["apex_height_m"] for g in tail])) if steady else None,
        mean_speed=(float(np.mean([g["mean_speed_mps"] for g in tail
                                   if g["mean_speed_mps"] is not None])) if steady else None),
        apex_speed=float(np.mean([g["apex_speed_mps"] for g in tail])) if steady else None,
        fell=run.fell, fell_at=run.fell_at, held=held, accepted=bool(errors["accepted"]),
        ratio=(effort / optimal_effort if held and optimal_effort else None),
        note="; ".join(notes))


def optimum_row(h_des: float, solution: StrideSolution | None,
                failure: OcpFailed | None) -> ComparisonRow:
    """The optimum's row: its effort, peak torque and speeds at the apex height h_des (m), or
    its failure."""
    if solution is None:
        return ComparisonRow(name=OPTIMUM, effort=None, peak_torque=None, apex_height=None,
                             mean_speed=None, apex_speed=None, fell=False, fell_at=None,
                             held=False, accepted=None, ratio=None,
                             note=f"no stride found ({failure.status})")
    return ComparisonRow(name=OPTIMUM, effort=solution.effort, peak_torque=solution.peak_torque,
                         apex_height=h_des, mean_speed=solution.mean_speed,
                         apex_speed=solution.apex_speed, fell=False, fell_at=None,
                         held=True, accepted=None, ratio=1.0,
                         note=f"route {solution.guess_source}")


def compare(robot: DetailedModelParams, terrain: Terrain, h_des: float, xdot_des: float, *,
            controllers: tuple[str, ...] | None = None, duration: float = COMPARE_DURATION_S,
            options=None, max_iterations: int | None = None) -> Comparison:
    """The effort-optimal stride and closed-loop controllers side by side (module docstring).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    terrain : Terrain
        A compliant terrain.
    h_des, xdot_des : float
        Apex height (m) and forward speed (m/s) set point.
    controllers : tuple of str, optional
        Registry names (default dm_controllers: every one that runs on the DM).
    duration : float
        Simulated time of each controller's run (s).
    options : SimOptions, optional
        Simulator settings of the runs (defaults when None).
    max_iterations : int, optional
        The OCP's budget in IPOPT iterations (solve_stride's max_iterations).

    Returns
    -------
    Comparison
        Its `failure` says when the OCP found no stride (the controllers' rows are there).

    Raises
    ------
    ValueError
        A parameter or a controller name is out of range (the message names it).
    KeyboardInterrupt
        A run was interrupted (Ctrl-C).
    """
    names = (dm_controllers(robot, h_des, xdot_des, terrain) if controllers is None
             else tuple(controllers))
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown or not names:
        raise ValueError(f"controllers = {list(names)!r}: each must be one of "
                         f"{', '.join(CONTROLLERS)}")
    solution = failure = None
    try:
        solution = solve_stride(robot, terrain, h_des, xdot_des, objective="effort",
                                max_iterations=max_iterations)
    except OcpFailed as exc:
        failure = exc
    optimal = solution.effort if solution is not None else None
    rows, runs = [optimum_row(h_des, solution, failure)], {}
    for name in names:
        run = closed_loop(name, terrain, h_des=h_des, xdot_des=xdot_des, duration=duration,
                          options=options)
        if run.result.status.startswith("interrupted"):
            raise KeyboardInterrupt(run.result.status)
        runs[name] = run
        rows.append(controller_row(run, optimal))
    return Comparison(terrain=terrain, h_des=float(h_des), xdot_des=float(xdot_des), rows=rows,
                      solution=solution, failure=failure, runs=runs)
