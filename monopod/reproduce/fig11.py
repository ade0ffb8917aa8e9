"""Fig. 11: friction force and leg angle through one gait of the MP controller on the DM
(moderate ground, h_des = 0.33 m, ẋ_des = 0.8 m/s; a gait after 2 s of running)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import plotting, studies
from monopod.params import MODERATE
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.results import MODE_CODE

NEARLY_MONOTONIC = 0.95
"""'Nearly monotonic': at least this fraction of the stance samples with γ̇ ≤ 0 (ours)."""
SLIP_MODES = (MODE_CODE["compression_slip"], MODE_CODE["restitution_slip"])


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 11 (see the module docstring).

    The friction force and leg angle through one MP gait on moderate ground.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig11.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    r = studies.closed_loop("mp", MODERATE, h_des=0.33, xdot_des=0.8, duration=3.0)
    res = r.result
    gait = next(g for g in res.gaits if g.t_start >= 2.0 and np.isfinite(g.t_lo))
    sel = (res.t >= gait.t_start) & (res.t <= gait.t_lo)
    t, Ft, gamma, mode = res.t[sel], res.F_t[sel], res.q[sel, 1], res.mode[sel]
    stance = (t >= gait.t_td) & (t <= gait.t_lo)
    slip = np.isin(mode, SLIP_MODES) & stance
    ts = t[stance]
    dt = np.diff(ts)
    slip_time = float(np.sum(dt[slip[stance][:-1]]))
    first_third = ts[0] + (ts[-1] - ts[0]) / 3
    last_third = ts[-1] - (ts[-1] - ts[0]) / 3
    slip_t = t[slip]
    early = float(np.sum(slip_t <= first_third)) > 0
    late = float(np.sum(slip_t >= last_third)) > 0
    middle = float(np.sum((slip_t > first_third) & (slip_t < last_third))) > 0
    gdot = np.diff(gamma[stance])
    monotonic = float(np.mean(gdot <= 0)) if gdot.size else float("nan")

    tt = t - gait.t_start
    Fg = res.F_g[sel]
    fig, axes = plotting.new_figure(2, 1, figsize=(8, 6.5), sharex=True)
    axes[0].plot(tt, Ft, lw=1.2, label="friction force F_t")
    axes[0].plot(tt[slip], Ft[slip], "r.", ms=3, label="slipping (|F_t| = μ_c F_g)")
    axes[0].plot(tt, MODERATE.mu_s * Fg, "k:", lw=0.8, label="± μ_s F_g (stick limit)")
    axes[0].plot(tt, -MODERATE.mu_s * Fg, "k:", lw=0.8)
    f_max = float(np.max(np.abs(Ft))) if Ft.size else 1.0
    axes[0].set_ylim(-1.8 * f_max, 1.8 * f_max)  # the stick limit leaves the axes mid-stance
    axes[0].set_ylabel("friction force F_t (N)")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].plot(tt, np.degrees(gamma), lw=1.2)
    axes[1].set_ylabel("leg angle γ (deg)")
    axes[1].set_xlabel("time since the previous liftoff (s)")
    for ax in axes:
        for t_ev, name in ((gait.t_td, "touchdown"), (gait.t_lo, "liftoff")):
            ax.axvline(t_ev - gait.t_start, color="0.5", lw=0.8)
            ax.text(t_ev - gait.t_start, 0.98, f" {name}", transform=ax.get_xaxis_transform(),
                    fontsize=8, va="top", ha="right" if name == "liftoff" else "left")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig. 11: one MP gait (gait {gait.index}) on moderate ground, "
                 "h_des 0.33 m, ẋ_des 0.8 m/s")
    plotting.save_figure(fig, out_dir / "fig11.png")

    summary = {"gait_index": gait.index, "stance_time_s": gait.stance_time,
               "slip_time_s": slip_time, "slip_after_touchdown": early,
               "slip_before_liftoff": late, "slip_mid_stance": middle,
               "stance_gamma_nonincreasing_fraction": monotonic,
               "max_abs_friction_N": float(np.max(np.abs(Ft[stance]))) if stance.any() else None}
    rows = [
        ReportRow(
            claim="short slips just after touchdown and just before liftoff",
            ours=f"slip after touchdown: {early}, before liftoff: {late}, mid-stance: {middle}; "
                 f"{1e3 * slip_time:.1f} ms of {1e3 * gait.stance_time:.1f} ms stance",
            comment="matches" if (early and late and not middle) else
                    "differs: " + ", ".join(w for w, bad in (
                        ("no slip just after touchdown", not early),
                        ("no slip just before liftoff", not late),
                        ("the foot also slips mid-stance", middle)) if bad)
                    + " (slip = the simulator's slip modes; early/late = first/last third of the "
                      "stance)"),
        ReportRow(claim="leg angle nearly monotonic in stance",
                  ours=f"{100 * monotonic:.0f}% of stance samples with γ̇ ≤ 0",
                  comment="matches" if monotonic >= NEARLY_MONOTONIC else
                  f"differs: fewer than {100 * NEARLY_MONOTONIC:.0f}% of the samples decrease"),
    ]
    return FigureResult(key="fig11", summary=summary, rows=rows, figures=["fig11.png"])
