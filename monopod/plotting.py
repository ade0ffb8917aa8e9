"""Figures of closed-loop runs, written to files only (never a window).

The figures are `matplotlib.figure.Figure` objects, not pyplot's: they need no backend and
no global state, so importing this module selects no backend for the caller.
new_figure and save_figure make and write one; plot_run: one run (apex height and speed
per gait against the set points, torque, leg angle); plot_demo: the `make demo` runs, a
column per terrain; apex_panels: the per-gait apex height and speed of several runs on
shared axes (Figs. 2, 10, 12).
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
    for t0, seg in zip(starts, run.study.segments):
        ax.hlines(getattr(seg, key), t0, t0 + seg.duration, colors="k", linestyles="--", lw=1)


def _segment_bounds(ax, run) -> None:
    for t0, seg in zip(run.study.start_times()[1:], run.study.segments[1:]):
        ax.axvline(t0, color="0.6", lw=0.8)


def apex_panels(runs, axes, labels=None) -> None:
    """Apex height (axes[0]) and apex speed (axes[1]) per gait vs time for several runs."""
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


def plot_run(run, path: Path) -> None:
    """One run: apex height and speed per gait, torque and leg angle over time."""
    res = run.result
    fig, axes = new_figure(2, 2, figsize=(11, 6.5))
    apex_panels([run], axes[0])
    axes[1, 0].plot(res.t, res.tau, lw=0.8)
    axes[1, 0].set_ylabel("hip torque τ (Nm)")
    axes[1, 1].plot(res.t, np.degrees(res.q[:, 1]), lw=0.8)
    axes[1, 1].set_ylabel("leg angle γ (deg)")
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    terrains = ", ".join(s.terrain.name for s in run.study.segments)
    fig.suptitle(f"{run.controller_name} on {terrains}")
    save_figure(fig, path)


def plot_demo(runs, path: Path) -> None:
    """The `make demo` runs: one column per terrain, the controllers overlaid (apex height,
    apex speed per gait; torque)."""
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
