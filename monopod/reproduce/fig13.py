"""Fig. 13: the hip torque of x-MP-II over the Fig. 10 run and through one gait (flight PD,
slip compensation at −τ_max, then the constant stance torque)."""
from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np

from monopod import plotting
from monopod.params import TABLE4_ROBOT
from monopod.reproduce.common import study_run
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10
from monopod.studies import plural

TRANSIENT_PROGRAMS = 3
"""'The first transient gaits' of a terrain: its first programs (ours)."""


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 13 (see the module docstring).

    X-MP-II's hip torque over the Fig. 10 run and through one gait.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig13.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    r = study_run("xmp2", FIG10)
    res = r.result
    tau_max = TABLE4_ROBOT.tau_max
    max_abs = float(np.max(np.abs(res.tau)))
    # Mean |stance torque| per terrain segment, from the controller's accepted programs.
    steps = r.controller.steps
    per_segment = {}
    for t0, seg in zip(FIG10.start_times(), FIG10.segments, strict=True):
        taus = [abs(s.tau_s) for s in steps if t0 <= s.t_lo < t0 + seg.duration]
        late = taus[len(taus) // 2:]
        early = taus[:TRANSIENT_PROGRAMS]
        per_segment[seg.key] = {
            "mean_abs_stance_torque_Nm": float(np.mean(late)) if late else None,
            "first_programs_mean_abs_torque_Nm": float(np.mean(early)) if early else None,
            "saturated_programs": int(sum(t >= tau_max - 1e-9 for t in taus)),
            "saturated_program_positions": [k + 1 for k, t in enumerate(taus)
                                            if t >= tau_max - 1e-9]}
    gait = next(g for g in res.gaits if g.t_start >= FIG10.segments[0].duration / 2
                and np.isfinite(g.t_lo))
    sel = (res.t >= gait.t_start) & (res.t <= gait.t_lo)

    fig, axes = plotting.new_figure(1, 2, figsize=(13, 4.5))
    axes[0].plot(res.t, res.tau, lw=0.5)
    for t0, seg in zip(FIG10.start_times(), FIG10.segments, strict=True):
        if t0 > 0:
            axes[0].axvline(t0, color="0.4", lw=1)
        axes[0].text(t0 + 0.1, 0.99, f"{seg.key}, h_des {seg.h_des} m", fontsize=8, va="top",
                     transform=axes[0].get_xaxis_transform(),
                     bbox=dict(fc="white", ec="none", alpha=0.8))
    tt = res.t[sel] - gait.t_start
    axes[1].plot(tt, res.tau[sel], lw=1.2)
    t_td, t_lo = gait.t_td - gait.t_start, gait.t_lo - gait.t_start
    axes[1].axvline(t_td, color="0.4", lw=1)
    axes[1].text(t_td, 0.5, " touchdown", fontsize=8, transform=axes[1].get_xaxis_transform())
    axes[1].text(0.01, 0.5, "flight: PD (5)\ntowards γ_td", fontsize=8,
                 transform=axes[1].get_xaxis_transform())
    axes[1].annotate("slip compensation −τ_max", (t_td + 0.002, -tau_max), (t_td - 0.08, -3.3),
                     fontsize=8, arrowprops=dict(arrowstyle="->", lw=0.8))
    tau_s = float(res.tau[sel][-2])
    axes[1].text(t_lo, tau_s + 0.3, f"stance τ_s = {tau_s:.2f} Nm ", fontsize=8, ha="right")
    for ax in axes:
        ax.axhline(tau_max, color="r", ls=":", lw=0.8, label="±τ_max")
        ax.axhline(-tau_max, color="r", ls=":", lw=0.8)
        ax.set_ylabel("hip torque τ (Nm)")
        ax.set_ylim(-1.25 * tau_max, 1.25 * tau_max)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    axes[0].set_xlabel("time (s)")
    axes[1].set_xlabel(f"time since the liftoff that starts gait {gait.index} (s)")
    axes[0].set_title("over the Fig. 10 run (stiff → moderate → soft)", fontsize=10)
    axes[1].set_title("one gait on stiff ground", fontsize=10)
    fig.suptitle("Fig. 13: x-MP-II (Table 2) hip torque")
    plotting.save_figure(fig, out_dir / "fig13.png")

    means = [per_segment[k]["mean_abs_stance_torque_Nm"] for k in ("stiff", "moderate", "soft")]
    grows = all(a is not None and b is not None and b > a for a, b in pairwise(means))
    summary = {"max_abs_torque_Nm": max_abs, "tau_max_Nm": tau_max, "segments": per_segment}
    higher_first = [k for k, v in per_segment.items()
                    if v["first_programs_mean_abs_torque_Nm"] is not None
                    and v["mean_abs_stance_torque_Nm"] is not None
                    and v["first_programs_mean_abs_torque_Nm"] > v["mean_abs_stance_torque_Nm"]]
    saturated_where = {k: v["saturated_program_positions"] for k, v in per_segment.items()
                       if v["saturated_programs"]}
    rows = [
        ReportRow(
            claim="the torque never violates −τ_max ≤ τ ≤ τ_max",
            ours=f"max abs(τ) = {max_abs:.3f} Nm "
                 f"(τ_max = {tau_max} Nm)",
            comment="matches (the simulator saturates every torque at τ_max)"
                    if max_abs <= tau_max + 1e-9 else "differs: the limit is exceeded"),
        ReportRow(claim="the stance torque grows as the ground softens",
                  ours="mean abs(τ_s) over each segment's second half: "
                  + ", ".join(f"{k} {v['mean_abs_stance_torque_Nm']:.3f} Nm"
                              if v["mean_abs_stance_torque_Nm"] is not None else f"{k} -"
                              for k, v in per_segment.items()),
                  comment="matches (grows)" if grows else "differs: does not grow monotonically"),
        ReportRow(
            claim="higher torque, possibly saturated, in the first transient gaits of a terrain",
            ours=", ".join(f"{k}: {plural(v['saturated_programs'], 'saturated program')}"
                           for k, v in per_segment.items())
                 + f"; mean abs(τ_s) of the first {TRANSIENT_PROGRAMS} programs vs the "
                   "second half: " + ", ".join(
                       f"{k} {v['first_programs_mean_abs_torque_Nm']:.3f} vs "
                       f"{v['mean_abs_stance_torque_Nm']:.3f} Nm"
                       for k, v in per_segment.items()
                       if v["first_programs_mean_abs_torque_Nm"] is not None
                       and v["mean_abs_stance_torque_Nm"] is not None),
            comment=("matches" if len(higher_first) == len(per_segment) else
                     f"partly: higher in the first programs on {', '.join(higher_first) or 'no'} "
                     "ground")
                    + ("; saturated programs at positions " + "; ".join(
                        f"{k}: {', '.join(map(str, p))}" for k, p in saturated_where.items())
                       + " of the segment's programs" if saturated_where else
                       "; none saturated")),
    ]
    return FigureResult(key="fig13", summary=summary, rows=rows, figures=["fig13.png"])
