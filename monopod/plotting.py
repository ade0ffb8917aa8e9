"""Figures of closed-loop runs, written to files only (never a window).

The figures are `matplotlib.figure.Figure` objects, not pyplot's: they need no backend and
no global state, so importing this module selects no backend for the caller.
new_figure and save_figure make and write one; run_figure: one run, from its SimResult
(apex height and speed per gait against the set points, torque, leg angle; study_record
gives the set points to record with it); plot_demo: the `make demo` runs, a column per
terrain; apex_panels: the per-gait apex height and speed of several runs on shared axes
(Figs. 2, 10, 12).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

DPI = 120
"""Resolution of every saved figure (dots per inch)."""


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float],
               **subplots_options):
    """A figure with a grid of axes, as `matplotlib.pyplot.subplots` makes it.

    Parameters
    ----------
    nrows, ncols : int
        The grid of axes.
    figsize : (float, float)
        Width and height (inches).
    **subplots_options
        Passed to `Figure.subplots` (sharex, sharey, squeeze, ...).

    Returns
    -------
    (Figure, Axes or array of Axes)
    """
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **subplots_options)


def save_figure(fig: Figure, path: Path | str) -> Path:
    """Lay out `fig` and write it to `path` (PNG at DPI), creating the folder.

    Parameters
    ----------
    fig : Figure
    path : Path or str
        The file; its suffix selects the format.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def _set_point_steps(ax, run, key: str) -> None:
    """The set point of each segment as a dashed step line (key: h_des or xdot_des)."""
    starts = run.study.start_times()
    for t0, seg in zip(starts, run.study.segments, strict=True):
        ax.hlines(getattr(seg, key), t0, t0 + seg.duration, colors="k", linestyles="--", lw=1)


def _segment_bounds(ax, run) -> None:
    for t0 in run.study.start_times()[1:]:
        ax.axvline(t0, color="0.6", lw=0.8)


def apex_panels(runs, axes, labels=None) -> None:
    """Apex height and apex speed per gait against time for several runs, with the first
    run's set points (dashed) and segment changes.

    Parameters
    ----------
    runs : list of ClosedLoopRun
    axes : pair of Axes
        Apex height (m) on axes[0], apex forward speed (m/s) on axes[1].
    labels : list of str, optional
        One per run; default the controller names. A run that fell says when.
    """
    for k, run in enumerate(runs):
        rows = run.gait_rows()
        t = [r["t_apex_s"] for r in rows]
        label = labels[k] if labels else run.controller_name
        if run.fell:
            label += f" (fell at {run.fell_at:.1f} s)"
        axes[0].plot(t, [r["apex_height_m"] for r in rows], ".-", label=label, ms=4)
        axes[1].plot(t, [r["apex_speed_mps"] for r in rows], ".-", label=label, ms=4)
    _set_point_steps(axes[0], runs[0], "h_des")
    _set_point_steps(axes[1], runs[0], "xdot_des")
    for ax in axes:
        _segment_bounds(ax, runs[0])
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("apex height (m)")
    axes[1].set_ylabel("apex forward speed (m/s)")
    axes[0].legend(fontsize=8)


def study_record(run) -> dict:
    """What a closed-loop run was asked to do, for its SimResult's stats["study"] (saved
    with it; run_figure and the animations read it): {"title", "controller", "fell_at_s"
    (the run's fall time, `studies.fall_time`, or None), "segments": [{"key", "t_start_s",
    "duration_s", "h_des_m", "xdot_des_mps", "terrain"}]}."""
    segments = [{"key": seg.key, "t_start_s": float(t0), "duration_s": float(seg.duration),
                 "h_des_m": float(seg.h_des), "xdot_des_mps": float(seg.xdot_des),
                 "terrain": seg.terrain.name}
                for t0, seg in zip(run.study.start_times(), run.study.segments, strict=True)]
    terrains = ", ".join(dict.fromkeys(s["terrain"] for s in segments))
    return {"title": f"{run.controller_name} on {terrains}", "controller": run.controller_name,
            "fell_at_s": run.fell_at, "segments": segments}


def run_figure(result) -> Figure:
    """One run (a SimResult): apex height and speed per gait against the set points
    (stats["study"], when recorded), hip torque τ (Nm) and leg angle γ (deg) over time.
    `SimResult.plot()` returns it and `monopod simulate --plot` saves it."""
    study = result.stats.get("study", {})
    fig = Figure(figsize=(11, 6.5), layout="tight")
    axes = fig.subplots(2, 2)
    gaits = [g for g in result.gaits if np.isfinite(g.apex_height)]
    # the study's fall time when the run came from a study, else the simulator's fall event
    falls = ([study["fell_at_s"]] if study.get("fell_at_s") is not None else
             [] if "fell_at_s" in study else list(result.event_times("fall")))
    label = study.get("controller", result.model)
    if falls:
        label += f" (fell at {falls[0]:.3f} s)"
    axes[0, 0].plot([g.t_apex for g in gaits], [g.apex_height for g in gaits], ".-", ms=4,
                    label=label)
    axes[0, 1].plot([g.t_apex for g in gaits], [g.apex_speed for g in gaits], ".-", ms=4,
                    label=label)
    for seg in study.get("segments", []):
        t0, t1 = seg["t_start_s"], seg["t_start_s"] + seg["duration_s"]
        axes[0, 0].hlines(seg["h_des_m"], t0, t1, colors="k", linestyles="--", lw=1)
        axes[0, 1].hlines(seg["xdot_des_mps"], t0, t1, colors="k", linestyles="--", lw=1)
        if t0 > 0:
            for ax in axes.flat:
                ax.axvline(t0, color="0.6", lw=0.8)
    axes[0, 0].set_ylabel("apex height (m)")
    axes[0, 1].set_ylabel("apex forward speed (m/s)")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].plot(result.t, result.tau, lw=0.8)
    axes[1, 0].set_ylabel("hip torque τ (Nm)")
    axes[1, 1].plot(result.t, np.degrees(result.q[:, 1]), lw=0.8)
    axes[1, 1].set_ylabel("leg angle γ (deg)")
    for ax in axes.flat:
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    fig.suptitle(study.get("title", f"{result.model} run"))
    return fig


def plot_demo(runs, path: Path) -> None:
    """The `make demo` runs: one column per terrain, the controllers overlaid (apex height,
    apex speed per gait; torque).

    Parameters
    ----------
    runs : list of ClosedLoopRun
        One-terrain runs (`studies.closed_loop`).
    path : Path
        The figure (.png).
    """
    terrains = list(dict.fromkeys(run.study.segments[0].terrain.name for run in runs))
    fig, axes = new_figure(3, len(terrains), figsize=(4.2 * len(terrains), 8), squeeze=False)
    for k, name in enumerate(terrains):
        mine = [run for run in runs if run.study.segments[0].terrain.name == name]
        apex_panels(mine, axes[:2, k])
        for run in mine:
            axes[2, k].plot(run.result.t, run.result.tau, lw=0.7, label=run.controller_name)
        axes[2, k].set_xlabel("time (s)")
        axes[2, k].set_ylabel("τ (Nm)")
        axes[2, k].grid(alpha=0.3)
        axes[0, k].set_title(name)
    names = ", ".join(dict.fromkeys(run.controller_name for run in runs))
    fig.suptitle(f"x-MP-II on the Table-3 terrains ({names}; xmp2: Table 2, xmp2_full: "
                 "energies (43), (44), xmp2_robust: the default)")
    save_figure(fig, path)
