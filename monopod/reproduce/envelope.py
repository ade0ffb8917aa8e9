"""The feasibility envelope of the periodic stride (monopod.ocp.envelope): for ground
stiffness × permanent deformation × apex height, the fastest and slowest forward speed at
which a stride with |τ| ≤ τ_max exists and re-simulates, and the smallest cost of transport
met on the way.

Grid: k_g of Table 3's three grounds (each with its friction), max λ in MAX_LAMBDAS (Fig. 12's
permanent deformation, 1 = none), h_des in H_DESES: 18 points, run one after the other by
monopod.ocp.envelope.envelope (plain-parameter points, so a sweep engine can take them over).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from monopod import ocp
from monopod.ocp.envelope import ENVELOPE_RESOLUTION_MPS, EnvelopePoint, envelope
from monopod.ocp.plots import new_figure, save_figure
from monopod.ocp.problem import OcpSettings
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.reproduce.runner import FigureResult, ReportRow

MAX_LAMBDAS = (1.0, 1.5, 2.0)
H_DESES = (0.32, 0.34)     # m
FIGURE = "envelope.png"
SET_POINT_MPS = 0.8        # the closed-loop reproductions' speed


def grid() -> list[EnvelopePoint]:
    """The envelope's points: Table-3 k_g (with its friction) × MAX_LAMBDAS × H_DESES."""
    return [EnvelopePoint(t.k_g, lam, h, t.mu_s, t.mu_c)
            for t in TABLE3_TERRAINS.values() for lam in MAX_LAMBDAS for h in H_DESES]


CRUDE_LIMIT_S = 30.0   # s per crude-guess solve
CRUDE_SETTINGS = OcpSettings(max_iter=300, max_wall_time_s=10.0)
"""The crude checks' solver limits: a route may take up to 10 s per solve (the slip solve,
then up to three continuation steps), so a check stays near CRUDE_LIMIT_S."""


def _crude_checks(points: list[dict]) -> list[dict]:
    """At every point with strides: the crude route (the spring-mass stride of the set point
    alone, no warm start) at the slowest, middle and fastest speed found."""
    checks = []
    for p in points:
        if p["xdot_max_mps"] is None:
            continue
        point = EnvelopePoint(p["k_g"], p["max_lambda"], p["h_des"], p["mu_s"], p["mu_c"])
        low, high = p["xdot_min_mps"], p["xdot_max_mps"]
        for xdot in (low, 0.5 * (low + high), high):
            started = time.perf_counter()
            try:
                s = ocp.solve_stride(TABLE4_ROBOT, point.terrain(), p["h_des"], xdot, "effort",
                                     "crude", CRUDE_SETTINGS)
                status, source = s.status, s.guess_source
            except ocp.OcpFailed as exc:
                status, source = exc.status, None
            elapsed = time.perf_counter() - started
            checks.append({"k_g": p["k_g"], "max_lambda": p["max_lambda"], "h_des": p["h_des"],
                           "xdot_mps": xdot, "status": status, "route": source,
                           "time_s": elapsed,
                           "success": source is not None and elapsed < CRUDE_LIMIT_S})
    return checks


def _lost_sentence(points: list[dict]) -> str:
    """Which points have no stride at all, in words."""
    lost = [p for p in points if p["xdot_max_mps"] is None]
    if not lost:
        return "Every point has strides."
    return ("No stride was found from any seed speed (the crude route, then the continuation, "
            "within the envelope's solver limits) at " + "; ".join(
                f"k_g {p['k_g']:g}, max λ {p['max_lambda']:g}, h {p['h_des']} m"
                for p in lost) + ": those points are missing from the envelope, not shown as "
            "unreachable.")


def _figure(points: list[dict], out_dir: Path) -> None:
    fig, axes = new_figure(1, len(H_DESES), (12, 4.5), sharey=True, squeeze=False)
    k_gs = sorted({p["k_g"] for p in points})
    width = 0.8 / len(MAX_LAMBDAS)
    for c, h in enumerate(H_DESES):
        ax = axes[0, c]
        for j, lam in enumerate(MAX_LAMBDAS):
            for i, k_g in enumerate(k_gs):
                p = next(p for p in points if p["k_g"] == k_g and p["max_lambda"] == lam
                         and p["h_des"] == h)
                if p["xdot_max_mps"] is None:
                    continue
                x = i - 0.4 + (j + 0.5) * width
                ax.bar(x, p["xdot_max_mps"] - p["xdot_min_mps"], width * 0.9,
                       bottom=p["xdot_min_mps"], color=f"C{j}",
                       label=f"max λ = {lam:g}" if i == 0 else None)
        ax.axhline(SET_POINT_MPS, color="0.4", lw=0.8, ls="--")
        ax.set_xticks(range(len(k_gs)), [f"k_g = {k:g}" for k in k_gs])
        ax.set_title(f"h_des = {h} m", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("forward speed with a periodic stride, |τ| ≤ τ_max (m/s)")
    axes[0, 0].legend(fontsize=8)
    save_figure(fig, out_dir / FIGURE)


def run(out_dir: Path) -> FigureResult:
    """`make reproduce FIGS=envelope`: the feasibility envelope over the grid.

    Parameters
    ----------
    out_dir : Path
        Where the figure goes.

    Returns
    -------
    FigureResult
        The summary (`points`: k_g, max_lambda, h_des, xdot_max_mps, xdot_min_mps,
        cost_of_transport_min per point), the report rows and the figure.
    """
    started = time.perf_counter()
    points = envelope(TABLE4_ROBOT, grid())
    elapsed = time.perf_counter() - started
    checks = _crude_checks(points)
    _figure(points, out_dir)
    found = [p for p in points if p["xdot_max_mps"] is not None]
    rows = [ReportRow(
        "(no paper claim) feasibility envelope: speeds with a periodic stride, |τ| ≤ τ_max",
        f"{len(found)} of {len(points)} points have strides; "
        + "; ".join(f"k_g {p['k_g']:g}, max λ {p['max_lambda']:g}, h {p['h_des']} m: "
                    + (f"{p['xdot_min_mps']:.2f}–{p['xdot_max_mps']:.2f} m/s, COT min "
                       f"{p['cost_of_transport_min']:.3f}" if p["xdot_max_mps"] is not None
                       else "none found")
                    for p in points),
        f"bisection to {ENVELOPE_RESOLUTION_MPS} m/s between the last speed with a stride and "
        f"the first without; every stride re-simulates within the defect tolerance; "
        f"{sum(p['solves'] for p in points)} solves in {elapsed:.0f} s"),
        ReportRow("(no paper claim) the crude guess across the envelope",
                  f"{sum(c['success'] for c in checks)} of {len(checks)} strides found by the "
                  f"warm-started envelope (slowest, middle, fastest speed of every point) "
                  f"solve from the spring-mass stride alone in under {CRUDE_LIMIT_S:g} s",
                  "the fastest and slowest strides sit on the envelope's boundary, where "
                  "IPOPT needs a good start most; "
                  + (", ".join(f"{c['xdot_mps']:.2f} m/s at k_g {c['k_g']:g}, max λ "
                               f"{c['max_lambda']:g}, h {c['h_des']} m ({c['status']})"
                               for c in checks if not c["success"]) or "no failure"))]
    lost: dict[str, int] = {}
    for p in points:
        for status, count in p["failure_statuses"].items():
            lost[status] = lost.get(status, 0) + count
    discussion = (
        "**Envelope.** The upper speed limit is set by the hip torque: with τ_max doubled "
        "the first speed without a stride has one (tests/monopod/test_ocp_envelope.py, "
        "moderate ground at 0.33 m). On deforming ground (max λ > 1) a stance whose "
        "optimum, replayed, recompresses is solved again with the recompressions modelled "
        "(more phases, each a new impact instance of (19)-(22)), so those speeds are kept. "
        + _lost_sentence(points) + " Failure statuses over the grid: "
        + (", ".join(f"{k} ×{v}" for k, v in sorted(lost.items())) or "none") + ".")
    summary = {"points": points, "time_s": elapsed, "crude_checks": checks,
               "crude_success_fraction": (sum(c["success"] for c in checks) / len(checks)
                                          if checks else None),
               "resolution_mps": ENVELOPE_RESOLUTION_MPS,
               "max_lambdas": list(MAX_LAMBDAS), "h_deses_m": list(H_DESES),
               "k_gs": sorted({p["k_g"] for p in points}),
               "speed_span_mps": float(np.mean([p["xdot_max_mps"] - p["xdot_min_mps"]
                                                for p in found])) if found else None}
    return FigureResult("envelope", summary, rows, discussion, [FIGURE])
