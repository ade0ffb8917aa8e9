"""Fig. 12: x-MP-II on terrains with permanent deformation, (20) with a(i) = max λ − 1,
β = 1, for max λ in schedules.FIG12_MAX_LAMBDAS, with set-point and terrain changes
(schedules.fig12_study).

Summary: per case `max_lambda_<λ>` the segment errors of x-MP-II per Table 2 (energies (45),
(46)); under `xmp2_full_energy` the same for the full energies (43), (44); under
`xmp2_robust` the same for the robust x-MP-II (the default controller), each segment with a
`stride_found` flag (a periodic stride with |τ| ≤ τ_max solved at the segment's terrain and
set point, slip allowed, as the envelope does), IPOPT's status, whether the controller held
the set point, and the count of gaits it flagged `unreachable`; under
`xmp2_robust_ablation` the robust controller at max λ = 3 without target shaping and
without the angle band; under `tracking` per case the stride-tracking controller's segment
errors (told the terrain), each segment with the gaits it kept the former stride for want of
one (`unreachable_gaits`) and `stride_planned` (its planner, monopod.ocp.planned_stride,
found a stride at the segment's terrain and set point), and `tight`: never fallen, and
ROBUST_APEX_TOLERANCE_M, ROBUST_SPEED_TOLERANCE_MPS after settling on every segment whose
set point has a stride (as for xmp2_robust, a set point without one is not judged);
`excused` names the others, and `no_stride_evidence` per excused segment what the search
found (no_stride_evidence)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import plotting, studies
from monopod.animate import animate_run
from monopod.controllers.xmp2_robust import RobustParts
from monopod.ocp import NoReference, OcpFailed, planned_stride, solve_stride
from monopod.ocp.envelope import ENVELOPE_RESOLUTION_MPS
from monopod.ocp.reference import chain_speed, stride_verdict
from monopod.ocp.stride import AUTO_ROUTE_SETTINGS
from monopod.params import TABLE4_ROBOT
from monopod.reproduce.common import ACCEPTANCE, fmt_errors, summary_entry
from monopod.reproduce.fig10 import ROBUST_APEX_TOLERANCE_M, ROBUST_SPEED_TOLERANCE_MPS, tight
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG12_MAX_LAMBDAS, fig12_study
from monopod.studies import APEX_TOLERANCE_M, SPEED_TOLERANCE_MPS, TAIL_GAITS, speed_within

VARIANTS = {"xmp2": "Table 2 ((45), (46))", "xmp2_full": "full energies (43), (44)",
            "xmp2_robust": "robust (the default controller)"}
ABLATION_LAMBDA = 3.0
ABLATIONS = {"no_target_shaping": ("target_shaping",), "no_angle_band": ("guards",)}
GIF_CASE = ("xmp2", 3.0)
GIF_WINDOW_S = (3.0, 6.0)
"""fig12.gif: x-MP-II (Table 2) at max λ = 3 from 3 s to 6 s: stances with recompressions
that deepen their craters on deforming stiff ground, and the set-point step at 4 s."""


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 12 (see the module docstring).

    The x-MP-II variants on permanently deforming terrains, one run per max λ.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig12.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    runs = {(name, lam): studies.run_study(name, fig12_study(lam))
            for name in VARIANTS for lam in FIG12_MAX_LAMBDAS}
    errors = {key: studies.segment_errors(r) for key, r in runs.items()}
    fig, axes = plotting.new_figure(len(VARIANTS), 2, figsize=(13, 4.25 * len(VARIANTS)),
                                    sharex=True)
    for row, name in zip(axes, VARIANTS, strict=True):
        mine = [runs[(name, lam)] for lam in FIG12_MAX_LAMBDAS]
        plotting.apex_panels(mine, row, labels=[f"max λ = {lam:g}" for lam in FIG12_MAX_LAMBDAS])
        for ax in row:
            ax.set_title(f"x-MP-II, {VARIANTS[name]}", fontsize=10)
            for t0, seg in zip(mine[0].study.start_times(), mine[0].study.segments, strict=True):
                ax.text(t0 + 0.1, 0.99, f"{seg.terrain.name.split(',')[0]}\n{seg.h_des} m\n"
                        f"{seg.xdot_des} m/s", fontsize=7, va="top",
                        transform=ax.get_xaxis_transform())
        row[0].set_ylim(0.27, 0.38)
        row[1].set_ylim(0.3, 1.35)
    fig.suptitle("Fig. 12: x-MP-II on deforming terrains, a(i) = max λ − 1, β = 1 "
                 "(set points dashed, terrain/set-point changes at the grey lines)")
    plotting.save_figure(fig, out_dir / "fig12.png")
    gif_run = runs[GIF_CASE]
    gif_run.result.stats["study"] = plotting.study_record(gif_run)
    animate_run(gif_run.result, out_dir / "fig12.gif", t_from=GIF_WINDOW_S[0],
                t_to=GIF_WINDOW_S[1], follow=True)

    def case(name, lam):
        r = runs[(name, lam)]
        out = {seg: summary_entry(e) for seg, e in errors[(name, lam)].items()}
        out["simulator_error"], out["fell_at_s"] = r.error, r.fell_at
        out["saturated_programs"], out["programs"] = _saturated(r), len(r.controller.steps)
        return out

    summary = {f"max_lambda_{lam:g}": case("xmp2", lam) for lam in FIG12_MAX_LAMBDAS}
    summary["xmp2_full_energy"] = {f"max_lambda_{lam:g}": case("xmp2_full", lam)
                                   for lam in FIG12_MAX_LAMBDAS}
    summary["xmp2_robust"] = {}
    for lam in FIG12_MAX_LAMBDAS:
        entry = case("xmp2_robust", lam)
        for seg, flags in _strides_found(runs[("xmp2_robust", lam)]).items():
            entry[seg].update(flags)
        summary["xmp2_robust"][f"max_lambda_{lam:g}"] = entry
    summary["tracking"] = {}
    for lam in FIG12_MAX_LAMBDAS:
        r = studies.run_study("tracking", fig12_study(lam))
        errs = studies.segment_errors(r)
        rows_of = r.gait_rows()
        planned = {seg.key: _has_stride(seg) for seg in r.study.segments}
        entry = {seg: {**summary_entry(e), "gaits": e["gaits"], "unreachable_gaits": sum(
            bool(g["unreachable"]) for g in rows_of if g["segment"] == seg),
            "stride_planned": planned[seg]} for seg, e in errs.items()}
        verdict, excused = judged_tight(errs, planned, r.fell_at)
        entry.update(simulator_error=r.error, fell_at_s=r.fell_at, tight=verdict,
                     excused=excused,
                     no_stride_evidence={seg.key: no_stride_evidence(seg)
                                         for seg in r.study.segments if seg.key in excused})
        summary["tracking"][f"max_lambda_{lam:g}"] = entry
    ablation = {key: studies.run_study("xmp2_robust", fig12_study(ABLATION_LAMBDA),
                                       parts=RobustParts.without(*off))
                for key, off in ABLATIONS.items()}
    summary["xmp2_robust_ablation"] = {
        key: {**{seg: summary_entry(e) for seg, e in studies.segment_errors(r).items()},
              "fell_at_s": r.fell_at, "simulator_error": r.error}
        for key, r in ablation.items()}
    rows = []
    for name in ("xmp2", "xmp2_full"):
        for lam in FIG12_MAX_LAMBDAS:
            errs = errors[(name, lam)]
            ok = all(e["accepted"] for e in errs.values())
            r = runs[(name, lam)]
            err = r.error
            rows.append(ReportRow(
                claim=f"max λ = {lam:g}: x-MP-II follows the set points and adapts to terrain "
                "changes" + ("" if name == "xmp2" else " (full energies (43), (44))"),
                ours="; ".join(f"{seg}: {fmt_errors(e)}" for seg, e in errs.items())
                + (f"; simulator stopped: {err}" if err else ""),
                comment=f"acceptance ({ACCEPTANCE}): "
                + ("met" if ok else "NOT met, so ours differs: " + _failures(errs)
                   + (" — the speed shortfall of the Table-2 energies (45), (46) that drop the "
                      "leg mass (fig10's x-MP-II rows give the energy audit)"
                      if name == "xmp2" else "")
                   + (" — it falls where (47) asks for more than τ_max gait after gait "
                      "(see below)" if any(e["fell"] for e in errs.values()) else ""))
                + f"; the energy balance asked for more than τ_max in {_saturated(r)} of "
                f"{len(r.controller.steps)} programs"))
    for lam in FIG12_MAX_LAMBDAS:
        rows.append(_robust_row(lam, summary["xmp2_robust"][f"max_lambda_{lam:g}"],
                                errors[("xmp2_robust", lam)]))
    for lam in FIG12_MAX_LAMBDAS:
        rows.append(_tracking_row(lam, summary["tracking"][f"max_lambda_{lam:g}"],
                                  summary["xmp2_robust"][f"max_lambda_{lam:g}"]))
    rows.append(ReportRow(
        claim=f"(robust x-MP-II at max λ = {ABLATION_LAMBDA:g}, one part off) what target shaping "
        "and the angle band do",
        ours="; ".join(f"{key}: " + "; ".join(f"{seg}: {fmt_errors(e)}"
                                         for seg, e in studies.segment_errors(r).items())
                  for key, r in ablation.items()),
        comment="without shaping, the set point the actuator cannot hold drains the speed gait "
        "after gait (the torque saturates, (47)'s energy never arrives); without the band about "
        "the neutral point the angle (41) asks for at the low speeds that follow is not "
        "bounded (compare the robust row above)."))
    return FigureResult(key="fig12", summary=summary, rows=rows, figures=["fig12.png", "fig12.gif"],
                        discussion="Schedule (open point 5 of docs/OPEN_POINTS.md): "
                                   "schedules.fig12_study; segments alternate set-point and "
                                   "terrain changes, 4 s each. Where "
                                   "x-MP-II falls at max λ = 3, its stance torque is saturated "
                                   "at τ_max gait after gait: the deforming ground takes ≈ 0.6 J "
                                   "per stance (0.13 J on stiff ground), (47) asks for 1.3–2.4 J, "
                                   "τ_max over the stance sweep gives ≈ 0.8 J, so the speed "
                                   "decays; the 1.0 m/s, 0.34 m set point is our choice and is "
                                   "beyond the actuator on that ground. fig12.gif: x-MP-II "
                                   "(Table 2) at max λ = 3, 3-6 s at 0.1× speed; in every "
                                   "stance the foot lands in its crater 6 times (impact "
                                   "instances i = 1-6, Eq. (19)), each deepening it, y_e "
                                   "≈ 1.0 → 1.5-1.7 mm (Eq. (22)).")


def _failures(errs: dict) -> str:
    """Which segments fail the acceptance, and on what: 'seg: fell', 'seg: mean speed 0.09 m/s'."""
    out = []
    for seg, e in errs.items():
        if e["accepted"]:
            continue
        if e["fell"]:
            out.append(f"{seg}: fell")
        elif e["apex_error_m"] is None:
            out.append(f"{seg}: too few gaits")
        else:
            what = [f"apex {1e3 * e['apex_error_m']:.1f} mm"
                    if e["apex_error_m"] >= APEX_TOLERANCE_M else "",
                    f"mean speed {e['speed_error_mps']:.3f} m/s"
                    if e["speed_error_mps"] >= SPEED_TOLERANCE_MPS else ""]
            what = [w for w in what if w] or [f"settled only after {e['settle_gaits']} gaits"
                                              if e["settle_gaits"] is not None else "never settled"]
            out.append(f"{seg}: {', '.join(what)}")
    return "; ".join(out)


def _saturated(run) -> int:
    """Programs whose unsaturated stance torque (50) exceeded τ_max."""
    tau_max = run.controller.robot.tau_max
    return sum(abs(s.tau_unsaturated) > tau_max for s in run.controller.steps)


def _strides_found(run) -> dict[str, dict]:
    """Per segment: `stride_found` (a periodic stride with |τ| ≤ τ_max solved at the
    segment's terrain and set point, monopod.ocp.stride_exists: without slip, then with
    it; asked through the tracking cache, ocp.reference.stride_verdict, whose stride tracking
    then plans with), `ocp_status` (IPOPT's), `held_by_controller` (the controller held the
    set point itself, unshaped and without falling, over the segment's last TAIL_GAITS
    gaits, apex height and mean speed: a gait of its own exists) and `unreachable_gaits`
    (gaits whose program the controller flagged unreachable)."""
    rows, out = run.gait_rows(), {}
    for t0, seg in zip(run.study.start_times(), run.study.segments, strict=True):
        mine = [r for r in rows if r["segment"] == seg.key]
        tail = mine[-TAIL_GAITS:]
        fell = run.fell_at is not None and run.fell_at < t0 + seg.duration
        held = (len(tail) == TAIL_GAITS and not fell
                and not any(r["unreachable"] for r in tail)
                and all(abs(r["apex_height_m"] - seg.h_des) < APEX_TOLERANCE_M
                        and speed_within(r, seg.xdot_des) for r in tail))
        exists, status = stride_verdict(TABLE4_ROBOT, seg.terrain, seg.h_des, seg.xdot_des)
        out[seg.key] = {"stride_found": exists, "ocp_status": status,
                        "held_by_controller": held,
                        "unreachable_gaits": sum(bool(r["unreachable"]) for r in mine)}
    return out


def judged_tight(errors: dict[str, dict], planned: dict[str, bool],
                 fell_at: float | None) -> tuple[bool, list[str]]:
    """fig10.tight over the segments whose set point has a stride (`planned`, per segment
    key), a fall anywhere failing it; and the segments excused (no stride)."""
    judged = {seg: e for seg, e in errors.items() if planned[seg]}
    return tight(judged, fell_at), [seg for seg in errors if not planned[seg]]


def _has_stride(segment) -> bool:
    """Whether tracking's planner finds a stride at the segment's terrain and set point."""
    try:
        planned_stride(TABLE4_ROBOT, segment.terrain, segment.h_des, segment.xdot_des)
    except NoReference:
        return False
    return True


def no_stride_evidence(segment) -> dict:
    """What the search finds near a set point without a stride, along the planner's chain
    in speed: the chain's next speed (`chain_speed_mps`, with a stride) and the stride there,
    then the bracket between it and the set point bisected to ENVELOPE_RESOLUTION_MPS, each
    solve warm-started from the last stride found (as the envelope bisects). Per speed tried:
    xdot_mps, found, status (IPOPT's), and with a stride its effort (N² m² s), peak |τ| (Nm)
    and the fraction of the stride's time at |τ| ≥ 0.999 τ_max."""
    robot, terrain, h = TABLE4_ROBOT, segment.terrain, segment.h_des
    toward = chain_speed(segment.xdot_des)
    out = {"tau_max_Nm": robot.tau_max, "chain_speed_mps": toward, "speeds": []}
    if toward is None:
        return out
    try:
        start = planned_stride(robot, terrain, h, toward)["file"]
    except NoReference:
        out["speeds"].append({"xdot_mps": toward, "found": False, "status": "no stride planned"})
        return out
    with np.load(start, allow_pickle=False) as data:
        arrays = {k: data[k] for k in ("torque_t", "torque", "durations", "effort", "status",
                                       "phases")}
    out["speeds"].append(_tried(toward, arrays["torque_t"], arrays["torque"],
                                float(arrays["durations"].sum()), float(arrays["effort"]),
                                str(arrays["status"])))
    slip = "slip" in arrays["phases"].tolist()
    good, bad, last = toward, float(segment.xdot_des), start
    while abs(good - bad) > ENVELOPE_RESOLUTION_MPS + 1e-9:
        middle = round(0.5 * (good + bad), 6)
        try:
            found = solve_stride(robot, terrain, h, middle, guess=last,
                                 settings=AUTO_ROUTE_SETTINGS, allow_slip=slip)
        except OcpFailed as exc:
            out["speeds"].append({"xdot_mps": middle, "found": False, "status": exc.status})
            bad = middle
            continue
        out["speeds"].append(_tried(middle, found.torque_t, found.torque, found.period,
                                    found.effort, found.status))
        good, last = middle, found
    return out


def _tried(xdot: float, knots, torque, period: float, effort: float, status: str) -> dict:
    """no_stride_evidence's record of a speed with a stride: its piecewise-constant torque
    (element start times `knots` (s), values (Nm)) over the period (s)."""
    widths = np.diff(np.append(np.asarray(knots, dtype=float), period))
    at_bound = np.abs(np.asarray(torque, dtype=float)) >= 0.999 * TABLE4_ROBOT.tau_max
    return {"xdot_mps": xdot, "found": True, "status": status, "effort": effort,
            "peak_torque_Nm": float(np.max(np.abs(torque))),
            "time_at_tau_max": float(widths[at_bound].sum() / period)}


def _robust_row(lam: float, entry: dict, errs: dict) -> ReportRow:
    segments = [seg for seg in errs]
    found = [seg for seg in segments if entry[seg]["stride_found"]]
    met = [seg for seg in found if errs[seg]["accepted"]]
    shaped = [f"{seg} ({entry[seg]['unreachable_gaits']} gaits)" for seg in segments
              if entry[seg]["unreachable_gaits"]]
    fell = any(e["fell"] for e in errs.values())
    disagree = [seg for seg in segments
                if entry[seg]["held_by_controller"] and not entry[seg]["stride_found"]]
    return ReportRow(
        claim=f"max λ = {lam:g}: (the project's controller) robust x-MP-II never falls and meets "
        "the acceptance where a stride exists at the set point",
        ours="; ".join(f"{seg}: {fmt_errors(e)}" + ("" if entry[seg]["stride_found"] else
                                               f" [no stride found: "
                                               f"{entry[seg]['ocp_status']}]")
                  for seg, e in errs.items()),
        comment=("fell. " if fell else "never falls. ")
        + f"Acceptance ({ACCEPTANCE}) on the segments with a stride: {len(met)} of "
        f"{len(found)} met"
        + ("; targets shaped (flagged unreachable, the torque saturated gait after gait) on "
           + ", ".join(shaped) if shaped else "; no gait flagged unreachable")
        + ". A stride: a periodic stride with |τ| ≤ τ_max solved at the segment's terrain "
        "and set point (monopod.ocp.stride_exists, slip allowed, as the envelope)"
        + ("; the controller held the set point where the OCP found no stride on "
           + ", ".join(disagree) + " (a failed solve is a lower bound of what exists)"
           if disagree else "") + ".")


def _evidence_text(segment: str, evidence: dict, status: str) -> str:
    """An excused segment's no_stride_evidence in words; `status`, IPOPT's at the set point
    (stride_exists)."""
    tried = "; ".join(
        f"{r['xdot_mps']:g} m/s: " + (f"stride, effort {r['effort']:.3f} N² m² s, peak |τ| "
                                      f"{r['peak_torque_Nm']:.3f} Nm, at τ_max "
                                      f"{100 * r['time_at_tau_max']:.0f} % of the stride"
                                      if r["found"] else f"none ({r['status']})")
        for r in evidence["speeds"])
    bound = [r["time_at_tau_max"] for r in evidence["speeds"] if r["found"]]
    return (f"{segment}: no stride found at its set point (stride_exists: {status}; then "
            f"warm-started along the planner's chain from {evidence['chain_speed_mps']} m/s); "
            f"towards it (τ_max {evidence['tau_max_Nm']:g} Nm): {tried}"
            + ("; the torque bound is active ever longer towards the set point"
               if len(bound) > 1 and all(np.diff(bound) > 0) else ""))


def _tracking_row(lam: float, entry: dict, robust: dict) -> ReportRow:
    """The stride-tracking controller at one max λ; `robust` (xmp2_robust's entry) says
    where stride_exists found a stride; the set points without a stride planned are not
    judged (`excused`, with the search's evidence)."""
    segments = [k for k, v in entry.items() if isinstance(v, dict) and "stride_planned" in v]
    kept = [f"{seg} ({entry[seg]['unreachable_gaits']} gaits)" for seg in segments
            if entry[seg]["unreachable_gaits"]]
    excused = entry["excused"]
    return ReportRow(
        claim=f"max λ = {lam:g}: (stride tracking, told the terrain) holds the optimal stride "
        "of every segment whose set point has a stride",
        ours="; ".join(f"{seg}: {fmt_errors(entry[seg])}"
                       + ("" if robust[seg]["stride_found"] else " [no stride found directly]")
                       + ("" if entry[seg]["stride_planned"] else " [no stride planned]")
                       for seg in segments),
        comment=("fell. " if entry["fell_at_s"] is not None else "never falls. ")
        + f"Apex error < {1e3 * ROBUST_APEX_TOLERANCE_M:g} mm and mean-speed error < "
        f"{ROBUST_SPEED_TOLERANCE_MPS:g} m/s after settling on every segment with a stride: "
        + ("met" if entry["tight"] else "NOT met")
        + (f" ({len(excused)} of {len(segments)} segments excused, no stride at their set "
           "point: " + "; ".join(_evidence_text(seg, entry["no_stride_evidence"][seg],
                                                 robust[seg]["ocp_status"])
                                 for seg in excused) + ")" if excused else "")
        + ("; no stride found for the next step towards the set point, the former stride "
           "kept, on " + ", ".join(kept) if kept else "") + ".")
