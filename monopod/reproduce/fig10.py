"""Fig. 10: Raibert vs MP vs x-MP-II on the DM, stiff → moderate → soft with h_des 0.32 →
0.33 → 0.34 m, ẋ_des = 0.8 m/s (schedule: reproduce/schedules.FIG10)."""
from __future__ import annotations

from pathlib import Path

from monopod import plotting, studies
from monopod.reproduce.common import ACCEPTANCE, fmt_errors, summary_entry
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10

CONTROLLERS = ("raibert", "mp", "xmp2")


def run(out_dir: Path) -> FigureResult:
    runs = {name: studies.run_study(name, FIG10) for name in CONTROLLERS}
    errors = {name: studies.segment_errors(r) for name, r in runs.items()}
    fig, axes = plotting.plt.subplots(1, 2, figsize=(12, 4.5))
    plotting.apex_panels(list(runs.values()), axes)
    fig.suptitle("Fig. 10: stiff → moderate → soft; h_des 0.32 → 0.33 → 0.34 m, ẋ_des 0.8 m/s")
    plotting._save(fig, out_dir / "fig10.png")
    summary = {name: {seg: summary_entry(e) for seg, e in errs.items()}
               for name, errs in errors.items()}
    for name, r in runs.items():
        summary[name]["simulator_error"] = r.error

    def line(name):
        return "; ".join(f"{seg}: {fmt_errors(e)}" for seg, e in errors[name].items())

    x_ok = all(e["accepted"] for e in errors["xmp2"].values())
    rows = [
        ReportRow("x-MP-II follows the commands on all three terrains", line("xmp2"),
                  f"acceptance ({ACCEPTANCE}): {'met' if x_ok else 'NOT met'}"),
        ReportRow("Raibert fails to reach the speed on stiff ground and loses stability on "
                  "moderate ground", line("raibert"),
                  "fall = body below 0.5 L or |γ| > 60°"),
        ReportRow("MP misses the goals on moderate and soft ground, increasingly", line("mp"), ""),
    ]
    return FigureResult("fig10", summary, rows, figures=["fig10.png"],
                        discussion="Schedule (open point 5): 5 s per terrain (≈ 20 gaits), "
                                   "h_des steps at the terrain changes.")
