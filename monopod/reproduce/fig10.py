"""Fig. 10: Raibert vs MP vs x-MP-II on the DM, stiff → moderate → soft with h_des 0.32 →
0.33 → 0.34 m, ẋ_des = 0.8 m/s (schedule: reproduce/schedules.FIG10).

Required summary keys: raibert, mp, xmp2 (x-MP-II per Table 2, energies (45), (46)),
xmp2_robust (the project's robust x-MP-II, the default controller; shaped like xmp2), tracking
(the stride-tracking controller, told the terrain; its `tight` entry: ROBUST_APEX_TOLERANCE_M,
ROBUST_SPEED_TOLERANCE_MPS after settling, never fallen). Extra:
xmp2_full_energy (x-MP-II with the full energies (43), (44)), raibert_sm_torque (Raibert
with the SM's constant torque, RAIBERT_STANCE_TORQUE_SM, to show what the DM's losses do) and
xmp2_robust_ablation (the robust controller with its parts turned off one at a time, the
measurements behind each part) and xmp2_robust_first_angle (its first program on the softest
ground of the controller map, FIRST_ANGLE_CASE, with and without the neutral first angle).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import energy_audit, plotting, studies
from monopod.controllers.raibert import (
    RAIBERT_KX,
    RAIBERT_STANCE_TORQUE_DM,
    RAIBERT_STANCE_TORQUE_SM,
)
from monopod.controllers.xmp2_robust import RobustParts
from monopod.params import TABLE4_ROBOT, make_terrain
from monopod.reproduce.common import ACCEPTANCE, fmt_errors, study_run, summary_entry, trend
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10
from monopod.studies import APEX_TOLERANCE_M, SETTLE_GAITS, SPEED_TOLERANCE_MPS, TAIL_GAITS

# summary key -> (controller name, controller options, plot label)
RUNS = {
    "raibert": ("raibert", {}, f"Raibert (k_x {RAIBERT_KX} s, τ_s {RAIBERT_STANCE_TORQUE_DM} Nm)"),
    "mp": ("mp", {}, "MP"),
    "xmp2": ("xmp2", {}, "x-MP-II, Table 2 ((45), (46))"),
    "xmp2_full_energy": ("xmp2_full", {}, "x-MP-II, full energies (43), (44)"),
    "raibert_sm_torque": ("raibert", {"stance_torque": RAIBERT_STANCE_TORQUE_SM},
                          f"Raibert, SM torque τ_s {RAIBERT_STANCE_TORQUE_SM} Nm"),
    "xmp2_robust": ("xmp2_robust", {}, "robust x-MP-II (the default)"),
    "tracking": ("tracking", {}, "stride tracking (told the terrain)"),
}
ROBUST_APEX_TOLERANCE_M = 0.002
"""The robust controller's tighter acceptance on this run: apex error < 2 mm ..."""
ROBUST_SPEED_TOLERANCE_MPS = 0.02
"""... and mean-speed error < 0.02 m/s (the mean forward speed's, mean of the last
TAIL_GAITS gaits), settled within SETTLE_GAITS gaits, never fallen."""
ABLATIONS = {
    "aim_at_liftoff": ("apex_aim",),
    "without_corrections": ("integral_correction",),
    "without_corrections_aim_at_liftoff": ("integral_correction", "apex_aim"),
    "without_corrections_closed_form_angle": ("integral_correction", "exact_root"),
}
"""xmp2_robust_ablation: what is left of the robust controller in each variant (the parts of
RobustParts turned off; the gait-to-gait correction is off in all but the first)."""
FIRST_ANGLE_CASE = {"kg": 5e4, "h_des": 0.31, "xdot_des": 0.8, "duration": 6.0}
"""k_g (N/m^1.5; Table 3's moderate friction and damping), h_des (m), ẋ_des (m/s), run (s)
from the apex at the set point: where the robust controller with the first angle of (42)
fell before its first gait (the controller map's softest ground, lowest height)."""


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 10 (see the module docstring).

    The controllers on the Detailed Model over schedules.FIG10 and their segment
    errors.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig10.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    runs = {key: study_run(name, FIG10, **opts) for key, (name, opts, _) in RUNS.items()}
    errors = {key: studies.segment_errors(r) for key, r in runs.items()}
    fig, axes = plotting.new_figure(1, 2, figsize=(13, 5))
    plotting.apex_panels(list(runs.values()), axes, labels=[RUNS[k][2] for k in runs])
    segments = list(zip(FIG10.start_times(), FIG10.segments, strict=True))
    for ax, (t0, seg) in ((ax, s) for ax in axes for s in segments):
        ax.text(t0 + 0.1, 1.0, seg.key, transform=ax.get_xaxis_transform(), va="top", fontsize=8)
    axes[0].set_ylim(0.28, 0.36)
    axes[1].set_ylim(0.3, 1.2)
    fig.suptitle("Fig. 10 (DM): stiff → moderate → soft; h_des 0.32 → 0.33 → 0.34 m (dashed), "
                 "ẋ_des 0.8 m/s")
    plotting.save_figure(fig, out_dir / "fig10.png")
    summary = {key: {seg: summary_entry(e) for seg, e in errs.items()}
               for key, errs in errors.items()}
    for key, r in runs.items():
        summary[key]["simulator_error"] = r.error
        summary[key]["fell_at_s"] = r.fell_at

    def line(key):
        return "; ".join(f"{seg}: {fmt_errors(e)}" for seg, e in errors[key].items())

    def verdict(key):
        return "met" if all(e["accepted"] for e in errors[key].values()) else "NOT met"

    signed = {key: _signed_errors(r) for key, r in runs.items()}
    audits = {key: _breakdown_means(runs[key])
              for key in ("xmp2", "xmp2_full_energy", "xmp2_robust")}
    summary["xmp2"]["apex_energy_breakdown_J"] = audits["xmp2"]
    summary["xmp2_full_energy"]["apex_energy_breakdown_J"] = audits["xmp2_full_energy"]
    summary["xmp2_robust"]["apex_energy_breakdown_J"] = audits["xmp2_robust"]
    ablation = {key: studies.segment_errors(study_run("xmp2_robust", FIG10,
                                                      parts=RobustParts.without(*off)))
                for key, off in ABLATIONS.items()}
    summary["xmp2_robust_ablation"] = {
        key: {seg: summary_entry(e) for seg, e in errs.items()} for key, errs in ablation.items()}
    summary["mp"]["diagnostics"] = _mp_diagnostics(runs["mp"])
    summary["tracking"]["tight"] = tight(errors["tracking"], runs["tracking"].fell_at)
    summary["xmp2_robust_first_angle"] = first = _first_angle_runs()
    rows = [
        ReportRow(claim="x-MP-II follows the commands on all three terrains", ours=line("xmp2"),
                  comment=f"Table 2 as printed. Acceptance ({ACCEPTANCE}): {verdict('xmp2')}. "
                  + _xmp2_comment(errors["xmp2"], signed["xmp2"], audits["xmp2"])),
        ReportRow(claim="(same claim, x-MP-II with the full energies (43), (44))",
                  ours=line("xmp2_full_energy"),
                  comment=f"Acceptance: {verdict('xmp2_full_energy')}. "
                  + _full_energy_comment(signed["xmp2_full_energy"], audits["xmp2_full_energy"])),
        ReportRow(claim="Raibert fails to reach the speed on stiff ground and loses stability on "
                  "moderate ground", ours=line("raibert"),
                  comment=_raibert_comment(errors["raibert"], runs["raibert"],
                                   runs["raibert_sm_torque"])),
        ReportRow(
            claim="(same claim, Raibert with the SM's torque)",
            ours=line("raibert_sm_torque"),
            comment=f"τ_s = {RAIBERT_STANCE_TORQUE_SM} Nm compensates the SM's losses only; "
                    + (f"the DM (hip damping, leg mass, ground losses) runs out of energy and "
                       f"falls at t = {runs['raibert_sm_torque'].fell_at:.2f} s, on "
                       f"{_segment_at(runs['raibert_sm_torque'].fell_at)} ground."
                       if runs["raibert_sm_torque"].fell else "it does not fall.")),
        ReportRow(claim="MP misses the goals on moderate and soft ground, increasingly",
                  ours=line("mp"),
                  comment=_mp_comment(errors["mp"], signed["mp"], summary["mp"]["diagnostics"])),
        ReportRow(claim="(the project's controller) robust x-MP-II follows the commands on all "
                  "three terrains", ours=line("xmp2_robust"),
                  comment=_robust_comment(errors["xmp2_robust"], runs["xmp2_robust"],
                                  audits["xmp2_robust"])),
        ReportRow(claim="(stride tracking, told the terrain) holds the optimal stride of each "
                  "segment", ours=line("tracking"),
                  comment=f"apex error < {1e3 * ROBUST_APEX_TOLERANCE_M:g} mm and mean-speed "
                  f"error < {ROBUST_SPEED_TOLERANCE_MPS:g} m/s after settling, never fallen: "
                  + ("met" if summary["tracking"]["tight"] else "NOT met")
                  + "; it re-plans at the first apex on each new terrain"),
        ReportRow(claim="(robust x-MP-II, its parts one at a time) what each part does",
                  ours="; ".join(f"{key}: " + ", ".join(
                      f"{seg} {1e3 * e['apex_error_m']:.2f} mm/{e['speed_error_mps']:.3f} m/s"
                      if e["apex_error_m"] is not None else f"{seg} fell"
                      for seg, e in errs.items()) for key, errs in ablation.items()),
                  comment=_ablation_comment(errors["xmp2_robust"], errors["xmp2_full_energy"],
                                    ablation)),
        ReportRow(claim="(robust x-MP-II) its first program, before any stance is measured",
                  ours=_first_angle_line(first), comment=_first_angle_comment(first)),
    ]
    return FigureResult(key="fig10", summary=summary, rows=rows, figures=["fig10.png"],
                        discussion="Schedule (open point 5 of docs/OPEN_POINTS.md): 5 s per "
                                   "terrain (≈ 20 gaits), h_des steps at the terrain changes.")


def tight(errors: dict[str, dict], fell_at: float | None) -> bool:
    """Every segment within ROBUST_APEX_TOLERANCE_M and ROBUST_SPEED_TOLERANCE_MPS (mean over
    its last TAIL_GAITS gaits), settled, and no fall (studies.segment_errors' entries)."""
    return fell_at is None and all(
        e["settle_gaits"] is not None and e["apex_error_m"] is not None
        and e["apex_error_m"] < ROBUST_APEX_TOLERANCE_M
        and e["speed_error_mps"] < ROBUST_SPEED_TOLERANCE_MPS for e in errors.values())


SEGMENTS = tuple(seg.key for seg in FIG10.segments)
ALTERNATION_FRACTION = 0.05
"""MP's τ_s 'alternates' when successive programs change sign of change by more than this
fraction of their mean."""


def _segment_at(t: float) -> str:
    return FIG10.segment_at(t).key


def _tail(rows: list[dict], key: str) -> list[dict]:
    return [r for r in rows if r["segment"] == key][-TAIL_GAITS:]


def _signed_errors(run) -> dict[str, dict]:
    """Per segment: mean signed apex-height (m) and apex-speed (m/s; the speed Fig. 10 plots)
    errors over its last TAIL_GAITS gaits."""
    rows, out = run.gait_rows(), {}
    for key in SEGMENTS:
        tail = _tail(rows, key)
        out[key] = ({"apex_m": float(np.mean([r["apex_height_m"] - r["h_des_m"] for r in tail])),
                     "speed_mps": float(np.mean([r["apex_speed_mps"] - r["xdot_des_mps"]
                                                 for r in tail]))}
                    if len(tail) == TAIL_GAITS else None)
    return out


def _breakdown_means(run) -> dict[str, dict]:
    """energy_audit.apex_energy_breakdown averaged over each segment's last TAIL_GAITS gaits (J),
    plus the speed shortfall the body_speed term implies (m/s)."""
    rows, out = energy_audit.apex_energy_breakdown(run), {}
    for key in SEGMENTS:
        tail = _tail(rows, key)
        if len(tail) < TAIL_GAITS:
            out[key] = None
            continue
        mean = {k: float(np.mean([r[k] for r in tail])) for k in energy_audit.BREAKDOWN_TERMS}
        seg = FIG10.segments[SEGMENTS.index(key)]
        M = TABLE4_ROBOT.M
        mean["implied_speed_error_mps"] = float(
            np.sqrt(max(seg.xdot_des ** 2 + 2.0 * mean["body_speed"] / M, 0.0)) - seg.xdot_des)
        mean["implied_apex_error_m"] = mean["body_height"] / (M * TABLE4_ROBOT.g)
        out[key] = mean
    return out


def _per_segment(audit: dict, fmt: str, term: str) -> str:
    return "/".join(format(audit[k][term], fmt) if audit[k] else "-" for k in SEGMENTS)


def _xmp2_comment(errs: dict, signed: dict, audit: dict) -> str:
    apex_ok = all(e["apex_error_m"] is not None and e["apex_error_m"] < APEX_TOLERANCE_M
                  for e in errs.values())
    speeds = [signed[k]["speed_mps"] for k in SEGMENTS if signed[k]]
    return ((f"The apex holds (within {1e3 * APEX_TOLERANCE_M:.0f} mm); " if apex_ok else
             "The apex misses on some ground; ")
            + f"the apex speed (the speed Fig. 10 plots) settles {min(speeds):+.3f} to "
            f"{max(speeds):+.3f} m/s off ẋ_des. Why: "
            "(45), (46) drop the leg mass m_l. Measured against (43)'s E_des (which counts "
            "the leg), the DM's energy at each liftoff is "
            f"{_per_segment(audit, '+.3f', 'lo_miss')} J off (stiff/moderate/soft, mean of "
            f"the last {TAIL_GAITS} gaits): the leg leaves the ground slower and lower than it "
            "flies at the apex, the body pays the difference in flight, and (45), (46) do not "
            "see it. Between liftoff and apex the flight PD adds "
            f"{_per_segment(audit, '.3f', 'actuator')} J and hip damping takes "
            f"{_per_segment(audit, '.3f', 'hip_damping')} J (energy books). The full-energy "
            "variant (next row) removes the first term.")


def _full_energy_comment(signed: dict, audit: dict) -> str:
    speeds = [signed[k]["speed_mps"] for k in SEGMENTS if signed[k]]
    return (f"The apex speed still settles {min(speeds):+.3f} to {max(speeds):+.3f} m/s off "
            "ẋ_des. "
            "(47) as printed aims the energy at E_des at liftoff, and there it lands: "
            f"{_per_segment(audit, '+.3f', 'lo_miss')} J off (43)'s E_des (stiff/moderate/soft, "
            f"mean of the last {TAIL_GAITS} gaits). From liftoff to apex the energy books "
            f"give: flight PD work {_per_segment(audit, '.3f', 'actuator')} J in, losses "
            f"hip damping {_per_segment(audit, '.3f', 'hip_damping')} J and leg damping "
            f"{_per_segment(audit, '.3f', 'leg_damping')} J out. At the apex the body stands "
            f"{_per_segment(audit, '+.4f', 'body_height')} J above h_des "
            "(" + "/".join(f"{1e3 * audit[k]['implied_apex_error_m']:+.1f}" if audit[k] else "-"
                           for k in SEGMENTS) + " mm) and the leg (swing, extension, its own "
            f"speed) holds {_per_segment(audit, '+.3f', 'leg_state')} J more than in (43)'s "
            "state; what is left, "
            f"{_per_segment(audit, '+.3f', 'body_speed')} J of the body's kinetic energy, is "
            "the apex-speed shortfall: "
            + "/".join(f"{audit[k]['implied_speed_error_mps']:+.3f}" if audit[k] else "-"
                       for k in SEGMENTS)
            + " m/s (measured: " + "/".join(f"{signed[k]['speed_mps']:+.3f}" if signed[k] else "-"
                                           for k in SEGMENTS)
            + " m/s; book-balance residual ≤ "
            + f"{max(abs(audit[k]['residual']) for k in SEGMENTS if audit[k]):.1e} J). "
            "With the apex "
            "held by the touchdown angle (42), the speed takes every loss after liftoff that "
            "(47), balanced at liftoff, does not book: the hip damping net of the flight PD's "
            "work, and whatever the apex's overshoot and the leg keep.")


def _raibert_comment(errs: dict, run, sm_run) -> str:
    stiff, moderate = errs[SEGMENTS[0]], errs["moderate"]
    stiff_reached = (not stiff["fell"] and stiff["speed_error_mps"] is not None
                     and stiff["speed_error_mps"] < SPEED_TOLERANCE_MPS)
    parts = []
    if stiff_reached:
        parts.append(f"Differs on stiff ground: ours reaches the speed (mean-speed error "
                     f"{stiff['speed_error_mps']:.3f} m/s < {SPEED_TOLERANCE_MPS} m/s), though "
                     f"its apex misses by {1e3 * stiff['apex_error_m']:.1f} mm (no height "
                     "control).")
    else:
        parts.append("Agrees on stiff ground: ours does not reach the speed.")
    if moderate["fell"]:
        parts.append("Agrees on moderate ground: ours falls.")
    else:
        parts.append(
            "Differs on moderate ground: ours does not fall"
            + ("" if run.fell else " (nor anywhere in the run)") + ". Why: its foot placement "
            "(6) uses the measured stance time, so the neutral point follows the longer "
            "stance of compliant ground, and its τ_s = "
            f"{RAIBERT_STANCE_TORQUE_DM} Nm was chosen energy-neutral for the DM (on stiff "
            "ground at 0.33 m, 0.8 m/s), which still nearly covers the losses on moderate "
            "ground. Whether Raibert falls is decided by the torque the paper does not state: "
            f"with the SM's energy-neutral {RAIBERT_STANCE_TORQUE_SM} Nm it "
            + (f"falls at t = {sm_run.fell_at:.2f} s, already on {_segment_at(sm_run.fell_at)} "
               "ground (next row)." if sm_run.fell else "does not fall either (next row)."))
    parts.append(f"k_x = {RAIBERT_KX} s chosen on the SM (Fig. 2); fall = body below 0.5 L or "
                 "leg angle beyond ±60° (controllers/raibert.py, open point 5 of "
                 "docs/OPEN_POINTS.md).")
    return " ".join(parts)


def _mp_diagnostics(run) -> dict[str, dict]:
    """Per segment, over its last TAIL_GAITS complete gaits: measured stance time (s) against
    MP's nominal π √(m/k), ground dissipation (32) per stance (J), stance torques (Nm)."""
    ctrl, out = run.controller, {}
    for t0, seg in zip(FIG10.start_times(), FIG10.segments, strict=True):
        gaits = [g for g in run.result.gaits
                 if t0 <= g.t_start < t0 + seg.duration and np.isfinite(g.t_lo)][-TAIL_GAITS:]
        taus = [e["tau_unsaturated"] for e in ctrl.log
                if not e.get("kept") and t0 <= e["t_lo"] < t0 + seg.duration][-TAIL_GAITS:]
        steps = np.diff(taus)
        big = np.abs(steps) > ALTERNATION_FRACTION * abs(float(np.mean(taus)))
        out[seg.key] = {
            "stance_time_s": float(np.mean([g.stance_time for g in gaits])),
            "nominal_stance_time_s": ctrl.stance_time,
            "ground_dissipation_J": float(np.mean([-(g.ground_work_normal
                                                     + g.ground_work_tangential) for g in gaits])),
            "mean_stance_torque_Nm": float(np.mean(taus)),
            "torque_alternates": bool(steps.size >= 2 and np.all(big)
                                      and np.all(steps[1:] * steps[:-1] < 0)),
        }
    return out


def _mp_comment(errs: dict, signed: dict, diag: dict) -> str:
    apex = [errs[k]["apex_error_m"] for k in SEGMENTS]
    speed = [errs[k]["speed_error_mps"] for k in SEGMENTS]
    if None in apex or None in speed:
        return "MP fell or kept too few gaits on some ground; see the numbers."
    apex_trend, speed_trend = trend(apex), trend(speed)
    agree_apex, agree_speed = apex_trend == "grows", speed_trend == "grows"
    if agree_apex and agree_speed:
        head = "Agrees: both errors grow as the ground softens."
    else:
        head = (f"Partly differs: the apex error {apex_trend} from stiff to soft ("
                + " → ".join(f"{1e3 * a:.1f}" for a in apex) + " mm"
                + (", as claimed" if agree_apex else "")
                + f"), but the mean-speed error {speed_trend} ("
                + " → ".join(f"{v:.3f}" for v in speed) + " m/s"
                + (", as claimed)." if agree_speed else ", not as claimed)."))
    ratio = "/".join(f"{diag[k]['stance_time_s'] / diag[k]['nominal_stance_time_s']:.2f}"
                     for k in SEGMENTS)
    alternates = [k for k in SEGMENTS if diag[k]["torque_alternates"]]
    return (head + " Why: MP's model is the nominal Simple Model on rigid ground. (15) sets "
            "τ_s to take the speed to ẋ_des over its stance time π√(m/k) = "
            f"{1e3 * diag[SEGMENTS[0]]['nominal_stance_time_s']:.1f} ms, but the torque acts "
            "over the whole real stance, "
            + "/".join(f"{1e3 * diag[k]['stance_time_s']:.1f}" for k in SEGMENTS)
            + f" ms (stiff/moderate/soft): {ratio} times the model's. Our reading (consistent "
            "with these numbers, not isolated by an experiment): that ratio is the effective "
            "gain of MP's one-gait speed law (gain 1 in its own model), it grows as the ground "
            "softens, and a larger gain leaves a smaller steady error for the losses the "
            "model does not know (leg mass, hip damping): "
            + "/".join(f"{signed[k]['speed_mps']:+.3f}" for k in SEGMENTS)
            + " m/s signed, at the apex"
            + (f"; on {', '.join(alternates)} ground the gain overshoots and τ_s alternates "
               "from gait to gait." if alternates else ".")
            + " The apex has no such help: (14) predicts the stance with the nominal leg on "
            "rigid ground, nothing in MP restores what the ground takes ("
            + "/".join(f"{diag[k]['ground_dissipation_J']:.3f}" for k in SEGMENTS)
            + " J per stance, (32)), and the torque (15) spends the energy on speed, so the "
            "apex sinks ("
            + "/".join(f"{1e3 * signed[k]['apex_m']:+.1f}" for k in SEGMENTS)
            + " mm signed).")


def robust_accepted(e: dict) -> bool:
    """The robust controller's acceptance on one segment: apex < 2 mm, mean speed < 0.02 m/s,
    settled within SETTLE_GAITS gaits, never fallen."""
    return bool(e["accepted"] and e["apex_error_m"] < ROBUST_APEX_TOLERANCE_M
                and e["speed_error_mps"] < ROBUST_SPEED_TOLERANCE_MPS)


def _robust_comment(errs: dict, run, audit: dict) -> str:
    ok = all(robust_accepted(e) for e in errs.values()) and not run.fell
    tau = float(np.max(np.abs(run.result.tau)))
    return (f"Acceptance (apex < {1e3 * ROBUST_APEX_TOLERANCE_M:.0f} mm, mean speed < "
            f"{ROBUST_SPEED_TOLERANCE_MPS} m/s, settled within {SETTLE_GAITS} gaits, never "
            f"fallen): {'met' if ok else 'NOT met'}; max |τ| = {tau:.3f} Nm. Its energy at "
            f"liftoff stands {_per_segment(audit, '+.3f', 'lo_miss')} J above (43)'s E_des "
            "(stiff/moderate/soft): the flight losses to the apex it books, hip damping "
            f"{_per_segment(audit, '.3f', 'hip_damping')} J net of the PD's "
            f"{_per_segment(audit, '.3f', 'actuator')} J; the apex estimate it corrects by is "
            "the flight predicted from the measured liftoff (flight PD (5) on the generated "
            "dm_terms).")


def _ablation_comment(robust: dict, full: dict, ablation: dict) -> str:
    def worst(errs, key):
        values = [e[key] for e in errs.values() if e[key] is not None]
        return max(values) if len(values) == len(errs) else float("nan")

    base = ablation["without_corrections"]
    at_liftoff = ablation["without_corrections_aim_at_liftoff"]
    return ("Largest segment error (apex mm / mean speed m/s): all parts "
            f"{1e3 * worst(robust, 'apex_error_m'):.2f}/{worst(robust, 'speed_error_mps'):.4f}; "
            + "; ".join(f"{key} {1e3 * worst(errs, 'apex_error_m'):.2f}/"
                        f"{worst(errs, 'speed_error_mps'):.4f}"
                        for key, errs in ablation.items())
            + f"; xmp2_full (the paper's algorithm with (43), (44)) "
            f"{1e3 * worst(full, 'apex_error_m'):.2f}/{worst(full, 'speed_error_mps'):.4f}. "
            "With the gait-to-gait correction on, the steady errors are the correction's: it "
            "absorbs what any one model part misses. Without it, aiming (47) at the apex "
            f"takes the mean-speed error from {worst(at_liftoff, 'speed_error_mps'):.3f} "
            f"to {worst(base, 'speed_error_mps'):.3f} m/s (the flight's hip damping net of the "
            "PD's work); the exact root of (41) and the torque's work in the prediction do "
            "not improve the uncorrected steady gait at these 6°–10° angles (the closed form "
            "(42) is within 0.35° there, and its truncation error happens to offset part of "
            "what the prediction (34) misses). We have not found a set point where the exact "
            "root measurably helps in closed loop: the band about the neutral point keeps the "
            "angles where (42) is accurate. It stays as the consistent solution of (41) with "
            "the torque's work, and as the answer where (42) has no root (|r/R| > 1).")


def _first_angle_runs() -> dict:
    """FIRST_ANGLE_CASE with the neutral first angle (the default) and with (42) for the
    nominal stance: first angle (deg), first stance time (s), apex after it (m), fall time
    (s or None), acceptance."""
    c = FIRST_ANGLE_CASE
    out = {"kg": c["kg"], "h_des": c["h_des"], "xdot_des": c["xdot_des"],
           "duration_s": c["duration"]}
    for key, on in (("neutral", True), ("closed_form", False)):
        run = studies.closed_loop("xmp2_robust", make_terrain(None, kg=c["kg"]),
                                  h_des=c["h_des"], xdot_des=c["xdot_des"],
                                  duration=c["duration"],
                                  parts=RobustParts(first_program=on))
        (e,) = studies.segment_errors(run).values()
        first = run.controller.gait_log[0] if run.controller.gait_log else None
        out[key] = {
            "first_gamma_td_deg": float(np.degrees(run.result.events_of("touchdown")[0].q[1])),
            "first_stance_time_s": float(first.stance_time) if first else None,
            "first_apex_m": next((float(g.apex_height) for g in run.result.gaits[1:]
                                  if np.isfinite(g.apex_height)), None),
            "fell_at_s": run.fell_at, "accepted": bool(e["accepted"])}
    return out


def _first_angle_line(first: dict) -> str:
    def one(label, r):
        apex = "—" if r["first_apex_m"] is None else f"{r['first_apex_m']:.4f} m"
        stance = "—" if r["first_stance_time_s"] is None else f"{r['first_stance_time_s']:.3f} s"
        fate = "no fall" if r["fell_at_s"] is None else f"fell at {r['fell_at_s']:.2f} s"
        return (f"{label}: first γ_td {r['first_gamma_td_deg']:.1f}°, first stance {stance}, "
                f"apex after it {apex}, {fate}, acceptance {'met' if r['accepted'] else 'not met'}")
    return (f"k_g {first['kg']:g}, h_des {first['h_des']} m, ẋ_des {first['xdot_des']} m/s, "
            f"{first['duration_s']:g} s: " + "; ".join(
                (one("neutral point for a 0.11 s stance (default)", first["neutral"]),
                 one("(42) for the nominal 0.5 T_n", first["closed_form"]))))


def _first_angle_comment(first: dict) -> str:
    return ("(42) with the nominal stance 0.5 T_n = 0.057 s (rigid ground) gives too small a "
            "first angle for the long stance of soft ground: the leg sweeps far behind the hip, "
            "the stance loses the apex below the leg length and the next flight is too low to "
            "swing the leg forward. The neutral point (6), (9) for the soft ground's median "
            "stance (xmp2_robust.INITIAL_STANCE_TIME_S) costs only a braked first stance on "
            "stiff ground. On the controller map (`map_xmp2`: k_g 5e4-5e5, max λ 1-3, h_des "
            "0.31-0.36 m, ẋ_des 0-1.2 m/s) it removed most of the falls, and bounding the "
            "stance torque at ẋ_des = 0 to 0.7 τ_max instead of 0.4 τ_max "
            "(xmp2_robust.LOW_SPEED_TORQUE_FRACTION) most of the rest; the map's summary "
            "counts the falls left. They are on the softest ground (k_g 5e4), where the "
            "ground takes more per stance than τ_max gives over the stance sweep, the apex "
            "falls below L and the leg can no longer swing forward (at 0.31 m the first stance "
            "sinks the foot ≈ 2 cm).")
