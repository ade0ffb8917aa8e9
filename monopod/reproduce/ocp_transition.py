"""Multi-stride transitions: the minimum-effort strides from one steady stride to another
(monopod.ocp.transition) beside x-MP-II's transient gaits after the same change.

Cases: a set-point change (0.33 m, 0.6 m/s → 0.33 m, 0.8 m/s on moderate ground), a
terrain change (stiff → soft at 0.33 m, 0.8 m/s: from the steady stride on stiff ground, every
touchdown after the change lands on fresh soft ground), and a hop in place on soft ground with
crater memory (max λ 2, Fig. 12's a = max λ − 1, β = 1): from the apex at rest at 0.33 m on
fresh ground to an apex at rest at 0.31 m, every stride after the first landing in the crater
the one before left (solve_hop_in_place), each over TRANSITION_STRIDES strides.
The OCP starts at the initial set point's optimal periodic stride and must end on the final
one's (the hop in place: at the apexes at rest; no periodic stride at ẋ = 0 was found).
x-MP-II runs SETTLE_TIME_S at the initial set point (and terrain), then the change (the hop in
place: from the same apex at rest, at the final set point from t = 0);
its effort and peak torque are those of its first TRANSITION_STRIDES strides (apex to apex)
after the change; its gaits to settle count the gaits after the change until every later
apex stays within 5 mm and 0.05 m/s of its own final apex (its steady stride), and, as
settle_gaits_to_target, of the set point.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import ocp, studies
from monopod.ocp.plots import body_height
from monopod.ocp.transition import solve_hop_in_place, solve_transition
from monopod.params import MODERATE, SOFT, STIFF, TABLE4_ROBOT, make_terrain
from monopod.plotting import new_figure, save_figure
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.studies import APEX_TOLERANCE_M, Segment, Study, first_settled, speed_within

TRANSITION_STRIDES = 4
SETTLE_TIME_S = 3.0     # s at the initial set point before the change
AFTER_TIME_S = 4.0      # s after the change
FIGURE = "ocp_transition.png"
SOFT_CRATERS = make_terrain("soft", max_lambda=2.0)
CASES = (
    # name, (h, xdot, terrain) before, (h, xdot, terrain) after, in place
    ("setpoint_0.6_to_0.8_mps_moderate", (0.33, 0.6, MODERATE), (0.33, 0.8, MODERATE), False),
    ("terrain_stiff_to_soft", (0.33, 0.8, STIFF), (0.33, 0.8, SOFT), False),
    ("hop_in_place_soft_max_lambda_2", (0.33, 0.0, SOFT_CRATERS), (0.31, 0.0, SOFT_CRATERS),
     True),
)


def _xmp2_transient(before, after, in_place: bool) -> dict:
    """x-MP-II across the change: effort and peak torque of its first strides after it,
    gaits to settle (to its own steady stride and to the set point, by apex height and mean
    speed), the samples; in place,
    from the apex at rest at the final set point, and the reason when there is no transient
    to compare."""
    (h0, v0, t0), (h1, v1, t1) = before, after
    settle = 0.0 if in_place else SETTLE_TIME_S
    segments = (() if in_place else (Segment("before", t0, SETTLE_TIME_S, h0, v0),)) + (
        Segment("after", t1, AFTER_TIME_S, h1, v1),)
    run = studies.run_study("xmp2", Study(h0=h0, xdot0=v0, segments=segments))
    result = run.result
    apexes = [e for e in result.events_of("apex") if e.t > settle]
    rows = [r for r in run.gait_rows() if r["segment"] == "after"]
    depths = [e.info["y_e"] for e in result.events if e.kind == "touchdown" and e.t > settle]
    out = {"fell": run.fell, "settle_gaits": None, "settle_gaits_to_target": None,
           "effort": None, "peak_torque_Nm": None, "final_apex_height_m": None,
           "final_mean_speed_mps": None, "final_apex_speed_mps": None, "t": None, "tau": None,
           "body_y": None,
           "reason": None}
    if run.fell or len(apexes) <= TRANSITION_STRIDES or not rows:
        end = f"falls at {result.t[-1]:.2f} s" if run.fell else "stops hopping"
        out["reason"] = (f"x-MP-II {end} after {len(apexes)} apexes; "
                         f"{sum(d > 0 for d in depths)} of its {len(depths)} touchdowns "
                         "land in a crater")
        return out
    final = rows[-1]
    out["settle_gaits"] = first_settled(
        [abs(r["apex_height_m"] - final["apex_height_m"]) < APEX_TOLERANCE_M
         and speed_within(r, final["mean_speed_mps"]) for r in rows])
    out["settle_gaits_to_target"] = studies.segment_errors(run)["after"]["settle_gaits"]
    a, b = (0.0, apexes[TRANSITION_STRIDES - 1].t) if in_place else (
        apexes[0].t, apexes[TRANSITION_STRIDES].t)
    window = (result.t >= a) & (result.t <= b)
    t, tau = result.t[window], result.tau[window]
    out.update(effort=float(np.trapezoid(tau ** 2, t)), peak_torque_Nm=float(np.max(np.abs(tau))),
               final_apex_height_m=final["apex_height_m"],
               final_mean_speed_mps=final["mean_speed_mps"],
               final_apex_speed_mps=final["apex_speed_mps"], t=t - a, tau=tau,
               body_y=result.body_pos[window, 1])
    return out


def _case(name: str, before, after, in_place: bool) -> tuple[dict, dict]:
    """One case's summary entry and its curves for the figure."""
    (h0, v0, t0), (h1, v1, t1) = before, after
    if not in_place:
        start = ocp.solve_stride(TABLE4_ROBOT, t0, h0, v0, objective="effort", guess="crude")
        end = ocp.solve_stride(TABLE4_ROBOT, t1, h1, v1, objective="effort", guess="crude")
    terrains = [t1] * TRANSITION_STRIDES   # the first touchdown after the change is on t1
    xmp2 = _xmp2_transient(before, after, in_place)
    entry = {"name": name, "strides": TRANSITION_STRIDES, "terrains": [t.name for t in terrains],
             "from": {"h_des_m": h0, "xdot_des_mps": v0, "terrain": t0.name},
             "to": {"h_des_m": h1, "xdot_des_mps": v1, "terrain": t1.name},
             "xmp2_effort": xmp2["effort"], "xmp2_settle_gaits": xmp2["settle_gaits"],
             "xmp2_settle_gaits_to_target": xmp2["settle_gaits_to_target"],
             "xmp2_peak_torque_Nm": xmp2["peak_torque_Nm"], "xmp2_fell": xmp2["fell"],
             "xmp2_final_apex_height_m": xmp2["final_apex_height_m"],
             "xmp2_final_mean_speed_mps": xmp2["final_mean_speed_mps"],
             "xmp2_final_apex_speed_mps": xmp2["final_apex_speed_mps"],
             "xmp2_reason": xmp2["reason"],
             "steady_effort_before": None if in_place else start.effort,
             "steady_effort_after": None if in_place else end.effort,
             "in_place": in_place}
    try:
        if in_place:
            tr = solve_hop_in_place(TABLE4_ROBOT, t1, h0, h1, strides=TRANSITION_STRIDES)
        else:
            tr = solve_transition(TABLE4_ROBOT, start, end, terrains)
    except ocp.OcpFailed as exc:
        entry.update(success=False, status=exc.status, optimal_effort=None,
                     peak_torque_Nm=None, solve_time_s=exc.solve_time_s)
        return entry, {"xmp2": xmp2}
    entry.update(success=True, status=tr.status, optimal_effort=tr.effort,
                 stride_efforts=tr.stride_efforts, peak_torque_Nm=tr.peak_torque,
                 solve_time_s=tr.solve_time_s, iterations=tr.iterations,
                 resimulation_defect=tr.resimulation_defect,
                 resimulation_events=tr.resimulation_events,
                 crater_depths_m=tr.crater_depths,
                 resimulation_touchdown_depths_m=tr.resimulation_touchdown_depths)
    return entry, {"xmp2": xmp2, "ocp": tr}


def _figure(curves: dict, out_dir: Path) -> None:
    fig, axes = new_figure(2, len(CASES), figsize=(12, 6.5), sharex="col", squeeze=False)
    for c, (name, *_) in enumerate(CASES):
        xmp2, tr = curves[name]["xmp2"], curves[name].get("ocp")
        if xmp2["t"] is not None:
            axes[0, c].plot(xmp2["t"], xmp2["tau"], color="C1", label="x-MP-II")
            axes[1, c].plot(xmp2["t"], xmp2["body_y"], color="C1", label="x-MP-II")
        if tr is not None:
            knots, torque = tr.torque_profile
            total = float(np.sum(tr.durations))
            axes[0, c].step(np.append(knots, total), np.append(torque, torque[-1]),
                            where="post", color="C0", label="optimal transition")
            for t0, stride in zip(tr.starts, tr.strides, strict=True):
                axes[1, c].plot(t0 + stride["t"],
                                body_height(stride["q"], stride["qdot"], TABLE4_ROBOT),
                                color="C0", label="optimal transition" if t0 == 0 else None)
                axes[0, c].axvline(t0, color="0.7", lw=0.8)
        axes[0, c].set_title(name.replace("_", " "), fontsize=9)
        axes[1, c].set_xlabel("time from the change (s)")
        for ax in axes[:, c]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("hip torque τ (Nm)")
    axes[1, 0].set_ylabel("body height y (m)")
    axes[0, 0].legend(fontsize=8)
    save_figure(fig, out_dir / FIGURE)


def run(out_dir: Path) -> FigureResult:
    """Reproduce the transition comparison (see the module docstring).

    The minimum-effort multi-stride transitions against
    x-MP-II's transient gaits, per case.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (ocp_transition.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    cases, curves = [], {}
    for name, before, after, in_place in CASES:
        entry, curves[name] = _case(name, before, after, in_place)
        cases.append(entry)
    _figure(curves, out_dir)
    rows = [ReportRow(claim=f"(no paper claim) transition {c['name']}: {c['strides']} strides, "
                      f"minimum effort vs x-MP-II",
                      ours=_fmt(c), comment=_comment(c)) for c in cases]
    discussion = (
        "**Transitions.** The optimal transition is a single NLP of "
        f"{TRANSITION_STRIDES} strides joined apex to apex, from the optimal periodic stride "
        "at the first set point to the one at the second (every stride lands on fresh ground; "
        "at a terrain change the first touchdown is on the new ground, as x-MP-II's first "
        "touchdown after the change). Its effort is the "
        "whole transient's; x-MP-II's is that of its first strides after the change, started "
        "from its own steady stride, which misses the speed set point (the leg-mass effect "
        "of the closed-loop reproductions), so it never settles to the set point itself; its "
        "gaits to settle count to its own steady stride. Crater memory: the hop in place "
        "(solve_hop_in_place) starts at the apex at rest (leg vertical at its free length) at "
        "0.33 m on fresh soft ground with max λ 2; each later touchdown lands in the crater "
        "the stride before left (λ_c of the new impact instance = the last λ_r on its "
        "residual depth, Eq. (19), footholds within 4 mm of the first), and the replay lands "
        "in the simulator's crater at every touchdown after the first. Its end apex is "
        "0.31 m, not the start's 0.33 m: with the footholds held in the crater, IPOPT found "
        "the NLP locally infeasible (Infeasible_Problem_Detected, mesh (12, 8, 8, 12)) for "
        "an end apex of 0.3175 m in 2 strides (0.315 m solved), of 0.315 m in 4 (0.31 m "
        "solved), of 0.32 m in 2 with τ_max doubled, and for holding 0.31 m or 0.305 m over "
        "2 hops from rest there; with the footholds free (the crater's force law kept) it "
        "reached 0.3175 m and 0.325 m, landing 14 and 26 cm away. Held on one spot, the hip "
        "torque (the only actuator; the leg spring is passive) lifts the end apex at most "
        "1.4-3.9 mm above the passive vertical hops (0.3176, 0.3136, 0.3113, 0.3095 m after "
        "1-4 hops from 0.33 m: 12 mm lost on fresh ground, 2-4 mm per hop in the crater), so "
        "the case ends at 0.31 m, near the passive "
        "decay. x-MP-II "
        "from the same apex at rest, at ẋ_des = 0, does not hop in place (its touchdowns "
        "mostly land on fresh ground) and falls, so that case has no x-MP-II transient.")
    return FigureResult(key="ocp_transition",
                        summary={"cases": cases, "strides": TRANSITION_STRIDES}, rows=rows,
                        discussion=discussion, figures=[FIGURE])


def _fmt(c: dict) -> str:
    xmp2 = (c["xmp2_reason"] if c["xmp2_reason"] else "x-MP-II fell" if c["xmp2_fell"] else
            "x-MP-II has too few strides after the change" if c["xmp2_effort"] is None else
            f"x-MP-II {c['xmp2_effort']:.3f} N²m²s over its first {c['strides']} strides, "
            f"peak τ {c['xmp2_peak_torque_Nm']:.2f} Nm, settles to its steady stride in "
            f"{c['xmp2_settle_gaits']} gaits")
    if not c["success"]:
        return f"OCP FAILED ({c['status']}); {xmp2}"
    return (f"optimal {c['optimal_effort']:.3f} N²m²s (strides "
            + ", ".join(f"{e:.3f}" for e in c["stride_efforts"])
            + f"), peak τ {c['peak_torque_Nm']:.2f} Nm, {c['solve_time_s']:.1f} s, re-sim. "
            f"defect {c['resimulation_defect']:.1e}; {xmp2}")


def _comment(c: dict) -> str:
    parts = []
    if c["in_place"] and c["success"]:
        parts.append("crater depths after each stride (OCP) "
                     + ", ".join(f"{1e3 * d:.2f}" for d in c["crater_depths_m"])
                     + " mm, the replay's touchdowns land on "
                     + ", ".join(f"{1e3 * d:.2f}" for d in c["resimulation_touchdown_depths_m"])
                     + " mm")
    final = ("n/a" if c["xmp2_final_apex_speed_mps"] is None else
             f"{c['xmp2_final_apex_height_m']:.4f} m at apex speed "
             f"{c['xmp2_final_apex_speed_mps']:.3f} m/s"
             + ("" if c["xmp2_final_mean_speed_mps"] is None else
                f", mean speed {c['xmp2_final_mean_speed_mps']:.3f} m/s"))
    steady = ("from and to apexes at rest (solve_stride finds no periodic stride at "
              "ẋ_des = 0)" if c["steady_effort_before"] is None else
              f"steady optimal strides: {c['steady_effort_before']:.3f} N²m²s before, "
              f"{c['steady_effort_after']:.3f} after")
    parts.append(f"{steady}; x-MP-II's final apex {final} (to the set point: settle gaits "
                 f"{c['xmp2_settle_gaits_to_target']})")
    return "; ".join(parts)
