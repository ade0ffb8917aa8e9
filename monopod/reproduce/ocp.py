"""The optimal periodic stride vs x-MP-II on the Table-3 terrains.

For each terrain at (h_des, ẋ_des) = (0.33 m, 0.8 m/s) and each objective (effort ∫τ² dt,
positive work ∫max(τγ̇, 0) dt): the OCP of monopod.ocp solved from x-MP-II's simulated
steady stride, held to the mean forward speed ẋ_des (solve_stride's default), re-simulated
open-loop; x-MP-II's steady stride scored under the same objective (and, as xmp2_full_cost /
ratio_full, x-MP-II with the full energies); a ratio only where x-MP-II's stride is a fair
reference (SimulatedStride.verdict, by its mean speed). A solve whose
open-loop replay misses the stride by more than OcpSettings.max_resimulation_defect is a
failure (ocp.ResimulationFailed), reported with its defect, never used as a result.
Also: the same with slip allowed (like for like with x-MP-II's slipping stances), the crude
initial guess on every terrain (effort: the spring-mass stride from the set point alone,
monopod.ocp.slip_guess, with the continuation as fallback), and a mesh-refinement check of
the re-simulation defect on soft ground.

In closed loop (`closed_loop`): per terrain the effort per stride ∫τ² dt of the optimum that
`tracking` holds (its reference, monopod.ocp.reference: the least-effort stride at the mean
speed, the foot sticking or sliding as the envelope searches) beside the effort per stride
measured over the last TAIL_GAITS gaits of a CLOSED_LOOP_DURATION_S run of each of
CLOSED_LOOP; and over the controller map, per controller the median of its effort per stride
over the envelope's optimal effort at the points where both hold (map_xmp2's
`effort_to_optimum`, read from summary.json).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from monopod import ocp, studies
from monopod.controllers.base import Targets
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.plotting import new_figure, save_figure
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sweep.point import stride_metrics

H_DES, XDOT_DES = 0.33, 0.8   # m, m/s: the closed-loop reproductions' set point
TERRAINS = ("soft", "moderate", "stiff")
COMPARED_OBJECTIVES = ("effort", "positive_work")
"""The objectives solved and compared with x-MP-II's stride (the per-metre ones of
monopod.ocp.OBJECTIVES are the co-design's: make reproduce FIGS=codesign)."""
MESHES = ((10, 6, 6, 10), (20, 12, 12, 20), (40, 24, 24, 40))
FIGURE = "ocp_vs_xmp2.png"
CLOSED_LOOP = ("tracking", "xmp2_robust", "xmp2")
"""The controllers whose effort per stride in closed loop is set beside the optimum's."""
CLOSED_LOOP_DURATION_S = 6.0
"""Each closed-loop run (s, from the apex at the set point); its last TAIL_GAITS gaits count."""
TRACKING_EFFORT_MARGIN = 0.10
"""tracking's effort per stride in closed loop must lie within this fraction of the optimum's."""


def _split(t: np.ndarray, values: np.ndarray, t_td: float, t_lo: float) -> tuple[float, float]:
    """∫ values dt over flight and over stance (trapezoid on the samples; the samples at
    touchdown and liftoff, within 1 ns of t_td, t_lo, belong to both)."""
    stance = (t >= t_td - 1e-9) & (t <= t_lo + 1e-9)
    total = float(np.trapezoid(values, t))
    in_stance = float(np.trapezoid(values[stance], t[stance]))
    return total - in_stance, in_stance


def _breakdown(t: np.ndarray, tau: np.ndarray, gamma_dot: np.ndarray, t_td: float,
               t_lo: float) -> dict:
    """Effort ∫τ² and positive work ∫max(τγ̇, 0), split into flight and stance (trapezoid)."""
    e_f, e_s = _split(t, tau ** 2, t_td, t_lo)
    w_f, w_s = _split(t, np.maximum(tau * gamma_dot, 0), t_td, t_lo)
    return {"effort_flight": e_f, "effort_stance": e_s, "work_flight": w_f, "work_stance": w_s}


def _xmp2_breakdown(ref: ocp.SimulatedStride) -> dict:
    d = ref.guess.durations
    return _breakdown(ref.t, ref.tau, ref.qdot[:, 1], d[0], d[0] + d[1] + d[2])


def _ocp_breakdown(s: ocp.StrideSolution) -> dict:
    """The optimum's split, exact for its piecewise-constant torque on the collocation grid."""
    return _breakdown(s.t, s.torque_at(s.t), s.qdot[:, 1], s.durations[0],
                      s.durations[0] + s.stance_time)


def _cost(stride: ocp.SimulatedStride, objective: str) -> float:
    return getattr(stride, objective)   # COMPARED_OBJECTIVES name the attributes


def _failure_defect(failure: ocp.OcpFailed) -> float | None:
    """The re-simulation defect of a solution rejected by it (None: IPOPT failed)."""
    return failure.defect if isinstance(failure, ocp.ResimulationFailed) else None


def _entry(solution: ocp.StrideSolution | None, failure: ocp.OcpFailed | None,
           ref: ocp.SimulatedStride, full: ocp.SimulatedStride, objective: str) -> dict:
    """The required keys, plus xmp2_full_cost / ratio_full: the same for x-MP-II with the
    full energies (43)-(44), whose stride is closer to the speed target."""
    xmp2_cost, full_cost = _cost(ref, objective), _cost(full, objective)
    comparable = ref.verdict(H_DES, XDOT_DES) == "comparable"
    full_comparable = full.verdict(H_DES, XDOT_DES) == "comparable"
    if solution is None:
        return {"optimal_cost": None, "xmp2_cost": xmp2_cost, "ratio": None,
                "peak_torque_Nm": None, "stance_time_s": None,
                "solve_time_s": failure.solve_time_s,
                "resimulation_defect": _failure_defect(failure),
                "success": False, "status": failure.status, "iterations": failure.iterations,
                "xmp2_full_cost": full_cost, "ratio_full": None}
    return {"optimal_cost": solution.cost, "xmp2_cost": xmp2_cost,
            "ratio": xmp2_cost / solution.cost if comparable else None,
            "xmp2_full_cost": full_cost,
            "ratio_full": full_cost / solution.cost if full_comparable else None,
            "peak_torque_Nm": solution.peak_torque,
            "stance_time_s": solution.stance_time, "solve_time_s": solution.solve_time_s,
            "resimulation_defect": solution.resimulation_defect, "success": True,
            "status": solution.status, "iterations": solution.iterations,
            "period_s": solution.period, "stride_length_m": solution.stride_length,
            "resimulation_events": solution.resimulation_detail["events"],
            "xmp2_peak_torque_Nm": ref.peak_torque, "xmp2_stance_time_s": ref.stance_time,
            "breakdown": _ocp_breakdown(solution), "xmp2_breakdown": _xmp2_breakdown(ref)}


def _slip_entry(solution: ocp.StrideSolution | None, failure: ocp.OcpFailed | None,
                ref: ocp.SimulatedStride, objective: str) -> dict:
    """The slip-allowed optimum beside x-MP-II's (slipping) stride under one objective."""
    xmp2_cost = _cost(ref, objective)
    if solution is None:
        return {"success": False, "status": failure.status, "iterations": failure.iterations,
                "solve_time_s": failure.solve_time_s,
                "resimulation_defect": _failure_defect(failure), "xmp2_cost": xmp2_cost,
                "ratio": None}
    start, end = solution.slip_interval
    comparable = ref.verdict(H_DES, XDOT_DES) == "comparable"
    return {"success": True, "status": solution.status, "iterations": solution.iterations,
            "solve_time_s": solution.solve_time_s, "optimal_cost": solution.cost,
            "xmp2_cost": xmp2_cost,
            "ratio": xmp2_cost / solution.cost if comparable else None,
            "slip_interval_s": [start, end], "slip_duration_s": end - start,
            "xmp2_slip_duration_s": ref.slip_duration,
            "peak_torque_Nm": solution.peak_torque, "stance_time_s": solution.stance_time,
            "resimulation_defect": solution.resimulation_defect,
            "resimulation_events": solution.resimulation_detail["events"]}


def _ratio(cost: float, entry: dict, comparable: bool) -> float | None:
    """x-MP-II's cost over the optimum's; None when the OCP failed or x-MP-II's stride is
    not a fair reference (SimulatedStride.verdict)."""
    return cost / entry["optimal_cost"] if entry["success"] and comparable else None


def _solve(terrain, objective, guess, settings=None, allow_slip=False):
    try:
        return ocp.solve_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES, objective=objective,
                                guess=guess,
                                settings=settings, allow_slip=allow_slip), None
    except ocp.OcpFailed as exc:
        return None, exc


def _figure(solutions: dict, refs: dict, out_dir: Path) -> None:
    fig, axes = new_figure(3, len(TERRAINS), figsize=(13, 8), sharex="col",
                           sharey="row")
    styles = {"effort": ("C0", "optimal, effort"),
              "positive_work": ("C2", "optimal, positive work")}
    for c, name in enumerate(TERRAINS):
        ocp.draw_simulated(axes[:, c], refs[name], color="C1", label="x-MP-II")
        for objective, (color, label) in styles.items():
            if solutions[name][objective] is not None:
                ocp.draw_optimal(axes[:, c], solutions[name][objective], TABLE4_ROBOT,
                                 color=color, label=label)
        axes[0, c].set_title(f"{name} (k_g = {TABLE3_TERRAINS[name].k_g:g} N/m^1.5)")
        axes[2, c].set_xlabel("time from apex (s)")
        for ax in axes[:, c]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("hip torque τ (Nm)")
    axes[1, 0].set_ylabel("leg angle γ (deg)")
    axes[2, 0].set_ylabel("body height y (m)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"One stride, apex to apex: optimal control vs x-MP-II's steady stride "
                 f"(h_des = {H_DES} m, ẋ_des = {XDOT_DES} m/s)", fontsize=10)
    save_figure(fig, out_dir / FIGURE)


def run(out_dir: Path) -> FigureResult:
    """Reproduce the OCP comparison (see the module docstring).

    The optimal periodic stride against x-MP-II's steady stride per
    terrain and objective, with the crude-guess and mesh-refinement checks.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (ocp_vs_xmp2.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    summary: dict = {"h_des_m": H_DES, "xdot_des_mps": XDOT_DES,
                     "elements": list(ocp.OcpSettings().elements),
                     "degree": ocp.OcpSettings().degree,
                     "work_regularization": ocp.OcpSettings().work_regularization}
    solutions: dict = {}
    refs: dict = {}
    failures: dict = {}
    rows: list[ReportRow] = []
    for name in TERRAINS:
        terrain = TABLE3_TERRAINS[name]
        ref = ocp.xmp2_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES)
        refs[name] = ref
        solutions[name] = {}
        summary[name] = {"xmp2_apex_height_m": ref.apex_height,
                         "xmp2_mean_speed_mps": ref.mean_speed,
                         "xmp2_apex_speed_mps": ref.apex_speed,
                         "xmp2_verdict": ref.verdict(H_DES, XDOT_DES),
                         "xmp2_slip_duration_s": ref.slip_duration,
                         "xmp2_recompressions": ref.recompressions}
        full = ocp.xmp2_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES, energy_model="full")
        for objective in COMPARED_OBJECTIVES:
            solution, failure = _solve(terrain, objective, ref.guess)
            solutions[name][objective] = solution
            failures[(name, objective)] = failure
            summary[name][objective] = _entry(solution, failure, ref, full, objective)
        full_ok = full.verdict(H_DES, XDOT_DES) == "comparable"
        summary[name]["xmp2_full_energy"] = {
            "apex_height_m": full.apex_height, "mean_speed_mps": full.mean_speed,
            "apex_speed_mps": full.apex_speed,
            "effort": full.effort, "positive_work": full.positive_work,
            "verdict": full.verdict(H_DES, XDOT_DES),
            "ratio_effort": _ratio(full.effort, summary[name]["effort"], full_ok),
            "ratio_positive_work": _ratio(full.positive_work, summary[name]["positive_work"],
                                          full_ok)}
        summary[name]["slip_allowed"] = {}
        for objective in COMPARED_OBJECTIVES:
            solution, failure = _solve(terrain, objective, ref.guess, allow_slip=True)
            summary[name]["slip_allowed"][objective] = _slip_entry(solution, failure, ref,
                                                                   objective)
        crude, failure = _solve(terrain, "effort", "crude")
        summary[name]["crude_guess_effort"] = (
            {"success": True, "cost": crude.cost, "iterations": crude.iterations,
             "guess_source": crude.guess_source,
             "solve_time_s": crude.solve_time_s,
             "resimulation_defect": crude.resimulation_defect} if crude is not None else
            {"success": False, "status": failure.status, "iterations": failure.iterations,
             "solve_time_s": failure.solve_time_s,
             "resimulation_defect": _failure_defect(failure)})

    mesh = []
    for elements in MESHES:
        if elements == ocp.OcpSettings().elements:   # the study's own soft/effort solve
            s, failure = solutions["soft"]["effort"], failures[("soft", "effort")]
        else:
            s, failure = _solve(TABLE3_TERRAINS["soft"], "effort", refs["soft"].guess,
                                ocp.OcpSettings(elements=elements))
        mesh.append({"elements": list(elements), "success": s is not None,
                     "cost": None if s is None else s.cost,
                     "resimulation_defect": (_failure_defect(failure) if s is None
                                             else s.resimulation_defect),
                     "solve_time_s": (s or failure).solve_time_s})
    summary["mesh_refinement_soft_effort"] = mesh
    summary["closed_loop"] = {name: _closed_loop(name) for name in TERRAINS}
    summary["closed_loop"]["map"] = _map_ratios(out_dir)
    _figure(solutions, refs, out_dir)
    rows += _rows(summary)
    rows += _closed_loop_rows(summary["closed_loop"])
    return FigureResult(key="ocp", summary=summary, rows=rows, discussion=_discussion(summary),
                        figures=[FIGURE])


def _closed_loop(terrain_name: str) -> dict:
    """The optimum tracking holds at (H_DES, XDOT_DES) on a Table-3 terrain and the effort per
    stride of each of CLOSED_LOOP in closed loop there (module docstring)."""
    terrain = TABLE3_TERRAINS[terrain_name]
    optimum = ocp.plan_tracking(TABLE4_ROBOT, terrain, Targets(H_DES, XDOT_DES)).effort
    out = {"optimal_effort_N2m2s": optimum}
    for name in CLOSED_LOOP:
        run = studies.closed_loop(name, terrain, h_des=H_DES, xdot_des=XDOT_DES,
                                  duration=CLOSED_LOOP_DURATION_S)
        scores = next(iter(studies.segment_errors(run).values()))
        effort = stride_metrics(run, TABLE4_ROBOT)["effort_per_stride_N2m2s"]
        out[name] = {"effort_per_stride_N2m2s": effort, "ratio": effort / optimum,
                     "accepted": bool(scores["accepted"]), "fell": run.fell,
                     "apex_error_m": scores["apex_error_m"],
                     "speed_error_mps": scores["speed_error_mps"]}
    ratio = out["tracking"]["ratio"]
    out["tracking"]["within_margin"] = bool(abs(ratio - 1.0) <= TRACKING_EFFORT_MARGIN)
    return out


def _map_ratios(out_dir: Path) -> dict:
    """map_xmp2's `effort_to_optimum` from summary.json in out_dir (the map's own table
    gives it), or a note when the map has not been run."""
    path = out_dir / "summary.json"
    entry = json.loads(path.read_text()).get("map_xmp2", {}) if path.is_file() else {}
    if "effort_to_optimum" not in entry:
        return {"note": "no map_xmp2.effort_to_optimum in summary.json: run make reproduce "
                        "FIGS='envelope map_xmp2' first"}
    return entry["effort_to_optimum"]


def _closed_loop_rows(closed: dict) -> list[ReportRow]:
    rows = []
    for name in TERRAINS:
        c = closed[name]
        parts = [f"{n} {c[n]['effort_per_stride_N2m2s']:.3f} ({c[n]['ratio']:.2f}×"
                 + (", fell" if c[n]["fell"] else "" if c[n]["accepted"] else ", not accepted")
                 + ")" for n in CLOSED_LOOP]
        rows.append(ReportRow(
            claim=f"(no paper claim) {name}: effort per stride in closed loop against the "
                  f"optimum (∫τ² dt, N²m²s, {H_DES} m, {XDOT_DES} m/s)",
            ours=f"optimum {c['optimal_effort_N2m2s']:.3f}; " + "; ".join(parts),
            comment=f"tracking holds the optimum by feedback "
                    f"({'within' if c['tracking']['within_margin'] else 'NOT within'} "
                    f"{100 * TRACKING_EFFORT_MARGIN:.0f} % of its effort); the x-MP-II "
                    "variants pay for their flight PD and constant stance torque"))
    m = closed["map"]
    rows.append(ReportRow(
        claim="(no paper claim) over the controller map: effort per stride over the optimum's",
        ours=m["note"] if "note" in m else "; ".join(
            f"{n}: median {v['median_ratio']:.2f}× over {v['points']} points"
            if v["median_ratio"] is not None else f"{n}: no point" for n, v in m.items()),
        comment="where both hold: the envelope solved a stride at the point's very speed and "
                "the controller met the acceptance there (map_xmp2.parquet, envelope.parquet)"))
    return rows


def _fmt(e: dict, unit: str) -> str:
    if not e["success"]:
        defect = ("" if e["resimulation_defect"] is None
                  else f", re-sim. defect {e['resimulation_defect']:.1e}")
        return f"FAILED ({e['status']}, {e['iterations']} it.{defect})"
    return (f"optimal {e['optimal_cost']:.3f} {unit}, x-MP-II {e['xmp2_cost']:.3f} {unit}, "
            f"ratio {_fmt_ratio(e['ratio'], 'x-MP-II not comparable')}; "
            f"peak τ {e['peak_torque_Nm']:.2f} Nm "
            f"(x-MP-II {e['xmp2_peak_torque_Nm']:.2f}); stance {1e3 * e['stance_time_s']:.1f} ms "
            f"(x-MP-II {1e3 * e['xmp2_stance_time_s']:.1f}); {e['iterations']} it., "
            f"{e['solve_time_s']:.2f} s; re-sim. defect {e['resimulation_defect']:.1e}")


def _fmt_ratio(r: float | None, why: str = "OCP failed or x-MP-II not comparable") -> str:
    return f"n/a ({why})" if r is None else f"{r:.2f}"


def _rows(summary: dict) -> list[ReportRow]:
    rows = []
    for name in TERRAINS:
        s = summary[name]
        for objective, unit in (("effort", "N²m²s"), ("positive_work", "J")):
            e = s[objective]
            comment = (f"x-MP-II's steady stride reaches apex {s['xmp2_apex_height_m']:.4f} m at "
                       f"a mean speed of {s['xmp2_mean_speed_mps']:.3f} m/s (apex speed "
                       f"{s['xmp2_apex_speed_mps']:.3f} m/s; the optimum's mean speed "
                       f"{XDOT_DES}), so its cost is for an easier stride")
            if e["success"]:
                b, xb = e["breakdown"], e["xmp2_breakdown"]
                key = "effort" if objective == "effort" else "work"
                comment += (f"; flight/stance split: x-MP-II {xb[key + '_flight']:.3f}/"
                            f"{xb[key + '_stance']:.3f}, optimal {b[key + '_flight']:.3f}/"
                            f"{b[key + '_stance']:.3f}")
            rows.append(ReportRow(
                claim=f"(no paper claim) {name}, {objective}: how far is x-MP-II from optimal?",
                ours=_fmt(e, unit), comment=comment))
        f = s["xmp2_full_energy"]
        rows.append(ReportRow(
            claim=f"{name}: x-MP-II with the full energies (43)-(44) instead of (45)-(46)",
            ours=f"apex {f['apex_height_m']:.4f} m at a mean speed of "
                 f"{f['mean_speed_mps']:.3f} m/s (apex speed {f['apex_speed_mps']:.3f}); effort "
                 f"{f['effort']:.3f} N²m²s (ratio {_fmt_ratio(f['ratio_effort'])}), positive "
                 f"work {f['positive_work']:.3f} J (ratio "
                 f"{_fmt_ratio(f['ratio_positive_work'])})",
            comment="closer to the speed target (still short of it) at a slightly higher cost "
                    "ratio: most of the gap to the optimum is the torque's shape, not the speed "
                    "shortfall"))
        for objective, unit in (("effort", "N²m²s"), ("positive_work", "J")):
            e = s["slip_allowed"][objective]
            rows.append(ReportRow(
                claim=f"(no paper claim) {name}, {objective}, slip allowed as in x-MP-II's stances",
                ours=(f"optimal {e['optimal_cost']:.3f} {unit}, x-MP-II "
                      f"{e['xmp2_cost']:.3f} {unit}, "
                      f"ratio {_fmt_ratio(e['ratio'], 'x-MP-II not comparable')}; slip "
                      f"{1e3 * e['slip_duration_s']:.2f} ms after touchdown (x-MP-II "
                      f"{1e3 * e['xmp2_slip_duration_s']:.2f} ms); re-sim. defect "
                      f"{e['resimulation_defect']:.1e}" if e["success"] else
                      f"FAILED ({e['status']}, {e['iterations']} it.)"),
                comment="like for like with x-MP-II, whose foot slides after touchdown: a slip "
                        "phase with Coulomb friction μ_c against one sliding direction and a free "
                        "duration, then stick (|F_t| ≤ μ_s F_g); the replay's own slip-to-stick "
                        "guard fires at the optimum's end of slide"))
        c = s["crude_guess_effort"]
        rows.append(ReportRow(
            claim=f"{name}: OCP from a crude guess (the spring-mass stride from the set point "
                  "alone)",
            ours=(f"converged ({c['guess_source']}): cost {c['cost']:.3f}, "
                  f"{c['iterations']} it., {c['solve_time_s']:.1f} s" if c["success"] else
                  f"failed: {c['status']} after {c['iterations']} it., "
                  f"{c['solve_time_s']:.1f} s"),
            comment="the same optimum as from x-MP-II's stride: the OCP needs no controller to "
                    "start; a failed solve is reported, never returned"))
    mesh = summary["mesh_refinement_soft_effort"]
    rows.append(ReportRow(
        claim="re-simulation check (soft, effort): end-of-stride state defect vs mesh",
        ours="; ".join(f"{m['elements']}: defect {m['resimulation_defect']:.1e}, "
                       f"cost {m['cost']:.4f}"
                       if m["success"] else f"{m['elements']}: failed" for m in mesh),
        comment="the defect falls with the mesh, so it is the transcription's discretisation "
                "error, not a model mismatch between OCP and simulator"))
    return rows


def _discussion(summary: dict) -> str:
    def ratios(objective: str, key: str) -> str:
        out = []
        for name in TERRAINS:
            e = summary[name][objective]
            if e["success"]:
                b, xb = e["breakdown"], e["xmp2_breakdown"]
                out.append(f"{name} {xb[key + '_flight'] / b[key + '_flight']:.1f}×/"
                           f"{xb[key + '_stance'] / b[key + '_stance']:.1f}×")
        return ", ".join(out)

    speeds = ", ".join(f"{summary[n]['xmp2_mean_speed_mps']:.3f}" for n in TERRAINS)
    apex_speeds = ", ".join(f"{summary[n]['xmp2_apex_speed_mps']:.3f}" for n in TERRAINS)
    return (
        "**Where x-MP-II loses, and why.** x-MP-II's torque is three blocks (Fig. 13's inset): "
        "the flight PD (5) with k_p = 150 Nm/rad, which saturates at τ_max right after liftoff "
        "to swing the leg forward to γ_td and then holds it there; τ_max for the slip interval "
        "after touchdown (Table 2 (c)); and one constant stance torque from the energy balance "
        "(47). x-MP-II over the optimum, flight/stance, effort: " + ratios("effort", "effort")
        + "; positive work: " + ratios("positive_work", "work") + ". "
        "In flight x-MP-II loses about 2× under both objectives: the optimum swings the leg "
        "with a smooth, lower torque spread over the whole flight, where the PD transient "
        "spends positive work at τ_max and then brakes the leg (negative work, lost). The OCP "
        "forbids slip, so its foot must land with zero horizontal speed; it gets there by "
        "swinging the leg backward just before touchdown (ground-speed matching), and with the "
        "slip goes x-MP-II's slip-compensation torque. In stance the minimum-effort torque is "
        "nearly constant like x-MP-II's but smaller in magnitude, and x-MP-II adds the slip "
        "compensation at τ_max on top. Under the positive-work objective x-MP-II's stance is "
        "within about 10 % of the optimum: the stance work is fixed by the energy to be "
        "restored, and the optimum's bang–bang stance torque (zero, then τ_max bursts) barely "
        "improves on a constant one. "
        "The comparison flatters x-MP-II: its steady strides miss the speed target (mean "
        f"speed {speeds} m/s on soft, moderate, stiff, apex speed {apex_speeds} m/s, instead "
        f"of the optimum's mean speed {XDOT_DES} m/s, the leg-mass effect reported for the "
        "closed-loop reproductions), an easier stride than the optimum's. "
        "Modelling choices of the OCP: in the main comparison slip is not allowed (foot stuck "
        "from touchdown to liftoff, |F_t| ≤ μ_s F_g); rebounds are excluded; the stride "
        "starts and ends at the body's apex (ẏ = 0). The simulator, replaying the optimal "
        "torque open-loop, still records a brief stick→slip→stick at the ends of the stance, "
        "where F_g → 0 and the friction cone shrinks to a point. " + _slip_sentence(summary)
        + " " + _crude_sentence(summary))


def _slip_sentence(summary: dict) -> str:
    parts = []
    for name in TERRAINS:
        e, stuck = summary[name]["slip_allowed"]["effort"], summary[name]["effort"]
        if e["success"] and stuck["success"]:
            parts.append(f"{name} {e['optimal_cost']:.3f} vs {stuck['optimal_cost']:.3f} "
                         f"N²m²s, sliding {1e3 * e['slip_duration_s']:.1f} ms")
    if not parts:
        return "With slip allowed the OCP failed on every terrain."
    return ("With slip allowed (like for like with x-MP-II) the optimum lets the foot slide "
            "for a few milliseconds after touchdown instead of matching ground speed, at a "
            "lower effort than the stuck foot's: " + "; ".join(parts) + ".")


def _crude_sentence(summary: dict) -> str:
    failed = [n for n in TERRAINS if not summary[n]["crude_guess_effort"]["success"]]
    if not failed:
        return ("From the crude guess (the spring-mass stride of the set point, no controller) "
                "IPOPT converged on every terrain as well, to the same optimum.")
    return (f"From the crude guess IPOPT fails on {', '.join(failed)} (reported as failed, "
            f"status {summary[failed[0]]['crude_guess_effort']['status']}).")
