"""Fig. 7: two stance cases of the two-body system of Fig. 5 — successive recompressions
without liftoff of the lower body, and rebounds (the lower body lifts off while the system
CoM keeps moving down; the CoM lifts off much later).

Case A is the Fig. 6 drop. Case B (ours; the paper does not give its parameters) drops the
same system from 2 cm onto a stiffer ground, k_g = 1e7 N/m, same a, β, c_a.
"""
from __future__ import annotations

from pathlib import Path

from monopod import plotting
from monopod.params import FIG6_GROUND
from monopod.reproduce.fig6 import B_LEG, K_LEG, LEG, LOWER_MASS, OPTIONS, UPPER_MASS
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sim import UpperBody, simulate_drop

CASES = {"recompressions": (0.01, FIG6_GROUND),
         "rebounds": (0.02, FIG6_GROUND.with_(k_g=1.0e7, name="fig7 stiff"))}


def _case(height, ground) -> tuple:
    r = simulate_drop(LOWER_MASS, height, ground, 1.0, options=OPTIONS,
                      upper=UpperBody(UPPER_MASS, K_LEG, B_LEG, LEG))
    td, lo = r.event_times("touchdown")[0], r.event_times("liftoff")[0]
    rebounds = r.event_times("rebound")
    return r, {"height_m": height, "k_g": ground.k_g, "touchdown_s": float(td),
               "liftoff_s": float(lo), "stance_time_s": float(lo - td),
               "recompressions": len(r.events_of("recompression")),
               "rebounds": len(rebounds),
               "first_rebound_s": float(rebounds[0]) if len(rebounds) else None,
               "residual_depth_m": r.point.y_e}


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 7 (see the module docstring).

    The two stance cases of the two-body system (recompressions, rebounds).

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig7.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    runs = {k: _case(*v) for k, v in CASES.items()}
    fig, axes = plotting.new_figure(2, 2, figsize=(11, 6), sharex="col")
    for col, (name, (r, s)) in enumerate(runs.items()):
        window = (r.t >= s["touchdown_s"] - 0.005) & (r.t <= s["liftoff_s"] + 0.01)
        axes[0, col].plot(r.t[window], r.F_g[window])
        axes[0, col].set_ylabel("F_g (N)")
        axes[0, col].set_title(f"{name}: {s['recompressions']} recompressions, "
                               f"{s['rebounds']} rebounds")
        axes[1, col].plot(r.t[window], 1e3 * r.y[window], label="lower body (contact point)")
        axes[1, col].plot(r.t[window], r.ydot_com[window] * 1e2, label="CoM velocity (cm/s)")
        axes[1, col].axhline(0, color="k", lw=0.5)
        axes[1, col].set_xlabel("t (s)")
        axes[1, col].set_ylabel("mm | cm/s")
        axes[1, col].legend(fontsize=8)
    fig.suptitle("Fig. 7: stances with recompressions and with rebounds")
    plotting.save_figure(fig, out_dir / "fig7.png")
    a, b = runs["recompressions"][1], runs["rebounds"][1]
    summary = {"recompression_case": a, "rebound_case": b}
    rows = [
        ReportRow(claim="A stance with successive recompressions without liftoff",
                  ours=f"{a['recompressions']} recompressions, {a['rebounds']} rebounds, one "
                  f"contact of {1e3 * a['stance_time_s']:.1f} ms", comment="matches qualitatively"),
        ReportRow(
            claim="A rebound: the lower body lifts off, the system CoM lifts off much later",
            ours=f"first rebound {1e3 * (b['first_rebound_s'] - b['touchdown_s']):.1f} ms "
                 f"after touchdown, {b['rebounds']} rebounds, CoM liftoff at "
                 f"{1e3 * b['stance_time_s']:.1f} ms; the foot lands back in its crater "
                 f"(one terrain point, {b['recompressions']} recompressions)",
            comment="case parameters are ours (k_g = 1e7 N/m, 2 cm drop): the paper's are not "
                    "given"),
    ]
    return FigureResult(key="fig7", summary=summary, rows=rows, figures=["fig7.png"])
