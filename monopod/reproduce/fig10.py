"""Fig. 10: Raibert vs MP vs x-MP-II on the DM, stiff → moderate → soft with h_des 0.32 →
0.33 → 0.34 m, ẋ_des = 0.8 m/s (schedule: reproduce/schedules.FIG10).

Required summary keys: raibert, mp, xmp2 (x-MP-II per Table 2, energies (45), (46)). Extra:
xmp2_full_energy (x-MP-II with the full energies (43), (44)) and raibert_sm_torque (Raibert
with the SM's constant torque, RAIBERT_STANCE_TORQUE_SM, to show what the DM's losses do).
"""
from __future__ import annotations

from pathlib import Path

from monopod import plotting, studies
from monopod.controllers.raibert import (RAIBERT_KX, RAIBERT_STANCE_TORQUE_DM,
                                         RAIBERT_STANCE_TORQUE_SM)
from monopod.reproduce.common import ACCEPTANCE, fmt_errors, summary_entry
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10

# summary key -> (controller name, controller options, plot label)
RUNS = {
    "raibert": ("raibert", {}, f"Raibert (k_x {RAIBERT_KX} s, τ_s {RAIBERT_STANCE_TORQUE_DM} Nm)"),
    "mp": ("mp", {}, "MP"),
    "xmp2": ("xmp2", {}, "x-MP-II, Table 2 ((45), (46))"),
    "xmp2_full_energy": ("xmp2_full", {}, "x-MP-II, full energies (43), (44)"),
    "raibert_sm_torque": ("raibert", {"stance_torque": RAIBERT_STANCE_TORQUE_SM},
                          f"Raibert, SM torque τ_s {RAIBERT_STANCE_TORQUE_SM} Nm"),
}


def run(out_dir: Path) -> FigureResult:
    runs = {key: studies.run_study(name, FIG10, **opts) for key, (name, opts, _) in RUNS.items()}
    errors = {key: studies.segment_errors(r) for key, r in runs.items()}
    fig, axes = plotting.plt.subplots(1, 2, figsize=(13, 5))
    plotting.apex_panels(list(runs.values()), axes, labels=[RUNS[k][2] for k in runs])
    for ax, (t0, seg) in ((ax, s) for ax in axes for s in zip(FIG10.start_times(), FIG10.segments)):
        ax.text(t0 + 0.1, 1.0, seg.key, transform=ax.get_xaxis_transform(), va="top", fontsize=8)
    axes[0].set_ylim(0.28, 0.36)
    axes[1].set_ylim(0.3, 1.2)
    fig.suptitle("Fig. 10 (DM): stiff → moderate → soft; h_des 0.32 → 0.33 → 0.34 m (dashed), "
                 "ẋ_des 0.8 m/s")
    plotting._save(fig, out_dir / "fig10.png")
    summary = {key: {seg: summary_entry(e) for seg, e in errs.items()}
               for key, errs in errors.items()}
    for key, r in runs.items():
        summary[key]["simulator_error"] = r.error
        summary[key]["fell_at_s"] = r.fell_at

    def line(key):
        return "; ".join(f"{seg}: {fmt_errors(e)}" for seg, e in errors[key].items())

    def verdict(key):
        return "met" if all(e["accepted"] for e in errors[key].values()) else "NOT met"

    rows = [
        ReportRow("x-MP-II follows the commands on all three terrains", line("xmp2"),
                  f"Table 2 as printed. Acceptance ({ACCEPTANCE}): {verdict('xmp2')}. The "
                  "apex holds; the speed settles ≈ 0.09 m/s low because (45), (46) drop the "
                  "0.5 kg leg: the leg leaves the ground at about half the body's speed and "
                  "≈ 4 cm lower relative to the hip, and between liftoff and apex the body "
                  "gives it ≈ 0.2 J per gait that the balance does not see (energy audit in "
                  "the issue-4 report; with m_l = 0.05 kg the same controller settles within "
                  "0.017 m/s)."),
        ReportRow("(same claim, x-MP-II with the full energies (43), (44))",
                  line("xmp2_full_energy"),
                  f"Acceptance: {verdict('xmp2_full_energy')}. The residual speed shortfall "
                  "(≈ 0.03 m/s) is the energy that (47) aims at liftoff, not at apex: the hip "
                  "damping and the PD's work between liftoff and apex are not in E_des."),
        ReportRow("Raibert fails to reach the speed on stiff ground and loses stability on "
                  "moderate ground", line("raibert"),
                  f"k_x = {RAIBERT_KX} s chosen on the SM (Fig. 2), τ_s = "
                  f"{RAIBERT_STANCE_TORQUE_DM} Nm energy-neutral for the DM on stiff ground at "
                  "(0.33 m, 0.8 m/s) (controllers/raibert.py). Fall = body below 0.5 L or "
                  "leg angle beyond ±60°."),
        ReportRow("(same claim, Raibert with the SM's torque)", line("raibert_sm_torque"),
                  f"τ_s = {RAIBERT_STANCE_TORQUE_SM} Nm compensates the SM's losses only; the "
                  "DM (hip damping, leg mass, ground losses) runs out of energy."),
        ReportRow("MP misses the goals on moderate and soft ground, increasingly", line("mp"), ""),
    ]
    return FigureResult("fig10", summary, rows, figures=["fig10.png"],
                        discussion="Schedule (open point 5): 5 s per terrain (≈ 20 gaits), "
                                   "h_des steps at the terrain changes.")
