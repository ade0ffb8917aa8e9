"""The feasibility envelope of the periodic stride (monopod.ocp.envelope): for ground
stiffness × permanent deformation × apex height, the fastest and slowest forward speed at
which a stride with |τ| ≤ τ_max exists and re-simulates, and the smallest cost of transport
met on the way.

Grid: the terrains and heights of the studies' map (monopod.reproduce.map_xmp2: its custom
terrains, Table 3's moderate friction μ_s 0.6, μ_c 0.5, damping c_a 0.2 s/m and exponent
n 1.5), K_GS × MAX_LAMBDAS × H_DESES: 27 points, run on the sweep engine (kind 'envelope',
one worker process per core), each point's speeds searched in [0, 3] m/s and then checked
from the crude guess. The table goes to envelope.parquet beside summary.json, where
monopod.ocp.Envelope.load reads it for the map's reachability.
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from monopod.ocp.envelope import CRUDE_LIMIT_S, ENVELOPE_RESOLUTION_MPS, MAX_SPEED_MPS
from monopod.plotting import new_figure, save_figure
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sweep.engine import run_sweep

K_GS = tuple(float(v) for v in np.geomspace(5e4, 5e5, 3))   # N/m^1.5
MAX_LAMBDAS = (1.0, 2.0, 3.0)
H_DESES = (0.31, 0.335, 0.36)     # m
FIGURE = "envelope.png"
TABLE = "envelope.parquet"
SET_POINT_MPS = 0.8        # the closed-loop reproductions' speed
MAP_MAX_SPEED_MPS = 1.2    # the map's fastest set point


def study() -> dict:
    """The envelope's sweep study (monopod.sweep.study_from_dict's form): custom terrains of
    K_GS × MAX_LAMBDAS (the rest Table 3's moderate ground, as the map's) × H_DESES."""
    return {"study": {"name": "envelope", "kind": "envelope"},
            "grid": {"kg": list(K_GS), "max_lambda": list(MAX_LAMBDAS),
                     "h_des": list(H_DESES)}}


def _points(table) -> list[dict]:
    """The sweep's rows as summary points (None where no stride was found)."""
    points = []
    for row in table.to_dict("records"):
        p = {"k_g": row["kg"], **{k: row[k] for k in ("max_lambda", "h_des", "mu_s", "mu_c",
                                                        "c_a", "n", "status", "error")}}
        for k in ("xdot_max_mps", "xdot_min_mps", "xdot_max_infeasible_mps",
                  "xdot_min_infeasible_mps", "cost_of_transport_min",
                  "cost_of_transport_speed_mps", "search_s"):
            value = row[k]
            p[k] = None if value is None or not math.isfinite(value) else float(value)
        p["solves"], p["failures"] = int(row["solves"] or 0), int(row["failures"] or 0)
        p["failure_statuses"] = json.loads(row["failure_statuses"] or "{}")
        p["crude_checks"] = json.loads(row["crude_checks"] or "[]")
        points.append(p)
    return points


def _lost_sentence(points: list[dict]) -> str:
    """Which points have no stride at all, in words."""
    lost = [p for p in points if p["xdot_max_mps"] is None]
    if not lost:
        return "Every point has strides."
    return ("No stride was found from any seed (at each seed speed the replay route, the "
            "held gait, the spring-mass stride; then the crude route's continuation; within "
            "the envelope's solver limits) at " + "; ".join(
                f"k_g {p['k_g']:.3g}, max λ {p['max_lambda']:g}, h {p['h_des']} m"
                for p in lost) + ": those points are missing from the envelope, not shown as "
            "unreachable.")


def _discussion(points: list[dict], elapsed: float, workers: int) -> str:
    """The report's paragraph on the envelope: how it is found, what it lost and why."""
    lost: dict[str, int] = {}
    for p in points:
        for status, count in p["failure_statuses"].items():
            lost[status] = lost.get(status, 0) + count
    deforming = [p["xdot_min_mps"] for p in points
                 if p["max_lambda"] > 1 and p["xdot_min_mps"] is not None]
    return (
        "**Envelope.** The grid is the studies' map's (k_g × max λ × h_des with Table 3's "
        "moderate friction and damping), so the map marks a set point unreachable where "
        "monopod.ocp.Envelope.contains says so (None off the grid and at a node where no "
        "stride was found: not found is not proven absent). The upper speed limit "
        "is set by the hip torque: with τ_max doubled the first speed without a stride has "
        "one (tests/ocp/test_envelope.py). On deforming ground (max λ > 1) a stance "
        "whose optimum, replayed, recompresses is solved again with the recompressions "
        "modelled (more phases, each a new impact instance of (19)-(22)); on stiff deforming "
        "ground the single-impact stance has no solution at all (the leg mass rings on the "
        "ground), so the first stride there comes from the same ground without permanent "
        "deformation, replayed on it and cut at all its recompressions (the replay route: "
        "4-5 per stance at k_g 5e5; modelled with fewer, the stance has no solution), or from "
        "xmp2_robust's own held gait cut at its events. "
        "Crater memory: a stride advancing less than the 5 mm contact radius would be solved "
        "in its own crater; on this grid it did not come into play: a stride at zero apex "
        "speed still advances 1-4 cm (zero apex speed, not zero mean speed); the slowest "
        "stride found on deforming ground is "
        + (f"{min(deforming):.2f} m/s" if deforming else "none") + ". "
        + _lost_sentence(points) + f" The sweep took {elapsed:.0f} s on {workers} worker "
        f"processes ({'within' if elapsed < 600 else 'over'} the 10-minute target; the cores "
        "may be shared with other jobs). Failure statuses over the grid: "
        + (", ".join(f"{k} ×{v}" for k, v in sorted(lost.items())) or "none")
        + " (a failure past the boundary is expected; Maximum_WallTime_Exceeded is a solve "
        "cut short by its wall-time backstop, not a proof that no stride exists).")


def _figure(points: list[dict], out_dir: Path) -> None:
    fig, axes = new_figure(1, len(H_DESES), figsize=(13, 4.5), sharey=True, squeeze=False)
    width = 0.8 / len(MAX_LAMBDAS)
    for c, h in enumerate(H_DESES):
        ax = axes[0, c]
        for j, lam in enumerate(MAX_LAMBDAS):
            for i, k_g in enumerate(K_GS):
                p = next(p for p in points if math.isclose(p["k_g"], k_g)
                         and p["max_lambda"] == lam and p["h_des"] == h)
                x = i - 0.4 + (j + 0.5) * width
                if p["xdot_max_mps"] is None:
                    ax.plot(x, 0.05, "x", color=f"C{j}")
                    continue
                ax.bar(x, max(p["xdot_max_mps"] - p["xdot_min_mps"], 0.02), width * 0.9,
                       bottom=p["xdot_min_mps"], color=f"C{j}",
                       label=f"max λ = {lam:g}" if i == 0 else None)
        ax.axhline(SET_POINT_MPS, color="0.4", lw=0.8, ls="--")
        ax.axhspan(0, MAP_MAX_SPEED_MPS, color="0.9", zorder=-1)
        ax.set_xticks(range(len(K_GS)), [f"k_g = {k:.3g}" for k in K_GS])
        ax.set_title(f"h_des = {h} m (x: no stride found; grey: the map's speeds)",
                     fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("forward speed with a periodic stride, |τ| ≤ τ_max (m/s)")
    axes[0, 0].legend(fontsize=8)
    save_figure(fig, out_dir / FIGURE)


def run(out_dir: Path) -> FigureResult:
    """`make reproduce FIGS=envelope`: the feasibility envelope over the grid, on the sweep
    engine; envelope.parquet (the sweep's rows) and envelope.png into out_dir.

    Parameters
    ----------
    out_dir : Path
        Where the figure and the table go.

    Returns
    -------
    FigureResult
        The summary (`points`: k_g, max_lambda, h_des, xdot_max_mps, xdot_min_mps,
        cost_of_transport_min and the search's details per point; the crude checks), the
        report rows and the figure.
    """
    with tempfile.TemporaryDirectory(prefix="envelope-") as folder:
        outcome = run_sweep(study(), folder, progress=False,
                            log=lambda line: print(line, flush=True))
        shutil.copy(Path(folder) / "results.parquet", out_dir / TABLE)
    elapsed = outcome.run_s
    points = _points(outcome.table)
    checks = [{"k_g": p["k_g"], "max_lambda": p["max_lambda"], "h_des": p["h_des"], **c}
              for p in points for c in p["crude_checks"]]
    _figure(points, out_dir)
    found = [p for p in points if p["xdot_max_mps"] is not None]
    solved = sum(c["success"] for c in checks)
    rows = [ReportRow(
        claim="(no paper claim) feasibility envelope: speeds with a periodic stride, |τ| ≤ τ_max",
        ours=f"{len(found)} of {len(points)} points have strides; "
        + "; ".join(f"k_g {p['k_g']:.3g}, max λ {p['max_lambda']:g}, h {p['h_des']} m: "
                    + (f"{p['xdot_min_mps']:.2f}–{p['xdot_max_mps']:.2f} m/s"
                       + (f", COT min {p['cost_of_transport_min']:.3f}"
                          if p["cost_of_transport_min"] is not None else "")
                       if p["xdot_max_mps"] is not None else "none found")
                    for p in points),
        comment=f"speeds searched in [0, {MAX_SPEED_MPS:g}] m/s, bisection to "
        f"{ENVELOPE_RESOLUTION_MPS} m/s between the last speed with a stride and the first "
        f"without; every stride re-simulates within the defect tolerance; "
        f"{sum(p['solves'] for p in points)} solves, the sweep (with the crude checks) "
        f"{elapsed:.0f} s on {outcome.workers} worker processes"),
        ReportRow(claim="(no paper claim) the crude guess across the envelope",
                  ours=f"{solved} of {len(checks)} strides found by the warm-started envelope "
                  f"(slowest, middle, fastest speed of every point) solve from the "
                  f"spring-mass stride alone in under {CRUDE_LIMIT_S:g} s",
                  comment="the fastest and slowest strides sit on the envelope's boundary, where "
                  "IPOPT needs a good start most; "
                  + (", ".join(f"{c['xdot_mps']:.2f} m/s at k_g {c['k_g']:.3g}, max λ "
                               f"{c['max_lambda']:g}, h {c['h_des']} m ({c['status']}, "
                               f"{c['time_s']:.0f} s)"
                               for c in checks if not c["success"]) or "no failure"))]
    discussion = _discussion(points, elapsed, outcome.workers)
    summary = {"points": points, "time_s": elapsed, "crude_checks": checks,
               "crude_success_fraction": solved / len(checks) if checks else None,
               "resolution_mps": ENVELOPE_RESOLUTION_MPS, "max_speed_searched_mps": MAX_SPEED_MPS,
               "max_lambdas": list(MAX_LAMBDAS), "h_deses_m": list(H_DESES),
               "k_gs": list(K_GS), "table": TABLE, "workers": outcome.workers,
               "speed_span_mps": float(np.mean([p["xdot_max_mps"] - p["xdot_min_mps"]
                                                for p in found])) if found else None}
    return FigureResult(key="envelope", summary=summary, rows=rows, discussion=discussion,
                        figures=[FIGURE])
