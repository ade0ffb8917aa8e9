"""Fig. 2: the Simple Model on rigid ground, Raibert's controller vs MP (apex height and
forward speed per gait). Schedule: reproduce/schedules.FIG2."""
from __future__ import annotations

from pathlib import Path

from monopod import plotting, studies
from monopod.controllers.raibert import RAIBERT_KX, RAIBERT_STANCE_TORQUE_SM
from monopod.reproduce.common import fmt_errors, summary_entry
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG2


def run(out_dir: Path) -> FigureResult:
    runs = {name: studies.run_study(name, FIG2) for name in ("raibert", "mp")}
    errors = {name: studies.segment_errors(r)["rigid"] for name, r in runs.items()}
    fig, axes = plotting.plt.subplots(1, 2, figsize=(11, 4))
    plotting.apex_panels(list(runs.values()), axes,
                         labels=[f"Raibert (k_x {RAIBERT_KX} s, τ_s {RAIBERT_STANCE_TORQUE_SM} Nm)",
                                 "MP"])
    fig.suptitle("Fig. 2: Simple Model on rigid ground, Raibert vs MP "
                 "(set points dashed)")
    plotting._save(fig, out_dir / "fig2.png")
    seg = FIG2.segments[0]
    rows = [
        ReportRow("Raibert converges faster to the desired speed",
                  f"Raibert: {fmt_errors(errors['raibert'])}; MP: {fmt_errors(errors['mp'])}",
                  f"Raibert k_x = {RAIBERT_KX} s (the grid value with the smallest mean speed "
                  f"error over this run), τ_s = {RAIBERT_STANCE_TORQUE_SM} Nm (energy-neutral "
                  f"at the set points), both chosen on this very case (open point 5, "
                  f"controllers/raibert.py); set points {seg.h_des} m, {seg.xdot_des} m/s from "
                  f"h0 = {FIG2.h0} m, ẋ0 = {FIG2.xdot0} m/s (ours)."),
        ReportRow("MP regulates both speed and apex height; Raibert controls speed only",
                  f"apex error over the last 5 gaits: Raibert "
                  f"{_mm(errors['raibert'])}, MP {_mm(errors['mp'])}",
                  "Raibert's apex is on target only because its constant τ_s was chosen "
                  "energy-neutral at these set points; it has no apex feedback."),
    ]
    return FigureResult("fig2", {name: summary_entry(e) for name, e in errors.items()}, rows,
                        figures=["fig2.png"])


def _mm(e: dict) -> str:
    return "fell" if e["apex_error_m"] is None else f"{1e3 * e['apex_error_m']:.1f} mm"
