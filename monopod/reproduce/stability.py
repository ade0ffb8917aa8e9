"""Stability of the x-MP-II gaits: the Floquet multipliers of the steady gait of xmp2,
xmp2_full and xmp2_robust on the Table-3 terrains at the paper's mid set point
(monopod.stability; the largest |μ| per controller and terrain goes in summary.json).

Summary: per controller, per terrain, StabilityResult.to_dict() (max_abs_multiplier,
multipliers, the steady apex, the section coordinates) or {"error": message}.
"""
from __future__ import annotations

from pathlib import Path

from monopod import stability
from monopod.params import TABLE3_TERRAINS
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.results import SimulationError

CONTROLLERS = ("xmp2", "xmp2_full", "xmp2_robust")
TERRAINS = ("stiff", "moderate", "soft")
SET_POINTS = (0.33, 0.8)  # h_des (m), ẋ_des (m/s): the paper's mid set point (Fig. 10)


def run(out_dir: Path) -> FigureResult:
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
            f"{e['apex_speed_mps']:.3f} m/s)" if "error" not in e else f"{t}: {e['error']}"
            for t, e in summary[name].items())

    def verdict(name: str) -> str:
        values = [e.get("max_abs_multiplier") for e in summary[name].values()]
        if None in values:
            return "not computed everywhere"
        return ("stable on every terrain" if max(values) < 1.0 else "NOT stable everywhere")

    labels = {"xmp2": "x-MP-II per Table 2 ((45), (46))",
              "xmp2_full": "x-MP-II with the full energies (43), (44)",
              "xmp2_robust": "robust x-MP-II (the default controller)"}
    rows = [ReportRow(f"(no paper claim) {labels[name]}: stability of the steady gait at "
                      f"{h_des} m, {xdot_des} m/s", cell(name),
                      f"{verdict(name)}; the margin is 1 − max |μ|. Section coordinates: "
                      + ", ".join(next((e["coordinates"] for e in summary[name].values()
                                        if "coordinates" in e), [])))
            for name in CONTROLLERS]
    return FigureResult(
        "stability", summary, rows,
        discussion="Floquet multipliers of the apex-to-apex return map of the closed loop, "
                   "linearised by central finite differences on the simulator "
                   "(monopod.stability, `monopod stability`): the robot's apex height and "
                   "speed, the program in force (touchdown angle, stance torque, slip "
                   "duration) and the controller's gait-to-gait memory (xmp2_robust's "
                   "integral corrections); the leg's motion at the apex is taken as slaved "
                   "to them. Each controller is linearised about the steady gait it settles "
                   "to (x-MP-II as printed settles below the speed set point).")
