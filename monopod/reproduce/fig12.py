"""Fig. 12: x-MP-II on terrains with permanent deformation, (20) with a(i) = max λ − 1,
β = 1, for max λ in schedules.FIG12_MAX_LAMBDAS, with set-point and terrain changes
(schedules.fig12_study)."""
from __future__ import annotations

from pathlib import Path

from monopod import plotting, studies
from monopod.reproduce.common import ACCEPTANCE, fmt_errors, summary_entry
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG12_MAX_LAMBDAS, fig12_study


def run(out_dir: Path) -> FigureResult:
    runs = {lam: studies.run_study("xmp2", fig12_study(lam)) for lam in FIG12_MAX_LAMBDAS}
    errors = {lam: studies.segment_errors(r) for lam, r in runs.items()}
    fig, axes = plotting.plt.subplots(1, 2, figsize=(12, 4.5))
    plotting.apex_panels(list(runs.values()), axes,
                         labels=[f"max λ = {lam:g}" for lam in runs])
    fig.suptitle("Fig. 12: x-MP-II on deforming terrains")
    plotting._save(fig, out_dir / "fig12.png")
    summary = {f"max_lambda_{lam:g}": {seg: summary_entry(e) for seg, e in errs.items()}
               for lam, errs in errors.items()}
    rows = []
    for lam, errs in errors.items():
        ok = all(e["accepted"] for e in errs.values())
        rows.append(ReportRow(
            f"max λ = {lam:g}: x-MP-II follows the set points and adapts to terrain changes",
            "; ".join(f"{seg}: {fmt_errors(e)}" for seg, e in errs.items()),
            f"acceptance ({ACCEPTANCE}): {'met' if ok else 'NOT met'}"))
    return FigureResult("fig12", summary, rows, figures=["fig12.png"],
                        discussion="Schedule (open point 5): schedules.fig12_study; segments "
                                   "alternate set-point and terrain changes, 4 s each.")
