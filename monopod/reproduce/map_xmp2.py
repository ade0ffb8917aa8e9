"""Where x-MP-II works: a sweep over terrains and set points (the paper shows its handful of
operating points only).

GAIT_CONTROLLERS over k_g ∈ [5e4, 5e5] N/m^1.5 (Table 3's grounds lie inside), max λ ∈ [1, 3]
(Fig. 12's permanent deformation on Table 3's moderate friction and damping), h_des ∈
[0.31, 0.36] m and ẋ_des ∈ [0, 1.2] m/s, 6 s from the apex at the set points, on the
monopod.sweep engine (one worker process per core). `map_xmp2` runs GRID (315 points per
controller), `map_xmp2_quick` QUICK_GRID (12 per controller). Then a few runs in this
process (CASES) show why the falls happen, with x-MP-II's own numbers
(XMP2Controller.steps); monopod.reproduce.map_falls explains xmp2_robust's.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from monopod.comparison import compare
from monopod.ocp.envelope import VERDICTS
from monopod.ocp.feasibility import Envelope
from monopod.params import TABLE4_ROBOT, make_terrain
from monopod.reproduce.envelope import TABLE as ENVELOPE_TABLE
from monopod.reproduce.map_falls import fall_time, falls_row, robust_falls
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.studies import APEX_TOLERANCE_M, SPEED_TOLERANCE_MPS, TAIL_GAITS, closed_loop
from monopod.sweep import plots
from monopod.sweep.engine import run_sweep
from monopod.sweep.point import STATUSES

PAPER_CONTROLLERS = ("xmp2", "xmp2_full")
"""x-MP-II as the paper gives it, with the energies (45), (46) of Table 2 and with (43), (44)."""
GAIT_CONTROLLERS = (*PAPER_CONTROLLERS, "xmp2_robust")
"""The x-MP-II gait controllers the map covers (names in monopod.controllers.CONTROLLERS): a
new variant joins this tuple and the sweep, the summary, the figure and the report rows
follow."""
TRACKING = "tracking"
"""The stride-tracking controller (told the terrain: it knows the ground model); map_xmp2 runs
it at the points where the envelope has a stride only (it holds a stride, so it has nothing
to track where none was found)."""
DURATION_S = 6.0
GRID = {"kg": [float(v) for v in np.geomspace(5e4, 5e5, 3)], "max_lambda": [1.0, 2.0, 3.0],
        "h_des": [0.31, 0.335, 0.36], "xdot_des": [round(0.1 * i, 1) for i in range(13)]}
"""The map's grid: its k_g, max λ and h_des are the nodes of the OCP feasibility envelope
(reproduce/envelope.py runs the same terrains and speeds), so that every point has the
envelope's own verdict."""
QUICK_GRID = {"kg": [5e4, 5e5], "max_lambda": [1.0, 3.0], "h_des": [0.36],
              "xdot_des": [0.0, 0.6, 1.2]}
SOFT_KG = 1.6e5
"""k_g (N/m^1.5) at and below which the report calls the ground soft."""
SLOW_KG, SLOW_XDOT, SLOW_HEIGHTS = 5e5, 0.2, (0.31, 0.335, 0.36)
CASES = {"standing": (5e5, 1.0, 0.335, 0.0), "deforming": (1.58e5, 3.0, 0.335, 0.8),
         "sinking": (5e4, 1.0, 0.31, 0.8),
         **{f"slow_{h:g}": (SLOW_KG, 1.0, h, SLOW_XDOT) for h in SLOW_HEIGHTS}}
"""(k_g, max λ, h_des, ẋ_des) of the runs examined in this process: a fall at ẋ_des = 0, one
on deforming soft ground, one on the softest ground at the lowest height, and ẋ_des = 0.2
m/s on stiff ground at three heights."""
LEG_SWING_STRIDES = ((5e4, 1.0, 0.31, 0.8), (5e5, 1.0, 0.31, 0.8))
"""(k_g, max λ, h_des, ẋ_des) of two points inside the OCP envelope 1 cm above the leg
length, where the leg still swings through the apex: the effort-optimal stride there beside
the controller's held gait, measured by the mean forward speed (stride length over period:
what the envelope and the acceptance judge) and by the body's apex speed, with the leg's
rate at the apex."""
REST_STARTS = {"terrain": ["stiff", "moderate", "soft"], "max_lambda": [1.0, 2.0, 3.0],
               "h_des": GRID["h_des"], "xdot_des": [0.0]}
"""xmp2_robust from an apex at rest at ẋ_des = 0 on Table 3's three grounds with max λ 1-3 at
the map's heights (`rest_starts` of map_xmp2): the default controller must not fall."""
HEIGHT_MISS_STRIDES = ((1.58e5, 3.0, 0.335, 1.0), (5e4, 1.0, 0.36, 1.0))
"""(k_g, max λ, h_des, ẋ_des) of two points inside the OCP envelope where xmp2_robust holds the
speed but its apex falls short (its stance torque at τ_max, the apex target shaped down): the
effort-optimal stride there beside the controller's held gait, at the touchdown."""


def study(name: str, grid: dict) -> dict:
    """The sweep study of GAIT_CONTROLLERS over `grid`.

    Parameters
    ----------
    name : str
        The study's name.
    grid : dict
        kg (N/m^1.5), max_lambda (-), h_des (m), xdot_des (m/s) lists.

    Returns
    -------
    dict
        The study in monopod.sweep.study_from_dict's form, DURATION_S per point.
    """
    return {"study": {"name": name, "kind": "simulate", "duration": DURATION_S},
            "grid": {"controller": list(GAIT_CONTROLLERS), **grid}}


def run(out_dir: Path) -> FigureResult:
    """`make reproduce FIGS=map_xmp2`: GRID into out_dir (map_xmp2.png, map_xmp2.parquet)."""
    return run_map(out_dir, "map_xmp2", GRID)


def run_map(out_dir: Path, key: str, grid: dict) -> FigureResult:
    """Sweep GAIT_CONTROLLERS over `grid` and explain the falls.

    Parameters
    ----------
    out_dir : Path
        Where <key>.png (the map) and <key>.parquet (its rows) go.
    key : str
        The summary.json key.
    grid : dict
        As `study`.

    Returns
    -------
    FigureResult
        Summary: per controller points, ok, fell, stopped, error, accepted; the grid, the
        wall time (s), the fall fraction by ẋ_des and the CASES runs; the report rows.
    """
    with tempfile.TemporaryDirectory(prefix=f"{key}-") as folder:
        outcome = run_sweep(study(key, grid), folder, progress=False,
                            log=lambda line: print(line, flush=True))
    table = outcome.table.copy()
    table["envelope_verdict"] = envelope_verdicts(table, out_dir)
    controllers = GAIT_CONTROLLERS
    if key == "map_xmp2":
        table, controllers = _with_tracking(table), (*GAIT_CONTROLLERS, TRACKING)
    table.to_parquet(out_dir / f"{key}.parquet", index=False)
    figure = f"{key}.png"
    plots.plot_map(table, x="xdot_des", y="kg", metric="speed_error_mps", facet="max_lambda",
                   hue="controller", out=out_dir / figure,
                   title=f"x-MP-II over terrains and set points ({DURATION_S:g} s per point; "
                         "cells average over h_des)",
                   label="speed error (m/s, mean over the last 5 gaits, ok points)")
    summary = {name: {**_counts(mine), "fell_fraction_by_xdot_des": _fractions(mine, "xdot_des"),
                      "envelope": _envelope_counts(mine)}
               for name, mine in ((n, table[table["controller"] == n]) for n in controllers)}
    summary["effort_to_optimum"] = _effort_to_optimum(table, out_dir)
    summary["grid"] = {k: list(v) for k, v in grid.items()}
    summary["duration_s"] = DURATION_S
    summary["wall_s"] = round(outcome.run_s, 1)
    cases = {name: _case(*values) for name, values in CASES.items()}
    summary["fall_cases"] = cases
    robust = table[table["controller"] == "xmp2_robust"]
    summary["xmp2_robust"]["envelope"]["misses_inside"] = _misses(robust)
    summary["xmp2_robust"]["falls"] = robust_falls(robust, out_dir, DURATION_S)
    if key == "map_xmp2":
        summary["leg_swing_strides"] = [_stride_beside_gait(*v) for v in LEG_SWING_STRIDES]
        summary["height_miss_strides"] = [_stride_beside_gait(*v) for v in HEIGHT_MISS_STRIDES]
        summary["rest_starts"] = _rest_starts()
    rows = _rows(table, grid, summary, cases, controllers)
    if key == "map_xmp2":
        rows.append(ReportRow(
            claim="(not in the paper) what a map costs: one closed-loop run per point",
            ours=f"{len(table) - len(table[table['controller'] == TRACKING])} runs of "
                 f"{DURATION_S:g} s in {summary['wall_s']:g} s of wall time (summary wall_s; "
                 "the tracking rows' sweep apart)",
            comment="On the default integrator (IDAS). `--integrator cvodes` takes about "
                    "two thirds of IDAS's steps (the simulation guide, \"Choosing the "
                    "integrator\"); a point on the edge of falling may end otherwise with "
                    "it."))
    return FigureResult(key=key, summary=summary, rows=rows, figures=[figure])


def _effort_to_optimum(table, out_dir: Path) -> dict:
    """Per controller, the median of its effort per stride ∫τ² dt (the mean of the last
    TAIL_GAITS gaits) over the envelope's least effort at the point, where both hold: the
    envelope solved a stride at that very speed and the controller met the acceptance; with
    the number of such points. Empty without the envelope's table."""
    path = out_dir / ENVELOPE_TABLE
    if not path.is_file():
        return {}
    optimum = {}
    for node in Envelope.load(path).points:
        for record in node["speeds"]:
            if "effort" in record:
                optimum[(round(float(node["k_g"]), 3), float(node["max_lambda"]),
                         float(node["h_des"]), round(float(record["xdot_mps"]), 6))] = \
                    float(record["effort"])
    out = {}
    for name, mine in table.groupby("controller"):
        ratios = []
        for r in mine[mine["accepted"].fillna(False).astype(bool)].itertuples():
            key = (round(float(r.kg), 3), float(r.max_lambda), float(r.h_des),
                   round(float(r.xdot_des), 6))
            if key in optimum:
                ratios.append(r.effort_per_stride_N2m2s / optimum[key])
        out[name] = {"points": len(ratios),
                     "median_ratio": float(np.median(ratios)) if ratios else None}
    return out


def _with_tracking(table):
    """`table` with the rows of TRACKING at its points where the envelope has a stride (one
    sweep of listed points; verdict 'stride' by construction)."""
    import pandas as pd  # the sweep's tables are pandas already

    inside = table[table["envelope_verdict"].eq("stride")
                   & table["controller"].eq(GAIT_CONTROLLERS[0])]
    points = [{"kg": float(r.kg), "max_lambda": float(r.max_lambda), "h_des": float(r.h_des),
               "xdot_des": float(r.xdot_des)} for r in inside.itertuples()]
    spec = {"study": {"name": f"map_xmp2 {TRACKING}", "kind": "simulate",
                      "duration": DURATION_S, "controller": TRACKING}, "points": points}
    with tempfile.TemporaryDirectory(prefix=f"map_xmp2-{TRACKING}-") as folder:
        tracking = run_sweep(spec, folder, progress=False,
                             log=lambda line: print(line, flush=True)).table.copy()
    tracking["envelope_verdict"] = "stride"
    return pd.concat([table, tracking], ignore_index=True)


def _rest_starts() -> dict:
    """REST_STARTS on the sweep engine: points, fell, accepted, and the fallen points'
    (terrain, max λ, h_des)."""
    study = {"study": {"name": "rest_starts", "kind": "simulate", "duration": DURATION_S},
             "grid": {"controller": ["xmp2_robust"], **REST_STARTS}}
    with tempfile.TemporaryDirectory(prefix="rest_starts-") as folder:
        table = run_sweep(study, folder, progress=False,
                          log=lambda line: print(line, flush=True)).table
    fell = table[table["status"] == "fell"]
    return {"points": len(table), "fell": len(fell),
            "accepted": int(table["accepted"].fillna(False).astype(bool).sum()),
            "fell_points": [[t, float(lam), float(h)] for t, lam, h
                            in zip(fell["terrain"], fell["max_lambda"], fell["h_des"],
                                   strict=True)]}


def envelope_verdicts(table, out_dir: Path) -> list:
    """Per row, what the OCP feasibility envelope says of its set point.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep rows (kg, max_lambda, h_des, xdot_des, mu_s, mu_c, c_a, n).
    out_dir : Path
        The folder with the envelope's table (`make reproduce FIGS=envelope` writes it).

    Returns
    -------
    list of str or None
        'stride', 'none_found' or 'infeasible' (Envelope.verdict, ẋ_des as the mean
        speed); None off the envelope's grid, or for every row without an envelope table
        (then it is said once).
    """
    path = out_dir / ENVELOPE_TABLE
    if not path.is_file():
        print(f"no {path}: the map's points are not judged by the envelope "
              "(run make reproduce FIGS=envelope first)", flush=True)
        return [None] * len(table)
    return plots.envelope_verdicts(table, Envelope.load(path))


def _envelope_counts(part) -> dict:
    """Per envelope verdict (VERDICTS, and 'unjudged' off its grid): points, fell,
    accepted, accepted_fraction."""
    out = {}
    verdict = part["envelope_verdict"]
    masks = [(v, verdict.eq(v)) for v in VERDICTS] + [("unjudged", verdict.isna())]
    for name, mask in masks:
        mine = part[mask]
        accepted = int(mine["accepted"].fillna(False).astype(bool).sum())
        out[name] = {"points": len(mine), "fell": int((mine["status"] == "fell").sum()),
                     "accepted": accepted,
                     "accepted_fraction": round(accepted / len(mine), 4) if len(mine) else None}
    return out


def _counts(part) -> dict:
    """points, ok, fell, stopped, error, accepted (the acceptance: settled within 8 gaits);
    unreachable_gaits, the tails' gaits flagged `unreachable` (summed over the points), and
    unreachable_points, the points with any (0 for a controller without the flag)."""
    counts = {"points": len(part)}
    counts.update({s: int((part["status"] == s).sum()) for s in STATUSES})
    counts["accepted"] = int(part["accepted"].fillna(False).astype(bool).sum())
    flagged = part["unreachable_gaits"].fillna(0)
    counts["unreachable_gaits"] = int(flagged.sum())
    counts["unreachable_points"] = int((flagged > 0).sum())
    return counts


def _fractions(table, column: str) -> dict:
    fell = (table["status"] == "fell").groupby(table[column]).mean()
    return {f"{v:g}": round(float(f), 3) for v, f in fell.items()}


def _case(kg: float, max_lambda: float, h_des: float, xdot_des: float) -> dict:
    """x-MP-II (full energies) at one point: its first programs and where it fell. At
    ẋ_des = 0 without its low-speed guards (Table 2 as printed), to show the cause."""
    run = closed_loop("xmp2_full", make_terrain(None, kg=kg, max_lambda=max_lambda),
                      h_des=h_des, xdot_des=xdot_des, duration=DURATION_S,
                      low_speed_guards=xdot_des != 0.0)
    steps = run.controller.steps[:8]
    sweeps = _stance_sweeps(run.result, [s.t_lo for s in steps])
    apexes = [g for g in run.result.gaits[1:9] if math.isfinite(g.apex_speed)]
    return {"kg": kg, "max_lambda": max_lambda, "h_des": h_des, "xdot_des": xdot_des,
            "fell_at_s": run.fell_at,
            "gamma_td_deg": [round(math.degrees(s.gamma_td), 2) for s in steps],
            # (50): τ = E_m,s / (γ_lo − γ_td) of the stance just measured
            "stance_sweep_deg": [round(math.degrees(w), 3) for w in sweeps],
            "E_m_s_J": [round(s.E_m_s, 3) for s in steps],
            "stance_time_s": [round(s.stance_time, 4) for s in steps],
            "E_gdis_J": [round(s.E_gdis, 3) for s in steps],
            "tau_max_work_J": [round(TABLE4_ROBOT.tau_max * abs(w), 3) for w in sweeps],
            "tau_unsaturated_Nm": [float(f"{s.tau_unsaturated:.4g}") for s in steps],
            "tau_s_Nm": [round(s.tau_s, 3) for s in steps],
            "y_apex_est_m": [round(s.y_apex_est, 4) for s in steps],
            "apex_height_m": [round(g.apex_height, 4) for g in apexes],
            "apex_speed_mps": [round(g.apex_speed, 3) for g in apexes]}


def _misses(part) -> dict:
    """The points inside the envelope where the acceptance is not met, by cause: fell; the
    tail's mean apex error (m) beyond APEX_TOLERANCE_M, its mean speed error beyond
    SPEED_TOLERANCE_MPS (the mean forward speed's) at ẋ_des up to 0.3 m/s and above it, or
    both; or neither (the mean
    errors are within tolerance but some later gait is not, or the gait settled only after
    SETTLE_GAITS gaits). Across the causes, flagged_unreachable: the points where the
    controller flagged a gait of the tail `unreachable` (its stance torque at τ_max gait
    after gait, the targets shaped below the set point)."""
    mine = part[part["envelope_verdict"].eq("stride")
                & ~part["accepted"].fillna(False).astype(bool)]
    ok = mine[mine["status"] == "ok"]
    flagged = ok["unreachable_gaits"].fillna(0) > 0
    height = ok["apex_error_m"] >= APEX_TOLERANCE_M
    speed = ok["speed_error_mps"] >= SPEED_TOLERANCE_MPS
    slow = ok["xdot_des"] <= 0.3
    return {"points": len(mine), "fell": int((mine["status"] == "fell").sum()),
            "speed_low_xdot": int((speed & ~height & slow).sum()),
            "speed_high_xdot": int((speed & ~height & ~slow).sum()),
            "height": int((height & ~speed).sum()), "height_and_speed": int((height & speed).sum()),
            "late_or_not_every_gait": int((~height & ~speed).sum()),
            "flagged_unreachable": int(flagged.sum()),
            "flagged_unreachable_height": int((flagged & height).sum()),
            "other": int(len(mine) - len(ok) - (mine["status"] == "fell").sum())}


def _stride_beside_gait(kg: float, max_lambda: float, h_des: float, xdot_des: float) -> dict:
    """The effort-optimal stride at one point against xmp2_robust's held gait there
    (monopod.comparison.compare, whose table gives both efforts): body apex
    speed and mean forward speed (m/s: stride length over period), leg rate at the apex
    (rad/s, positive swinging the foot forward), and at the touchdown, right before it: the
    foot's forward speed (m/s) and the leg rate (rad/s). The optimum's largest |τ| in stance
    (Nm); the controller's constant stance torque τ_s of (50), the largest of its last
    TAIL_GAITS programs, and the mean unsaturated |τ_s| of those programs (Nm; the slip
    compensation's torque after touchdown is not τ_s). The controller's other numbers are
    means over its last TAIL_GAITS gaits."""
    terrain = make_terrain(None, kg=kg, max_lambda=max_lambda)
    out = {"kg": kg, "max_lambda": max_lambda, "h_des": h_des, "xdot_des": xdot_des}
    beside = compare(TABLE4_ROBOT, terrain, h_des, xdot_des, controllers=("xmp2_robust",),
                     duration=DURATION_S)
    s = beside.solution
    if s is None:
        out["ocp"] = {"error": str(beside.failure)[:200]}
    else:
        before = int(np.flatnonzero(s.phase == s.phases.index("flight_down"))[-1])
        stance = np.isin(s.phase, [s.phases.index(p) for p in ("compression", "restitution")])
        out["ocp"] = {"apex_speed_mps": round(s.apex_speed, 3),
                      "mean_speed_mps": round(s.mean_speed, 3),
                      "leg_rate_at_apex_radps": round(float(s.qdot[0, 1]), 2),
                      "stride_length_m": round(s.stride_length, 4),
                      "foot_speed_at_touchdown_mps": round(float(s.qdot[before, 2]), 3),
                      "leg_rate_at_touchdown_radps": round(float(s.qdot[before, 1]), 2),
                      "max_stance_torque_Nm": round(float(np.max(np.abs(s.tau[stance]))), 2)}
    run = beside.runs["xmp2_robust"]
    r = run.result
    apexes = [g for g in r.gaits if math.isfinite(g.apex_height)][-(TAIL_GAITS + 1):]
    t = np.array([g.t_apex for g in apexes])
    x = np.interp(t, r.t, r.body_pos[:, 0])
    touchdowns = [e for e in r.events_of("touchdown") if e.t > t[0]]
    log = run.controller.gait_log[-TAIL_GAITS:]
    out["xmp2_robust"] = {
        "fell": run.fell,
        "apex_speed_mps": round(float(np.mean([g.apex_speed for g in apexes[1:]])), 3),
        "mean_speed_mps": round(float((x[-1] - x[0]) / (t[-1] - t[0])), 3),
        "leg_rate_at_apex_radps": round(float(np.mean(np.interp(t[1:], r.t, r.qdot[:, 1]))), 2),
        "apex_height_m": round(float(np.mean([g.apex_height for g in apexes[1:]])), 4),
        "foot_speed_at_touchdown_mps": round(float(np.mean([e.qdot[2] for e in touchdowns])), 3),
        "leg_rate_at_touchdown_radps": round(float(np.mean([e.qdot[1] for e in touchdowns])), 2)
        + 0.0,   # no "-0.0"
        "stance_torque_Nm": round(max(abs(k.tau_s) for k in log), 2),
        "unsaturated_stance_torque_Nm": round(float(np.mean([abs(k.tau_unsaturated)
                                                             for k in log])), 2),
        "unreachable": bool(log[-1].unreachable)}
    return out


def _stance_sweeps(result, liftoffs: list[float]) -> list[float]:
    """γ_lo − γ_td (rad) of the stance ending at each liftoff time (s), from the events."""
    touchdowns = [(e.t, float(e.q[1])) for e in result.events_of("touchdown")]
    ends = {round(e.t, 9): float(e.q[1]) for e in result.events_of("liftoff")}
    sweeps = []
    for t_lo in liftoffs:
        gamma_lo = ends.get(round(t_lo, 9), math.nan)
        before = [g for t, g in touchdowns if t < t_lo]
        sweeps.append(gamma_lo - before[-1] if before else math.nan)
    return sweeps


def _regions(part) -> str:
    """Where one controller fell: stiffer ground without permanent deformation (all speeds,
    ẋ_des ≥ 0.4 m/s), soft deforming ground, ẋ_des = 0."""
    fell = part["status"] == "fell"
    stiff = (part["kg"] > SOFT_KG) & (part["max_lambda"] == 1.0)
    return (f"fell at {_pct(fell[stiff])} of the points on stiffer ground (k_g > {SOFT_KG:g}) "
            f"without permanent deformation, {_pct(fell[stiff & (part['xdot_des'] >= 0.4)])} of "
            f"those with ẋ_des ≥ 0.4 m/s; "
            f"{_pct(fell[(part['kg'] <= SOFT_KG) & (part['max_lambda'] >= 2.0)])} on soft "
            f"ground (k_g ≤ {SOFT_KG:g}) with max λ ≥ 2; "
            f"{_pct(fell[part['xdot_des'] == 0.0])} at ẋ_des = 0")


def _rows(table, grid: dict, summary: dict, cases: dict,
          controllers: tuple[str, ...] = GAIT_CONTROLLERS) -> list[ReportRow]:
    span = ", ".join(f"{k} {min(v):g}" + (f"-{max(v):g}" if max(v) > min(v) else "")
                     for k, v in grid.items())
    ours = "; ".join(f"{name}: {c['points']} points, ok {c['ok']} (accepted {c['accepted']}), "
                     f"fell {c['fell']}, stopped {c['stopped']}, error {c['error']}, "
                     f"unreachable gaits {c['unreachable_gaits']}"
                     for name, c in ((n, summary[n]) for n in controllers))
    paper = table[table["controller"].isin(PAPER_CONTROLLERS)]
    rows = [ReportRow(
        claim="x-MP-II adapts to unknown compliant terrains (Sections 4-5; shown at Table 3's "
        "grounds and Fig. 12's set points only)",
        ours=ours + f" ({span}; {DURATION_S:g} s each)",
        comment=f"{' and '.join(PAPER_CONTROLLERS)} together: {_regions(paper)}. "
        + _same_falls(table))]
    s = cases["standing"]
    rows.append(ReportRow(
        claim="(50): τ_s = E_m,s / (γ_lo − γ_td), the torque that delivers E_m,s over the stance "
        "sweep",
        ours=f"ẋ_des = 0 (k_g {s['kg']:g}, h_des {s['h_des']} m): (42) gives γ_td = "
        f"{s['gamma_td_deg'][0]} deg, the measured sweep is "
        f"{s['stance_sweep_deg'][0]:.2g} deg, "
        f"so (50) asks τ = {s['tau_unsaturated_Nm'][0]:.3g} Nm for E_m,s = {s['E_m_s_J'][0]} J; "
        f"saturated at −τ_max the stance pushes the body forward, the next (42) asks "
        f"γ_td = {s['gamma_td_deg'][1]} deg and the leg passes 60° (fell at "
        f"{fall_time(s['fell_at_s'])})",
        comment="Table 2 as printed cannot hop in place: the sweep in (50) goes to 0 as ẋ_des → 0, "
        "and any energy to add then asks for an unbounded torque (this case runs without the "
        "guards). xmp2 and xmp2_full therefore guard it below 0.1 m/s "
        "(XMP2Controller.low_speed_guards, controllers/low_speed.py): Raibert's foot "
        "placement (6)-(9) and a constant stance torque within τ_max set gait by gait from "
        "the apex energy; a constant torque works only over a sweep, so they hop at about "
        "0.075 m/s instead of in place, and do not fall"))
    slow = [cases[f"slow_{h:g}"] for h in SLOW_HEIGHTS]
    rows.append(ReportRow(
        claim="(42), (50) at low speed: x-MP-II tracks any ẋ_des",
        ours=f"ẋ_des = {SLOW_XDOT} m/s on k_g {SLOW_KG:g}, first program, h_des "
        + ", ".join(f"{c['h_des']:g}" for c in slow) + " m: (42) asks γ_td = "
        + ", ".join(f"{c['gamma_td_deg'][0]:.1f}" for c in slow) + " deg; stance "
        + ", ".join(f"{1e3 * c['stance_time_s'][0]:.1f}" for c in slow) + " ms, sweep "
        + ", ".join(f"{abs(c['stance_sweep_deg'][0]):.1f}" for c in slow) + " deg; E_m,s = "
        + ", ".join(f"{c['E_m_s_J'][0]:.2f}" for c in slow) + " J; (50) asks τ = "
        + ", ".join(f"{c['tau_unsaturated_Nm'][0]:.3g}" for c in slow) + " Nm (τ_max "
        + f"{TABLE4_ROBOT.tau_max:g} Nm); falls: "
        + ", ".join(fall_time(c["fell_at_s"]) for c in slow)
        + f". Over the whole map at ẋ_des = {SLOW_XDOT} m/s, {' and '.join(PAPER_CONTROLLERS)} "
        "fell by h_des: "
        + _by(paper[paper["xdot_des"] == SLOW_XDOT], "h_des"),
        comment="the greater the height, the more energy each stance must put back (E_m,s) and the "
        "shorter the stance, so the sweep is smaller: at low speed (50) asks "
        + ", ".join(f"{abs(c['tau_unsaturated_Nm'][0]) / TABLE4_ROBOT.tau_max:.1f}"
                    for c in slow)
        + " times τ_max; saturated gait after gait, the speed falls to 0 or reverses, (42) "
        "asks ever larger angles and the robot falls"))
    d = cases["deforming"]
    rows.append(ReportRow(
        claim="x-MP-II on permanently deforming ground (Fig. 12)",
        ours=f"k_g {d['kg']:g}, max λ {d['max_lambda']:g}, ẋ_des {d['xdot_des']} m/s: (50) asks "
        f"{', '.join(f'{v:.3g}' for v in d['tau_unsaturated_Nm'][:6])} Nm gait after gait "
        f"(E_m,s {', '.join(f'{v:.2f}' for v in d['E_m_s_J'][:6])} J), the torque stays at "
        f"−τ_max and the apex speed decays "
        f"{', '.join(f'{v:.2f}' for v in d['apex_speed_mps'][:6])} m/s until it falls at "
        f"{fall_time(d['fell_at_s'])}; the ground's loss (32) per stance "
        f"{', '.join(f'{v:.2f}' for v in d['E_gdis_J'][:6])} J, while τ_max over the sweep "
        f"delivers at most {', '.join(f'{v:.2f}' for v in d['tau_max_work_J'][:6])} J",
        comment="from the first stance (47) asks for more than τ_max (Table 4) can deliver over "
        "the stance sweep; every saturated stance leaves the speed lower, the next sweep shorter "
        "and the deliverable work smaller: a run-down to the fall, set by the torque limit, "
        "not by a flaw in the balance"))
    k = cases["sinking"]
    rows.append(ReportRow(
        claim="(42) needs y_apex,est > L (Appendix B)",
        ours=f"k_g {k['kg']:g}, h_des {k['h_des']} m, ẋ_des {k['xdot_des']} m/s: the apex "
        f"estimates {', '.join(f'{v:.4f}' for v in k['y_apex_est_m'][:3])} m are below L = 0.3 m, "
        f"so (42) has no root and the former γ_td = {k['gamma_td_deg'][0]} deg is kept; fell at "
        f"{fall_time(k['fell_at_s'])}",
        comment="on the softest ground the foot sinks and the first apex stays below the leg "
        "length: at h_des = 0.31 m there is no margin for (42)"))
    fell = _fell_points(table)
    paper_fell = set.union(*(fell[n] for n in PAPER_CONTROLLERS))
    for name in controllers:
        if name in PAPER_CONTROLLERS:
            continue
        mine = table[table["controller"] == name]
        c = summary[name]
        rows.append(ReportRow(
            claim=f"{name} on the same map (not in the paper)",
            ours=f"{c['points']} points: ok {c['ok']} (accepted {c['accepted']}), fell "
            f"{c['fell']}, stopped {c['stopped']}, error {c['error']}; {_regions(mine)}",
            comment=f"of the {len(paper_fell)} points where x-MP-II as printed falls, {name} falls "
            f"at {len(fell[name] & paper_fell)}; it falls at {len(fell[name] - paper_fell)} "
            "where neither of the paper's variants does"))
    rows += [_envelope_row(name, summary[name]["envelope"]) for name in controllers]
    if "leg_swing_strides" in summary:
        rows.append(_misses_row(summary["xmp2_robust"]["envelope"]["misses_inside"],
                                summary["leg_swing_strides"]))
        rows.append(_height_miss_row(summary["height_miss_strides"]))
    if "rest_starts" in summary:
        r = summary["rest_starts"]
        rows.append(ReportRow(
            claim="(xmp2_robust, not in the paper) from an apex at rest at ẋ_des = 0 on Table "
            "3's grounds with max λ 1-3 it never falls",
            ours=f"{r['points']} starts (h_des {', '.join(f'{h:g}' for h in REST_STARTS['h_des'])}"
            f" m): fell {r['fell']}"
            + (": " + ", ".join(f"{t} max λ {lam:g} {h:g} m" for t, lam, h in r["fell_points"])
               if r["fell"] else ""),
            comment="met" if not r["fell"] else "NOT met"))
    if "falls" in summary.get("xmp2_robust", {}):
        rows.append(falls_row(summary["xmp2_robust"]["falls"]))
    return rows


def _stride_points(strides: list[dict], describe) -> str:
    """The _stride_beside_gait entries as text: where each is, then describe(optimum's
    numbers, controller's numbers), or the optimum's failure."""
    parts = []
    for c in strides:
        where = (f"k_g {c['kg']:g}, max λ {c['max_lambda']:g}, {c['h_des']} m, ẋ_des "
                 f"{c['xdot_des']} m/s")
        o, m = c["ocp"], c["xmp2_robust"]
        parts.append(f"{where}: no optimum ({o['error']})" if "error" in o
                     else f"{where}: {describe(o, m)}")
    return "; ".join(parts)


def _misses_row(misses: dict, strides: list[dict]) -> ReportRow:
    """Why xmp2_robust misses inside the envelope: the causes; and where the leg swings
    through the apex, its gait and the envelope's stride by both speeds."""
    def describe(o, m):
        return (f"the optimum's mean speed {o['mean_speed_mps']} m/s, apex speed "
                f"{o['apex_speed_mps']} m/s, with the leg "
                f"swinging at {o['leg_rate_at_apex_radps']:+} rad/s through the apex; "
                f"xmp2_robust's apex speed {m['apex_speed_mps']}, mean speed "
                f"{m['mean_speed_mps']} m/s, leg {m['leg_rate_at_apex_radps']:+} rad/s, apex "
                f"{m['apex_height_m']} m")
    return ReportRow(
        claim="(xmp2_robust) where it misses inside the envelope; and where the leg swings "
        "through the apex, its gait and the envelope's stride",
        ours=f"{misses['points']} misses: fell {misses['fell']}; mean-speed error ≥ "
        f"{SPEED_TOLERANCE_MPS} m/s at ẋ_des ≤ 0.3 m/s {misses['speed_low_xdot']}, above it "
        f"{misses['speed_high_xdot']}; apex error ≥ {1e3 * APEX_TOLERANCE_M:g} mm "
        f"{misses['height']}; both {misses['height_and_speed']}; mean errors within "
        f"tolerance but settled late or not at every gait {misses['late_or_not_every_gait']}. "
        f"Flagged unreachable by the controller in its last {TAIL_GAITS} gaits (stance "
        f"torque at τ_max, targets shaped below the set point): {misses['flagged_unreachable']}"
        f", {misses['flagged_unreachable_height']} of them apex misses. "
        + _stride_points(strides, describe),
        comment="the envelope and the acceptance judge the stride's mean forward speed: where "
        "the leg still swings through the apex (a short flight, 1 cm above the leg length) "
        "the body's apex speed is not the mean speed, and the controller aims at the apex "
        "speed that gives the mean speed (measured by its footholds)")


def _height_miss_row(strides: list[dict]) -> ReportRow:
    """Where xmp2_robust's apex falls short inside the envelope: the optimum's touchdown
    against the controller's."""
    def describe(o, m):
        return (f"the optimum touches down with the foot at "
                f"{o['foot_speed_at_touchdown_mps']} m/s forward, the leg retracting at "
                f"{o['leg_rate_at_touchdown_radps']:+} rad/s, its stance |τ| at most "
                f"{o['max_stance_torque_Nm']} Nm; xmp2_robust's foot at "
                f"{m['foot_speed_at_touchdown_mps']} m/s, leg "
                f"{m['leg_rate_at_touchdown_radps']:+} rad/s, its constant stance torque τ_s "
                f"{m['stance_torque_Nm']} Nm (unsaturated {m['unsaturated_stance_torque_Nm']}"
                f" Nm), apex {m['apex_height_m']} m, flagged unreachable {m['unreachable']}")
    return ReportRow(
        claim="(xmp2_robust) where it holds the speed but the apex falls short inside the "
        "envelope: the envelope's touchdown",
        ours=_stride_points(strides, describe),
        comment="a constant |τ| = τ_max is the most work the hip can do over a given stance sweep, "
        "and the controller's leg is at rest against the body when it lands, so the foot strikes "
        "the ground at the body's forward speed, and the ground and the friction take the "
        "foot's energy. The optimal strides swing the leg back just before the touchdown (swing-"
        "leg retraction): the foot lands nearly at rest, and the same apex needs less torque. "
        "A controller of x-MP-II's structure (a fixed touchdown angle held by the flight PD, "
        "one constant stance torque) cannot do that: these set points need a leg-swing "
        "program, with the stance prediction (41) re-derived for a leg moving at touchdown")


def _envelope_row(name: str, counts: dict) -> ReportRow:
    """Where one controller is accepted, misses or falls, by the envelope's verdict at the
    point (VERDICTS; unjudged: off the envelope's grid)."""
    def part(verdict: str) -> str:
        c = counts[verdict]
        share = ("" if c["accepted_fraction"] is None
                 else f" ({100.0 * c['accepted_fraction']:.1f} %)")
        return (f"{verdict} {c['points']} points: accepted {c['accepted']}{share}, missed "
                f"{c['points'] - c['accepted'] - c['fell']}, fell {c['fell']}")
    present = [v for v in (*VERDICTS, "unjudged") if counts[v]["points"]]
    return ReportRow(
        claim=f"({name}) judged by the OCP feasibility envelope (slip allowed, mean speed)",
        ours="; ".join(part(v) for v in present) or "no point judged",
        comment="stride: the envelope solved a periodic stride with |τ| ≤ τ_max at the point "
        "(reproduce/envelope.py, on the map's own k_g, max λ, h_des and speeds); none_found: "
        "its search found none (not proven absent); infeasible: IPOPT reported local "
        "infeasibility there from more than one start")


def _by(part, column: str) -> str:
    fell = (part["status"] == "fell").groupby(part[column])
    return ", ".join(f"{v:g}: {_pct(f)}" for v, f in fell) if len(part) else "-"


def _same_falls(table) -> str:
    """How often the paper's two energy models fall at the same points."""
    fell = _fell_points(table)
    both = set.intersection(*(fell[n] for n in PAPER_CONTROLLERS))
    either = set.union(*(fell[n] for n in PAPER_CONTROLLERS))
    return (f"{' and '.join(PAPER_CONTROLLERS)} fall together at {len(both)} of the "
            f"{len(either)} points where either falls: the falls do not come from the energy "
            "model of the stance torque")


def _fell_points(table) -> dict[str, set]:
    """Per controller, the (k_g, max λ, h_des, ẋ_des) where it fell."""
    inputs = ["kg", "max_lambda", "h_des", "xdot_des"]
    return {name: set(map(tuple, table[(table["controller"] == name)
                                       & (table["status"] == "fell")][inputs].to_numpy()))
            for name in table["controller"].unique()}


def _pct(mask) -> str:
    mask = np.asarray(mask, bool)
    return f"{100.0 * mask.mean():.0f} % ({int(mask.sum())}/{mask.size})" if mask.size else "-"
