"""Fig. 2: the Simple Model on rigid ground, Raibert's controller vs MP (apex height and
forward speed per gait). Schedule: reproduce/schedules.FIG2."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import plotting, studies
from monopod.controllers.raibert import RAIBERT_KX, RAIBERT_STANCE_TORQUE_SM
from monopod.reproduce.common import fmt_errors, gaits, speed_settle_gaits, summary_entry
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG2
from monopod.studies import SPEED_TOLERANCE_MPS, TAIL_GAITS


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 2 (see the module docstring).

    Raibert's controller and MP on the Simple Model over schedules.FIG2.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig2.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    runs = {name: studies.run_study(name, FIG2) for name in ("raibert", "mp")}
    errors = {name: studies.segment_errors(r)["rigid"] for name, r in runs.items()}
    fig, axes = plotting.new_figure(1, 2, figsize=(11, 4))
    plotting.apex_panels(list(runs.values()), axes,
                         labels=[f"Raibert (k_x {RAIBERT_KX} s, τ_s {RAIBERT_STANCE_TORQUE_SM} Nm)",
                                 "MP"])
    fig.suptitle("Fig. 2: Simple Model on rigid ground, Raibert vs MP "
                 "(set points dashed)")
    plotting.save_figure(fig, out_dir / "fig2.png")
    seg = FIG2.segments[0]
    speed = {name: _speed_history(r) for name, r in runs.items()}
    summary = {name: {**summary_entry(e), "speed_settle_gaits": speed[name]["settle"],
                      "mean_speed_settle_gaits": speed[name]["settle_mean"],
                      "steady_speed_error_mps": speed[name]["steady"]}
               for name, e in errors.items()}
    rows = [
        ReportRow(claim="Raibert converges faster to the desired speed",
                  ours=f"Raibert: {fmt_errors(errors['raibert'])}; MP: {fmt_errors(errors['mp'])}. "
                  f"Apex speed (the speed Fig. 2 plots) alone within {SPEED_TOLERANCE_MPS} "
                  f"m/s: Raibert after {_n(speed['raibert']['settle'])}, MP after "
                  f"{_n(speed['mp']['settle'])} (mean speed: Raibert after "
                  f"{_n(speed['raibert']['settle_mean'])}, MP after "
                  f"{_n(speed['mp']['settle_mean'])}); steady apex-speed error (mean of the "
                  f"last {TAIL_GAITS} gaits): Raibert "
                  f"{speed['raibert']['steady']:+.3f} m/s, MP {speed['mp']['steady']:+.3f} m/s",
                  comment=speed_comment(speed, seg)),
        ReportRow(claim="MP regulates both speed and apex height; Raibert controls speed only",
                  ours=f"apex error over the last {TAIL_GAITS} gaits: Raibert "
                  f"{_mm(errors['raibert'])}, MP {_mm(errors['mp'])}",
                  comment="Raibert's apex is on target only because its constant τ_s was chosen "
                  "energy-neutral at these set points; it has no apex feedback."),
    ]
    return FigureResult(key="fig2", summary=summary, rows=rows, figures=["fig2.png"])


def _speed_history(run) -> dict:
    """Signed apex-speed errors per gait (m/s; the speed Fig. 2 plots), gaits to settle the
    apex speed alone and the mean speed alone (the acceptance's), the steady apex-speed
    error (mean of the last TAIL_GAITS) and its largest overshoot past the set point."""
    rows = run.gait_rows()
    e = np.array([r["apex_speed_mps"] - r["xdot_des_mps"] for r in rows])
    first_sign = np.sign(e[0]) if e.size else 0.0
    past = e[np.sign(e) == -first_sign]
    return {"errors": e, "settle": speed_settle_gaits(rows, speed="apex"),
            "settle_mean": speed_settle_gaits(rows),
            "steady": float(np.mean(e[-TAIL_GAITS:])) if e.size >= TAIL_GAITS else float("nan"),
            "overshoot": float(past[np.argmax(np.abs(past))]) if past.size else 0.0}


def speed_comment(speed: dict, seg) -> str:
    """The report's comment on "Raibert converges faster": which of the two settles its
    speed first, from `speed` (per controller, the dict of _speed_history) and the
    segment `seg` (its set points)."""
    r, m = speed["raibert"], speed["mp"]
    if r["settle"] is None or m["settle"] is None:
        verdict = "Not comparable: one of the two never settles its apex speed."
    elif r["settle"] < m["settle"]:
        verdict = "Agrees: Raibert settles its apex speed in fewer gaits."
    elif r["settle"] > m["settle"]:
        verdict = (f"Ours is the opposite: MP settles its apex speed in {_n(m['settle'])}, "
                   f"Raibert in {_n(r['settle'])}, and Raibert keeps a steady error "
                   f"{abs(r['steady']) / max(abs(m['steady']), 1e-12):.0f}× MP's.")
    else:
        verdict = "No difference in gaits to settle at this tolerance."
    return (f"{verdict} Why: MP's (15) is solved for the stance torque that takes the speed "
            "from the measured liftoff value to ẋ_des within one stance of the model, so one "
            "gait suffices up to the linearisation's error; Raibert's foot placement (7) "
            f"corrects k_x (ẋ − ẋ_des) per gait, proportionally: its apex speed overshoots to "
            f"{r['overshoot']:+.3f} m/s and settles at {r['steady']:+.3f} m/s, where the "
            "constant torque's forward push balances the correction. Raibert's rate depends "
            "on k_x, which the paper does not give. "
            f"Ours: k_x = {RAIBERT_KX} s (the grid value with the smallest mean speed error over "
            f"this run), τ_s = {RAIBERT_STANCE_TORQUE_SM} Nm (energy-neutral at the set points), "
            "both chosen on this very case (open point 5 of docs/OPEN_POINTS.md, "
            "controllers/raibert.py); set points "
            f"{seg.h_des} m, {seg.xdot_des} m/s from h0 = {FIG2.h0} m, ẋ0 = {FIG2.xdot0} m/s "
            "(ours).")


def _n(settle: int | None) -> str:
    return "never" if settle is None else gaits(settle)


def _mm(e: dict) -> str:
    return "fell" if e["apex_error_m"] is None else f"{1e3 * e['apex_error_m']:.1f} mm"
