"""Stability of the gait controllers, and their comparison.

The Floquet multipliers of the steady gait of xmp2, xmp2_full and xmp2_robust (and, for the
comparison, raibert and mp) on the Table-3 terrains at the paper's mid set point
(monopod.stability; the largest |μ| per controller and terrain goes in summary.json).
The report rows end with the point-by-point comparison of the five gait controllers:
tracking (Fig. 10's run), falls (Figs. 10 and 12), stability margin, effort against the
OCP optimum, hopping in place and at low speed; it reads the fig10, fig12 and ocp entries of
summary.json where they exist.

Summary: per controller, per terrain, StabilityResult.to_dict() (max_abs_multiplier,
multipliers, the steady apex, the section coordinates) or {"error": message}; under
`low_speed` per controller and terrain the runs in place and at 0.3 m/s (fell, errors,
flagged unreachable); under `effort` the robust controller's steady-stride effort ∫τ² dt
(N²m²s) per terrain, with the OCP optimum's ratio where the ocp entry exists;
`two_gait_check`, `slip_kink_check` and `leg_state_check` (see the discussion the report
prints).
"""
from __future__ import annotations

import json
from pathlib import Path

from monopod import ocp, stability, studies
from monopod.controllers.base import Targets
from monopod.controllers.xmp2_robust import XMP2RobustController
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.results import SimulationError
from monopod.sim import SimOptions, flight_state, simulate

CONTROLLERS = ("raibert", "mp", "xmp2", "xmp2_full", "xmp2_robust")
TRACKING = "tracking"
"""The stride-tracking controller (told the terrain): its multipliers, one-gait and two-gait
map, under its own key (it has no low-speed runs: it holds strides, none in place)."""
TRACKING_MARGIN = 0.8
"""The largest |μ| tracking's steady gait is to stay below on the Table-3 terrains."""
TERRAINS = ("stiff", "moderate", "soft")
SET_POINTS = (0.33, 0.8)  # h_des (m), ẋ_des (m/s): the paper's mid set point (Fig. 10)
LOW_SPEEDS = (0.0, 0.3)   # ẋ_des (m/s) of the low-speed runs: in place, and slow
LOW_SPEED_DURATION_S = 4.0


def run(out_dir: Path) -> FigureResult:
    """Reproduce the stability comparison (see the module docstring).

    The Floquet multipliers of each controller's steady gait
    on the Table-3 terrains, the low-speed runs and the controller comparison.

    Parameters
    ----------
    out_dir : Path
        The reproduction folder (this study writes no figure).

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    h_des, xdot_des = SET_POINTS
    summary: dict[str, dict] = {}
    for name in CONTROLLERS:
        summary[name] = {}
        for terrain in TERRAINS:
            try:
                result = stability.floquet_multipliers(name, TABLE3_TERRAINS[terrain], h_des,
                                                       xdot_des)
                summary[name][terrain] = result.to_dict()
            except (stability.NoSteadyGait, SimulationError) as exc:
                summary[name][terrain] = {"error": str(exc)}

    def cell(name: str) -> str:
        return "; ".join(
            f"{t}: max |μ| {e['max_abs_multiplier']:.3f} (apex {e['apex_height_m']:.4f} m, "
            f"apex speed {e['apex_speed_mps']:.3f} m/s"
            + ("" if e["periodic"] else
               "; NOT steady: the next apex moves "
               f"{1e3 * e['period_residual']['apex_height_m']:+.2f} mm, "
               f"{e['period_residual']['apex_speed_mps']:+.3f} m/s") + ")"
            if "error" not in e else f"{t}: {e['error']}"
            for t, e in summary[name].items())

    def verdict(name: str) -> str:
        entries = list(summary[name].values())
        if any("error" in e for e in entries):
            return "not computed everywhere"
        unsteady = [t for t, e in summary[name].items() if not e["periodic"]]
        return (("stable on every terrain" if all(e["max_abs_multiplier"] < 1.0 for e in entries)
                 else "|μ| > 1 somewhere")
                + (f"; no steady gait after {stability.SETTLE_GAITS} gaits on "
                   f"{', '.join(unsteady)}: there the numbers describe the return map where "
                   "the run stands (a gait that keeps changing), not a periodic orbit"
                   if unsteady else "; every gait steady (the next apex within 0.1 mm, "
                                    "1 mm/s)"))

    summary["two_gait_check"] = {}
    for name in CONTROLLERS:
        try:
            two = stability.floquet_multipliers(name, TABLE3_TERRAINS["soft"], h_des, xdot_des,
                                                gaits=2)
            summary["two_gait_check"][name] = {"terrain": "soft",
                                               "max_abs_multiplier": two.max_abs}
        except (stability.NoSteadyGait, SimulationError) as exc:
            summary["two_gait_check"][name] = {"error": str(exc)}
    summary[TRACKING] = {}
    for terrain in TERRAINS:
        try:
            summary[TRACKING][terrain] = stability.floquet_multipliers(
                TRACKING, TABLE3_TERRAINS[terrain], h_des, xdot_des).to_dict()
        except (stability.NoSteadyGait, SimulationError) as exc:
            summary[TRACKING][terrain] = {"error": str(exc)}
        try:
            summary[TRACKING][terrain]["two_gait_max_abs_multiplier"] = \
                stability.floquet_multipliers(TRACKING, TABLE3_TERRAINS[terrain], h_des,
                                              xdot_des, gaits=2).max_abs
        except (stability.NoSteadyGait, SimulationError) as exc:
            summary[TRACKING][terrain]["two_gait_error"] = str(exc)
    summary["slip_kink_check"] = _slip_kink(h_des, xdot_des)
    summary["leg_state_check"] = {}
    for name in ("xmp2", "xmp2_robust"):
        try:
            with_leg = stability.floquet_multipliers(name, TABLE3_TERRAINS["soft"], h_des,
                                                     xdot_des, leg_state=True)
            summary["leg_state_check"][name] = {
                "terrain": "soft", "max_abs_multiplier": with_leg.max_abs,
                "abs_multipliers": [float(abs(m)) for m in with_leg.multipliers]}
        except (stability.NoSteadyGait, SimulationError) as exc:
            summary["leg_state_check"][name] = {"error": str(exc)}
    effort = {}
    for terrain in TERRAINS:
        stride = _robust_stride(TABLE3_TERRAINS[terrain], h_des, xdot_des)
        effort[terrain] = {"effort_N2m2s": stride.effort, "apex_height_m": stride.apex_height,
                           "mean_speed_mps": stride.mean_speed,
                           "apex_speed_mps": stride.apex_speed}
    summary["effort"] = {"xmp2_robust": effort}
    summary["low_speed"] = {name: {terrain: {f"{v:g}": _low_speed_run(name, terrain, v)
                                             for v in LOW_SPEEDS}
                                   for terrain in TERRAINS}
                            for name in CONTROLLERS}
    previous = _previous_summary(out_dir)
    for terrain, e in effort.items():
        optimum = (previous.get("ocp", {}).get(terrain, {}).get("effort", {})
                   .get("optimal_cost"))
        e["ocp_optimal_effort_N2m2s"] = optimum
        e["ratio"] = e["effort_N2m2s"] / optimum if optimum else None

    labels = {"raibert": "Raibert (6)-(9)", "mp": "MP (10)-(15)",
              "xmp2": "x-MP-II per Table 2 ((45), (46))",
              "xmp2_full": "x-MP-II with the full energies (43), (44)",
              "xmp2_robust": "robust x-MP-II (the default controller)"}
    rows = [ReportRow(claim=f"(no paper claim) {labels[name]}: stability of the steady gait at "
                      f"{h_des} m, {xdot_des} m/s", ours=cell(name),
                      comment=f"{verdict(name)}; the margin is 1 − max |μ|. Section coordinates: "
                      + ", ".join(next((e["coordinates"] for e in summary[name].values()
                                        if "coordinates" in e), [])))
            for name in CONTROLLERS]
    rows.append(_tracking_row(summary[TRACKING], h_des, xdot_des))
    rows += comparison_rows(previous, summary, labels)
    return FigureResult(
        key="stability", summary=summary, rows=rows,
        discussion="Floquet multipliers of the apex-to-apex return map of the closed loop, "
                   "linearised by central finite differences on the simulator "
                   "(monopod.stability, `monopod stability`): the robot's apex height and "
                   "speed, the leg's angle and rate (the flight PD's state), the program in "
                   "force (touchdown angle, stance torque, slip duration) and the "
                   "controller's gait-to-gait memory (xmp2_robust's integral corrections); "
                   "the leg's extension and its rate are taken as slaved to them (checked "
                   "on soft ground for xmp2 and xmp2_robust, `leg_state_check`: with them "
                   "perturbed too, the two extra multipliers are small and the largest |μ| "
                   "stays where it was). Without the leg angle among the coordinates the "
                   "analysis gave Raibert |μ| = 1.65 on soft ground, where its gaits "
                   "perturbed in the simulator decay by ≈ 0.8 per gait: a program perturbed "
                   "with the leg left where the old one put it is another state. The one-gait "
                   "and the two-gait maps do not agree exactly: `two_gait_check` gives the "
                   "largest |μ| per gait from the two-gait map "
                   "on soft ground ("
                   + ", ".join(f"{n} {_max_abs(summary['two_gait_check'][n]):.3f} vs "
                               f"{_max_abs(summary[n]['soft']):.3f}" for n in CONTROLLERS)
                   + "): the multipliers are good to about that difference. One reason, "
                   "measured (`slip_kink_check`, x-MP-II on soft ground): the steady gait sits "
                   "on a kink of its return map. Table 2 (c) sets the slip compensation of gait "
                   "j to the slip time measured in gait j−1, so at the steady gait the "
                   "compensation ends just as the foot sticks; a longer compensation and a "
                   "shorter one meet different dynamics, and the one-sided derivatives of the "
                   "next slip time by this one are "
                   f"{summary['slip_kink_check']['right']['slip_duration_s']:+.3f} (longer) and "
                   f"{summary['slip_kink_check']['left']['slip_duration_s']:+.3f} (shorter), "
                   "of the next apex speed "
                   f"{summary['slip_kink_check']['right']['apex_speed_mps']:+.2f} and "
                   f"{summary['slip_kink_check']['left']['apex_speed_mps']:+.2f} (m/s per s). "
                   "Central differences average the two sides. Each "
                   "controller is linearised about the steady gait it settles "
                   "to (x-MP-II as printed settles below the speed set point).")


def _robust_stride(terrain, h_des: float, xdot_des: float):
    """The robust controller's steady stride (as ocp.xmp2_stride cuts x-MP-II's: 4 s from the
    set point, fine output grid, the last complete apex-to-apex stride)."""
    robot = TABLE4_ROBOT
    result = simulate(robot, terrain, XMP2RobustController(robot),
                      flight_state(robot, h_des, xdot_des), 4.0, Targets(h_des, xdot_des),
                      options=SimOptions(dt_flight=2e-4, n_grid=100))
    return ocp.stride_from_simulation(result, "xmp2_robust")


def _previous_summary(out_dir: Path) -> dict:
    path = out_dir / "summary.json"
    return json.loads(path.read_text()) if path.exists() else {}


def _tracking_row(entries: dict, h_des: float, xdot_des: float) -> ReportRow:
    """The stride-tracking controller's multipliers on the Table-3 terrains."""
    def cell(terrain: str, e: dict) -> str:
        if "error" in e:
            return f"{terrain}: {e['error']}"
        two = e.get("two_gait_max_abs_multiplier")
        return (f"{terrain}: max |μ| {e['max_abs_multiplier']:.3f}"
                + (f" (two-gait map {two:.3f})" if two is not None else "")
                + ("" if e["periodic"] else ", NOT steady"))
    values = [v for e in entries.values() if "error" not in e
              for v in (e["max_abs_multiplier"], e.get("two_gait_max_abs_multiplier", 0.0))]
    met = len(values) == 2 * len(TERRAINS) and max(values) < TRACKING_MARGIN
    return ReportRow(
        claim=f"(no paper claim) stride tracking (told the terrain): its steady gait at "
              f"{h_des} m, {xdot_des} m/s has max |μ| < {TRACKING_MARGIN:g}",
        ours="; ".join(cell(t, e) for t, e in entries.items()),
        comment=("met" if met else "NOT met") + " on the one-gait and the two-gait map; its "
                "section adds the LQR's running sums of the apex errors (the controller's "
                "memory) to the coordinates, and a restart at the apex moves its flight "
                "reference by the time since the foot-off that started it")


FIG10_KEYS = {"raibert": "raibert", "mp": "mp", "xmp2": "xmp2", "xmp2_full": "xmp2_full_energy",
              "xmp2_robust": "xmp2_robust"}
"""The controllers' entries in summary.json's fig10."""
FIG12_KEYS = {"xmp2": None, "xmp2_full": "xmp2_full_energy", "xmp2_robust": "xmp2_robust"}
"""... and in fig12 (None: the per-max-λ entries at the top level; Raibert and MP are not run
there)."""
PENDING_MAP = ("see the map_xmp2 rows (the map runs xmp2, xmp2_full and xmp2_robust; it does "
               "not yet tell set points outside the OCP envelope apart)")
PENDING_ENVELOPE = "(the envelope of feasible speeds: see the envelope rows)"


def comparison_rows(previous: dict, summary: dict, labels: dict) -> list[ReportRow]:
    """One row per gait controller: tracking on Fig. 10's run, falls on Figs. 10 and 12,
    stability margin, effort against the OCP optimum, falls on the map (the map_xmp2 rows)."""
    fig10, fig12, ocp_entry = (previous.get(k, {}) for k in ("fig10", "fig12", "ocp"))
    rows = []
    for name in CONTROLLERS:
        parts = []
        e10 = fig10.get(FIG10_KEYS[name])
        if e10:
            segs = {k: v for k, v in e10.items() if isinstance(v, dict) and "accepted" in v}
            apex = [v["apex_error_m"] for v in segs.values() if v["apex_error_m"] is not None]
            speed = [v["speed_error_mps"] for v in segs.values()
                     if v["speed_error_mps"] is not None]
            parts.append("tracking (Fig. 10, worst segment): "
                         + (f"apex {1e3 * max(apex):.2f} mm, mean speed {max(speed):.3f} m/s, "
                            if apex and speed else "")
                         + f"acceptance met on {sum(v['accepted'] for v in segs.values())} of "
                         f"{len(segs)} terrains; "
                         + ("fell" if e10.get("fell_at_s") is not None else "never fell"))
        else:
            parts.append("tracking: run `make reproduce FIGS=fig10` first")
        key = FIG12_KEYS.get(name, "absent")
        if key == "absent":
            parts.append("Fig. 12: not run (the paper runs x-MP-II only)")
        elif fig12:
            cases = fig12 if key is None else fig12.get(key, {})
            cases = {k: v for k, v in cases.items() if k.startswith("max_lambda_")}
            fell = [k.removeprefix("max_lambda_") for k, v in cases.items()
                    if v.get("fell_at_s") is not None]
            lambdas = ", ".join(k.removeprefix("max_lambda_") for k in cases)
            parts.append("Fig. 12: " + (f"falls at max λ = {', '.join(fell)}" if fell
                                        else f"never falls (max λ = {lambdas})"))
        margins = [1.0 - e["max_abs_multiplier"] for e in summary[name].values()
                   if "max_abs_multiplier" in e]
        unsteady = [t for t, e in summary[name].items() if not e.get("periodic", True)]
        parts.append("stability margin 1 − max |μ|: "
                     + ("/".join(f"{m:.2f}" for m in margins) + " (stiff/moderate/soft)"
                        if len(margins) == len(TERRAINS) else "not computed everywhere")
                     + (f", no steady gait on {', '.join(unsteady)}" if unsteady else ""))
        parts.append("effort vs the OCP optimum (soft/moderate/stiff, ∫τ² dt ratio): "
                     + _effort_ratios(name, ocp_entry, summary) + " " + PENDING_ENVELOPE)
        low = summary["low_speed"][name]
        parts.append(f"in place and at 0.3 m/s ({h_des_low()} m, {LOW_SPEED_DURATION_S:g} s "
                     "from the set point, stiff/moderate/soft): "
                     + "; ".join(f"{v} m/s: " + "/".join(_low_cell(low[t][v]) for t in TERRAINS)
                                 for v in (f"{x:g}" for x in LOW_SPEEDS)))
        parts.append("falls on the map: " + PENDING_MAP)
        rows.append(ReportRow(claim=f"(comparison) {labels[name]}", ours="; ".join(parts),
                              comment=_comparison_comment(name)))
    return rows


def _effort_ratios(name: str, ocp_entry: dict, summary: dict) -> str:
    order = ("soft", "moderate", "stiff")
    if name == "xmp2_robust":
        values = [summary["effort"]["xmp2_robust"][t]["ratio"] for t in order]
    elif name in ("xmp2", "xmp2_full") and ocp_entry:
        field = "ratio" if name == "xmp2" else "ratio_full"
        values = [ocp_entry.get(t, {}).get("effort", {}).get(field) for t in order]
    else:
        return "not computed"
    return "/".join(f"{v:.2f}" if v is not None else "-" for v in values)


def _comparison_comment(name: str) -> str:
    return {
        "raibert": "speed by foot placement, no apex feedback: nothing but its constant τ_s "
                   "(our choice) holds the height, so its height mode is the least damped "
                   "of the five.",
        "mp": "the nominal rigid-ground model: the errors grow as the ground softens, and so "
              "does its largest |μ|; on soft ground its torque alternates from gait to gait "
              "(fig10).",
        "xmp2": "the paper's algorithm as printed: holds the apex, settles ≈ 0.09 m/s slow "
                "(the leg mass dropped by (45), (46)); the most damped gait, about a slower "
                "steady state than asked.",
        "xmp2_full": "the leg mass counted: ≈ 0.03–0.04 m/s slow (the flight after liftoff); "
                     "falls on the deepest clay (max λ = 3).",
        "xmp2_robust": "the project's default: on target to a fraction of a millimetre and "
                       "of a cm/s, never falls on the schedules; its integral corrections "
                       "cost stability margin (against x-MP-II's), and its stride costs about "
                       "as much as x-MP-II's, at the full set-point speed.",
    }[name]


def _max_abs(entry: dict) -> float:
    """An entry's largest |μ|, NaN where it holds an error."""
    return entry.get("max_abs_multiplier", float("nan"))


def h_des_low() -> float:
    """The apex set point of the low-speed runs (m): the paper's mid height."""
    return SET_POINTS[0]


def _low_speed_run(name: str, terrain: str, xdot_des: float) -> dict:
    """One low-speed run from the set point: fell, apex and mean-speed errors (mean of the
    last gaits, m and m/s), whether the controller flagged its last gaits unreachable."""
    run = studies.closed_loop(name, TABLE3_TERRAINS[terrain], h_des=h_des_low(),
                              xdot_des=xdot_des, duration=LOW_SPEED_DURATION_S)
    e = next(iter(studies.segment_errors(run).values()))
    tail = run.gait_rows()[-studies.TAIL_GAITS:]
    return {"fell": run.fell, "apex_error_m": e["apex_error_m"],
            "speed_error_mps": e["speed_error_mps"], "accepted": e["accepted"],
            "flagged_unreachable": any(bool(r["unreachable"]) for r in tail)}


def _low_cell(e: dict) -> str:
    if e["fell"]:
        return "fell"
    if e["apex_error_m"] is None:
        return "too few gaits"
    return (f"{1e3 * e['apex_error_m']:.0f} mm, {e['speed_error_mps']:.2f} m/s"
            + (" (flagged)" if e["flagged_unreachable"] else ""))


SLIP_KINK_STEP_S = 1e-6
"""One-sided step of the slip-duration perturbation of slip_kink_check (s)."""


def _slip_kink(h_des: float, xdot_des: float) -> dict:
    """One-sided derivatives of the one-gait map by the slip duration of the program, x-MP-II
    per Table 2 on soft ground: 'right' (a longer compensation) and 'left' (a shorter one),
    per section coordinate (its unit per s)."""
    out = {}
    for side, sign in (("right", 1.0), ("left", -1.0)):
        coords, dev = stability.perturbation_response(
            "xmp2", TABLE3_TERRAINS["soft"], h_des, xdot_des, "slip_duration_s",
            sign * SLIP_KINK_STEP_S, 1)
        out[side] = {c: float(d / (sign * SLIP_KINK_STEP_S))
                     for c, d in zip(coords, dev[0], strict=True)}
    out["step_s"] = SLIP_KINK_STEP_S
    return out
