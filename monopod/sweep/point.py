"""One sweep point, run where the task lands (a worker process or this one).

A point arrives as the plain dict of spec.SweepStudy.points and leaves as a row of plain
values (the columns of store.schema): nothing CasADi crosses a process boundary. The
generated libraries are compiled and loaded once per process, the Functions and the
simulator's integrators built once per thread (monopod.functions.PerThread), so a worker
may run tasks in several threads. `warm_up` runs once per process before any point: the
first caller (the worker plugin, or else the first task) runs it, a task arriving meanwhile
waits for it, and it never runs beside a point. Units: m, m/s, s, Nm, J.
"""
from __future__ import annotations

import io
import json
import math
import threading
import time

import numpy as np

from monopod.ocp import OcpFailed, WarmStartError, solve_stride, xmp2_stride
from monopod.ocp.envelope import EnvelopePoint, crude_checks, parse_held_gaits, speed_range
from monopod.params import TABLE4_ROBOT, TERRAIN_PRESETS, make_terrain
from monopod.sim import SimOptions
from monopod.studies import TAIL_GAITS, closed_loop, robot_for, segment_errors
from monopod.sweep.keys import EXTRA_DEFAULTS, ROBOT_KEYS
from monopod.sweep.spec import controller_options, sensor_noise, told_terrain

STATUSES = ("ok", "fell", "stopped", "error")
"""ok: ran to the end (simulate), IPOPT solved (optimize) or the speed search ended
(envelope, with or without strides found); fell: the robot fell (body
below 0.5 L or |γ| > 60°); stopped: the simulator or the solver stopped (its message in
`error`, the partial result scored); error: the point raised (its message in `error`)."""

WARM_UP_DURATION_S = 0.3


def point_terrain(point: dict):
    """The Terrain of a resolved point, built as spec built it (params.make_terrain).

    Parameters
    ----------
    point : dict
        A resolved point (spec.SweepStudy.points): terrain (a preset or 'custom'), kg
        (N/m^n), mu_s, mu_c (-), c_a (s/m), n (-), max_lambda (-).

    Returns
    -------
    Terrain
    """
    if point["terrain"] in TERRAIN_PRESETS:
        extra = {"max_lambda": point["max_lambda"]} if point["terrain"] != "rigid" else {}
        return make_terrain(point["terrain"], **extra)
    return make_terrain(None, **{k: point[k] for k in ("kg", "mu_s", "mu_c", "c_a", "n",
                                                         "max_lambda")})


def point_robot(point: dict, terrain):
    """The robot of a resolved simulate or optimize point: `robot_for` its terrain with the
    point's robot_* values (keys.ROBOT_KEYS; kg, m, Nm, ...).

    Parameters
    ----------
    point : dict
    terrain : Terrain
        The point's terrain (point_terrain).

    Returns
    -------
    DetailedModelParams or SimpleModelParams
    """
    nominal = robot_for(terrain)
    changes = {name: point[key] for key, (name, _) in ROBOT_KEYS.items()
               if key in point and point[key] != EXTRA_DEFAULTS[key]}
    return nominal.with_(**changes, source="Table 4, changed") if changes else nominal


_WARM_UP_LOCK = threading.Lock()
_warm_up_done = threading.Event()


def warm_up() -> None:
    """Compile and load the generated functions and the simulator's runtime functions in this
    process (a short x-MP-II run on Table 3's moderate ground, which also builds the
    Detailed Model's integrators for the calling thread), so that the first point does not
    pay for it.

    Once per process, and never beside a point: the first call runs it holding a
    process-wide lock, a call meanwhile (a task of another thread) waits for it, and later
    calls return at once. run_batch calls it before its first point, so a worker plugin
    that comes after the first task (a reused client registers it again) does nothing. A
    warm-up that raises is not tried again: the points then meet the failure and record it.
    """
    if _warm_up_done.is_set():
        return
    with _WARM_UP_LOCK:
        if _warm_up_done.is_set():
            return
        try:
            closed_loop("xmp2", make_terrain("moderate"), h_des=0.33, xdot_des=0.8,
                        duration=WARM_UP_DURATION_S)
        finally:
            _warm_up_done.set()


def run_batch(kind: str, points: list[dict], keys: list[str],
              keep_runs: bool) -> list[tuple[str, dict, bytes | None]]:
    """Run points one after the other (the task a worker receives).

    Parameters
    ----------
    kind : str
        'simulate', 'optimize' or 'envelope'.
    points : list of dict
        Resolved points (plain floats and strings).
    keys : list of str
        Their point keys, in the same order.
    keep_runs : bool
        Also return each point's full result as .npz bytes.

    Returns
    -------
    list of (key, row, bytes or None)
        One per point; a point that raises is an 'error' row and the batch goes on.
    """
    try:
        warm_up()   # once per process; waits while another thread warms up
    except Exception:  # the points meet the same failure and record it in their rows
        pass
    return [(key, *run_point(kind, point, keep_runs))
            for key, point in zip(keys, points, strict=True)]


def run_point(kind: str, point: dict, keep_run: bool = False) -> tuple[dict, bytes | None]:
    """One point, with its wall and CPU time.

    Parameters
    ----------
    kind : str
        'simulate' (simulate_point), 'optimize' (optimize_point) or 'envelope'
        (envelope_point).
    point : dict
        A resolved point.
    keep_run : bool
        Also return the full result as .npz bytes.

    Returns
    -------
    row : dict
        The columns of store.schema(kind) without the key and inputs; wall_s, cpu_s (s).
        Any exception becomes status 'error' with its message.
    blob : bytes or None
        The .npz of the SimResult or StrideSolution when keep_run and it exists.
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    try:
        row, blob = POINT_RUNNERS[kind](point, keep_run)
    except Exception as exc:  # any failure of one point is recorded, the sweep goes on
        row, blob = {"status": "error", "error": f"{type(exc).__name__}: {exc}"}, None
    row["wall_s"] = time.perf_counter() - started
    row["cpu_s"] = time.process_time() - cpu_started
    return row, blob


def simulate_point(point: dict, keep_run: bool) -> tuple[dict, bytes | None]:
    """A closed-loop run of the point (studies.closed_loop), scored as the acceptance does:
    the point's robot (its robot_* values), the controller told the point's told_terrain
    when it takes one (spec.told_terrain), its sensor model (spec.sensor_noise) and its
    integrator (SimOptions.solver; without one, SimOptions' default).

    Parameters
    ----------
    point : dict
        A resolved simulate point.
    keep_run : bool
        Also return the SimResult as .npz bytes.

    Returns
    -------
    row, blob
        status, error, gaits, apex_error_m, speed_error_mps, apex_speed_error_mps (mean
        absolute errors over the last TAIL_GAITS gaits of the apex height, m, of the
        strides' mean forward speed, m/s, the one `accepted` judges, and of the apex speed,
        m/s), settle_gaits, accepted (studies.segment_errors),
        fell_at_s, unreachable_gaits (unreachable_tail) and stride_metrics; the .npz bytes
        or None.
    """
    terrain = point_terrain(point)
    robot = point_robot(point, terrain)
    noise = sensor_noise(point)
    # the study's integrator, else SimOptions' default (the command's --integrator)
    integrator = {"solver": point["integrator"]} if "integrator" in point else {}
    run = closed_loop(point["controller"], terrain, h_des=point["h_des"],
                      xdot_des=point["xdot_des"], h0=point["h0"], xdot0=point["xdot0"],
                      duration=point["duration"], robot=robot,
                      controller_robot=robot_for(terrain),
                      options=SimOptions(sensor_noise=noise, **integrator),
                      told_terrain=told_terrain(point.get("told_terrain", ""), terrain),
                      **controller_options(point))
    scores = next(iter(segment_errors(run).values()))
    status = "fell" if run.fell else ("stopped" if run.error else "ok")
    row = {"status": status, "error": run.error, "gaits": scores["gaits"],
           "apex_error_m": scores["apex_error_m"], "speed_error_mps": scores["speed_error_mps"],
           "apex_speed_error_mps": scores["apex_speed_error_mps"],
           "settle_gaits": scores["settle_gaits"], "accepted": scores["accepted"],
           "fell_at_s": run.fell_at, "unreachable_gaits": unreachable_tail(run),
           **stride_metrics(run, robot)}
    blob = None
    if keep_run:
        buffer = io.BytesIO()
        run.result.save(buffer)
        blob = buffer.getvalue()
    return row, blob


def unreachable_tail(run) -> int | None:
    """How many of the run's last TAIL_GAITS gaits the controller flagged `unreachable` (it
    aimed below the set point because its stance torque was at τ_max gait after gait); None
    for a controller without the flag.

    Parameters
    ----------
    run : studies.ClosedLoopRun

    Returns
    -------
    int or None
    """
    flags = [r["unreachable"] for r in run.gait_rows()[-TAIL_GAITS:]]
    if not flags or all(f is None for f in flags):
        return None
    return sum(bool(f) for f in flags)


def stride_metrics(run, robot) -> dict[str, float]:
    """Energy and timing of the run's last gaits.

    Parameters
    ----------
    run : studies.ClosedLoopRun
    robot : DetailedModelParams or SimpleModelParams
        The robot simulated (its masses, g).

    Returns
    -------
    dict
        Means over the last TAIL_GAITS complete gaits with an apex (before any fall):
        energy_per_stride_J, the actuator's positive work ∫max(τ γ̇, 0) dt per gait (J);
        effort_per_stride_N2m2s, its effort ∫τ² dt per gait (N² m² s);
        cost_of_transport, that work over (total mass · g · the body's advance in the gait)
        (-, NaN below 1 mm of advance); stance_time_s; slip_time_s, the time after touchdown
        before the foot sticks (s). max_abs_torque_Nm: max |τ| over the whole run (Nm).
        NaN where the run has no such gait.
    """
    res = run.result
    tau = np.asarray(res.tau)
    out = {"max_abs_torque_Nm": float(np.max(np.abs(tau))) if tau.size else math.nan,
           "energy_per_stride_J": math.nan, "effort_per_stride_N2m2s": math.nan,
           "cost_of_transport": math.nan,
           "stance_time_s": math.nan, "slip_time_s": math.nan}
    apex_gaits = {r["gait"] for r in run.gait_rows()}
    tail = [g for g in res.gaits if g.index in apex_gaits and math.isfinite(g.t_lo)
            and (run.fell_at is None or g.t_lo <= run.fell_at)][-TAIL_GAITS:]
    if not tail:
        return out
    mass = getattr(robot, "M", None)
    mass = robot.M + robot.m_l if mass is not None else robot.m_b
    power = np.maximum(tau * res.qdot[:, 1], 0.0)
    works, efforts, cots = [], [], []
    for g in tail:
        inside = (res.t >= g.t_start) & (res.t <= g.t_lo)
        work = float(np.trapezoid(power[inside], res.t[inside]))
        efforts.append(float(np.trapezoid(tau[inside] ** 2, res.t[inside])))
        advance = float(np.interp(g.t_lo, res.t, res.body_pos[:, 0])
                        - np.interp(g.t_start, res.t, res.body_pos[:, 0]))
        works.append(work)
        cots.append(work / (mass * robot.g * advance) if abs(advance) > 1e-3 else math.nan)
    out.update(energy_per_stride_J=float(np.mean(works)),
               effort_per_stride_N2m2s=float(np.mean(efforts)),
               cost_of_transport=float(np.mean(cots)),
               stance_time_s=float(np.mean([g.stance_time for g in tail])),
               slip_time_s=float(np.mean([g.slip_duration for g in tail])))
    return out


def optimize_point(point: dict, keep_run: bool) -> tuple[dict, bytes | None]:
    """The optimal periodic stride at the point, as `monopod optimize` solves it.

    Parameters
    ----------
    point : dict
        A resolved optimize point (terrain, h_des in m, xdot_des in m/s, objective, the
        robot_* values of the robot whose stride is solved: point_robot).
    keep_run : bool
        Also return the StrideSolution as .npz bytes.

    Returns
    -------
    row, blob
        optimal_cost (N²m²s or J), success, solve_time_s (s) from monopod.ocp.solve_stride
        (guess 'auto', held to the mean forward speed xdot_des); xmp2_cost and ratio =
        xmp2_cost / optimal_cost only where
        x-MP-II's steady stride is a fair reference (SimulatedStride.verdict
        'comparable', by its mean speed), else NaN with the reason in `error`. IPOPT
        failing is 'stopped' with its message.
    """
    terrain = point_terrain(point)
    h_des, xdot_des, objective = point["h_des"], point["xdot_des"], point["objective"]
    robot = point_robot(point, terrain)
    row = {"status": "ok", "error": None, "optimal_cost": math.nan, "xmp2_cost": math.nan,
           "ratio": math.nan, "success": False, "solve_time_s": math.nan}
    try:
        reference = xmp2_stride(robot, terrain, h_des, xdot_des)
    except WarmStartError as exc:
        reference, row["error"] = None, f"x-MP-II has no steady stride here ({exc})"
    try:
        solution = solve_stride(robot, terrain, h_des, xdot_des, objective=objective)
    except OcpFailed as exc:
        row.update(status="stopped", error=f"OcpFailed (IPOPT status {exc.status}): {exc}",
                   solve_time_s=exc.solve_time_s)
        return row, None
    row.update(optimal_cost=solution.cost, success=True, solve_time_s=solution.solve_time_s)
    if reference is not None:
        if not hasattr(reference, objective):
            row["error"] = f"x-MP-II's stride has no {objective} to compare"
        elif reference.verdict(h_des, xdot_des) == "comparable":
            row["xmp2_cost"] = getattr(reference, objective)
            row["ratio"] = row["xmp2_cost"] / solution.cost
        else:
            row["error"] = reference.describe(h_des, xdot_des)
    blob = None
    if keep_run:
        buffer = io.BytesIO()
        solution.save(buffer)
        blob = buffer.getvalue()
    return row, blob


def envelope_point(point: dict, keep_run: bool) -> tuple[dict, None]:
    """The feasibility envelope at a terrain and apex height: the speed search
    (monopod.ocp.envelope.speed_range, from its seeds and the point's held gaits), then the
    crude route at the slowest, middle and fastest speed with a no-slip stride
    (crude_checks).

    Parameters
    ----------
    point : dict
        A resolved envelope point (its terrain's kg, mu_s, mu_c, c_a, n, max_lambda, a
        preset's filled in; h_des in m; allow_slip; held_gaits as
        envelope.format_held_gaits writes them).
    keep_run : bool
        Unused: an envelope point keeps no run.

    Returns
    -------
    row, None
        store.METRIC_COLUMNS['envelope'] (mean speeds in m/s; null where no stride was
        found; the lists as JSON text).
    """
    where = EnvelopePoint(point["kg"], point["max_lambda"], point["h_des"], point["mu_s"],
                          point["mu_c"], point["c_a"], point["n"])
    found = speed_range(TABLE4_ROBOT, where, allow_slip=point["allow_slip"],
                        held_gaits=parse_held_gaits(point["held_gaits"]))
    checks = crude_checks(TABLE4_ROBOT, where, found)
    row = {"status": "ok", "error": None,
           **{k: found[k] for k in ("xdot_min_mps", "xdot_max_mps", "first_none_below_mps",
                                    "first_none_above_mps", "cost_of_transport_min",
                                    "cost_of_transport_speed_mps", "held_gaits_tried",
                                    "held_gaits_solved", "solves", "failures")},
           **{k: json.dumps(found[k]) for k in ("intervals_mps", "intervals_no_slip_mps",
                                                 "speeds")},
           "failure_statuses": json.dumps(found["failure_statuses"], sort_keys=True),
           "search_s": found["time_s"], "crude_checked": len(checks),
           "crude_solved": sum(c["success"] for c in checks),
           "crude_checks": json.dumps(checks)}
    return row, None


POINT_RUNNERS = {"simulate": simulate_point, "optimize": optimize_point,
                 "envelope": envelope_point}
"""The function that runs one point of each kind."""
