"""Figures of optimal strides beside simulated ones (files only, never a window).

matplotlib (~0.4 s to import) is imported by the functions that draw, not at module import,
so that `import monopod` stays light for users who never plot.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod.functions import load
from monopod.params import TABLE4_ROBOT, DetailedModelParams

# (the solutions and strides drawn here are duck-typed: StrideSolution.plot draws through
# this module, which therefore imports neither monopod.ocp.solution nor .guesses)


def body_height(q: np.ndarray, qdot: np.ndarray, robot: DetailedModelParams) -> np.ndarray:
    """Body (hip) height y (m) of each row of q, from the generated dm_points (Eq. (25)).

    Parameters
    ----------
    q, qdot : numpy.ndarray
        Samples (n × 4) of (l, γ, x_ft, y_ft) (m, rad, m, m) and their rates.
    robot : DetailedModelParams
        The robot.

    Returns
    -------
    numpy.ndarray
        n heights (m).
    """
    points = load("dm_points").map(len(q))
    return np.asarray(points(q.T, qdot.T, robot.vector())[0])[1]


def draw_optimal(axes, solution, robot: DetailedModelParams, **style) -> None:
    """An optimal stride on three axes against time from the apex (s).

    Parameters
    ----------
    axes : sequence of 3 matplotlib Axes
        Hip torque (Nm, piecewise constant), leg angle (deg), body height (m).
    solution : StrideSolution
        The stride.
    robot : DetailedModelParams
        The robot (for the body height).
    **style
        matplotlib line keywords.
    """
    t_step = np.append(solution.torque_t, solution.period)
    axes[0].step(t_step, np.append(solution.torque, solution.torque[-1]), where="post", **style)
    axes[1].plot(solution.t, np.degrees(solution.q[:, 1]), **style)
    axes[2].plot(solution.t, body_height(solution.q, solution.qdot, robot), **style)


def draw_simulated(axes, stride, **style) -> None:
    """A simulated stride on the three axes of draw_optimal.

    Parameters
    ----------
    axes : sequence of 3 matplotlib Axes
        As for draw_optimal.
    stride : SimulatedStride
        The stride.
    **style
        matplotlib line keywords.
    """
    axes[0].plot(stride.t, stride.tau, **style)
    axes[1].plot(stride.t, np.degrees(stride.q[:, 1]), **style)
    axes[2].plot(stride.t, stride.body_pos[:, 1], **style)


def stride_figure(solution, reference=None, *, robot: DetailedModelParams = TABLE4_ROBOT,
                  reference_label: str = "x-MP-II"):
    """Torque, leg angle and body height over one stride, the optimum beside a reference.

    Parameters
    ----------
    solution : StrideSolution
        The optimal stride.
    reference : SimulatedStride, optional
        A simulated stride to draw beside it (e.g. `xmp2_stride`'s).
    robot : DetailedModelParams
        The robot (Table 4 by default).
    reference_label : str
        The reference's legend label.

    Returns
    -------
    matplotlib.figure.Figure
        The figure `monopod optimize --plot` saves.
    """
    from monopod.plotting import new_figure  # lazy: see the module docstring
    fig, axes = new_figure(3, 1, figsize=(7, 7.5), sharex=True)
    draw_optimal(axes, solution, robot, label=f"optimal ({solution.objective})")
    if reference is not None:
        draw_simulated(axes, reference, label=reference_label)
    edges = np.cumsum(solution.durations)[:-1]
    for ax in axes:
        for e in edges:
            ax.axvline(e, color="0.7", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("hip torque τ (Nm)")
    axes[1].set_ylabel("leg angle γ (deg)")
    axes[2].set_ylabel("body height y (m)")
    axes[2].set_xlabel("time from apex (s)")
    axes[0].set_title(f"{solution.terrain}: h_des = {solution.h_des} m, "
                      f"ẋ_des = {solution.xdot_des} m/s (grey: touchdown, max. "
                      "compression, liftoff of the optimum)", fontsize=9)
    return fig


def plot_comparison(solution, reference, robot: DetailedModelParams, path: str | Path, *,
                    reference_label: str = "x-MP-II") -> None:
    """Save `stride_figure` to `path` (.png).

    Parameters
    ----------
    solution : StrideSolution
        The optimal stride.
    reference : SimulatedStride or None
        A simulated stride to draw beside it, if any.
    robot : DetailedModelParams
        The robot.
    path : str or Path
        The image file (.png).
    reference_label : str
        The reference's legend label.
    """
    from monopod.plotting import save_figure  # lazy: see the module docstring
    save_figure(stride_figure(solution, reference, robot=robot, reference_label=reference_label),
                path)
