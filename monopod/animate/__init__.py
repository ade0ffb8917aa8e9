"""Animations of simulated runs and of optimal strides: GIF, MP4 or one offline HTML file.

`animate_run(result, path)` draws, frame by frame, a SimResult: the robot to scale (body,
leg with its spring compressed, foot), the ground's surface with every crater as the
terrain memory holds it (depth y_e of Eq. (22), deepening at each new impact instance,
Eq. (19)), the ground-force vector (F_t, F_g) at the foot coloured by the friction mode
(flight, stick, slip), a close-up of the ground at the foot (mm), time, gait number and
the controller's phase, and strip charts (body height, forward speed, hip torque) with a
moving cursor. `animate_stride(solution, reference, path)` shows an optimal stride beside
a simulated one (x-MP-II's).

Frames are sampled every `speed / fps` seconds of simulated time (0.1× slow motion by
default: a stance lasts ~0.1 s). The package, by concern:

- `monopod.animate.history`: what a frame shows, computed from a result (frame times,
  friction modes, the craters replayed from the events, the controller's phases, Track);
- `monopod.animate.scene`: the drawing (robot, ground, close-up, status text, cursor, Scene);
- `monopod.animate.writers`: the blitted GIF (pillow), MP4 (ffmpeg of imageio-ffmpeg) and
  HTML (matplotlib's JavaScript player) writers;
- here: the two figures (run_scene, stride_scene) and animate_run, animate_stride.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m); the body (hip) is at
(x_ft − l sin γ, y_ft + l cos γ), Eq. (24); the ground surface is y = 0 and a crater's
floor y = −y_e. Times in s, forces in N, torque in Nm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from monopod.animate.history import (
    DEFAULT_FPS,
    DEFAULT_SPEED,
    PHASE_LABELS,
    Crater,
    Track,
    controller_phases,
    crater_history,
    frame_times,
    friction_mode,
    interpolate,
    stride_track,
)
from monopod.animate.scene import (
    BODY_COLOUR,
    CURSOR_COLOUR,
    DEFAULT_DPI,
    FOLLOW_HALF_WIDTH,
    FOOT_COLOUR,
    FORCE_ARROW_MAX,
    FRICTION_COLOURS,
    GROUND_COLOUR,
    SKY_COLOUR,
    ZOOM_HALF_WIDTH,
    Cursor,
    GroundView,
    RobotView,
    Scene,
    StatusText,
)
from monopod.animate.writers import check_path, render
from monopod.formats import ANIMATION_FORMATS
from monopod.params import TABLE4_ROBOT, DetailedModelParams
from monopod.terrain import CONTACT_RADIUS_M

__all__ = [
    # animations
    "animate_run", "animate_stride", "run_scene", "stride_scene", "Scene", "AnimationInfo",
    "ANIMATION_FORMATS",
    # what a frame shows
    "frame_times", "friction_mode", "Crater", "crater_history", "PHASE_LABELS",
    "controller_phases", "Track",
    # the drawing
    "FRICTION_COLOURS", "FOOT_COLOUR", "GROUND_COLOUR", "SKY_COLOUR", "BODY_COLOUR",
    "CURSOR_COLOUR", "FOLLOW_HALF_WIDTH", "ZOOM_HALF_WIDTH", "FORCE_ARROW_MAX",
    # defaults
    "DEFAULT_SPEED", "DEFAULT_FPS", "DEFAULT_DPI",
]


@dataclass(frozen=True, kw_only=True)
class AnimationInfo:
    """What an animation wrote: path, frames, fps, the simulated window t_from, t_to (s)."""

    path: Path
    frames: int
    fps: float
    t_from: float
    t_to: float


# --- a simulated run --------------------------------------------------------------------------

def _set_point_steps(ax, segments: list[dict], key: str, t_from: float, t_to: float) -> None:
    for seg in segments:
        a, b = max(seg["t_start_s"], t_from), min(seg["t_start_s"] + seg["duration_s"], t_to)
        if b > a:
            ax.hlines(seg[key], a, b, colors="k", linestyles="--", lw=1)


def run_scene(result, *, speed: float = DEFAULT_SPEED, fps: float = DEFAULT_FPS,
              t_from: float | None = None, t_to: float | None = None, follow: bool = False,
              crater_radius: float | None = None, dpi: float = DEFAULT_DPI) -> Scene:
    """The figure and moving parts of animate_run (see there), for rendering or tests."""
    if len(result.t) < 2:
        raise ValueError("result has fewer than 2 samples: nothing to animate")
    t0, t1 = float(result.t[0]), float(result.t[-1])
    t_from = t0 if t_from is None else float(t_from)
    t_to = t1 if t_to is None else float(t_to)
    if not (t0 <= t_from < t_to <= t1 + 1e-12):
        raise ValueError(f"the window [t_from, t_to] = [{t_from}, {t_to}] s must lie in the "
                         f"run's [{t0}, {t1:.6g}] s with t_from < t_to")
    radius = CONTACT_RADIUS_M if crater_radius is None else float(crater_radius)
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"crater_radius = {crater_radius!r} must be in (0, inf) m")
    times = frame_times(t_from, t_to, speed=speed, fps=fps)
    idx = np.clip(np.searchsorted(result.t, times, side="right") - 1, 0, len(result.t) - 1)
    body = interpolate(times, result.t, result.body_pos)
    q = interpolate(times, result.t, result.q)
    names = result.mode_names()
    friction = [friction_mode(names[j]) for j in idx]
    force = np.column_stack([interpolate(times, result.t, result.F_t),
                             interpolate(times, result.t, result.F_g)])
    force[[f == "flight" for f in friction]] = 0.0
    history = crater_history(result) if result.model == "DM" else []

    def craters_at(t: float) -> np.ndarray:
        rows = [(c.x, radius, c.depth_at(t), c.impacts_at(t)) for c in history if c.held_at(t)]
        return np.array(rows, float).reshape(-1, 4)

    track = Track(t=times, body=body, foot=q[:, 2:4], friction=friction, force=force,
                  craters=craters_at)
    L = float(np.max(result.q[:, 0]))
    # the samples of the window, with one on either side (a short window may fall between two)
    inside = slice(max(int(np.searchsorted(result.t, t_from)) - 1, 0),
                   int(np.searchsorted(result.t, t_to, side="right")) + 1)
    f_max = float(np.max(np.hypot(result.F_t[inside], result.F_g[inside]), initial=0.0))
    force_scale = FORCE_ARROW_MAX / f_max if f_max > 0 else 0.0

    fig = Figure(figsize=(8.0, 8.0), dpi=dpi)
    grid = fig.add_gridspec(4, 3, height_ratios=[3.0, 1.0, 1.0, 1.0], hspace=0.45, wspace=0.35,
                            left=0.09, right=0.97, top=0.91, bottom=0.07)
    main = fig.add_subplot(grid[0, :2])
    zoom = fig.add_subplot(grid[0, 2])
    strips = [fig.add_subplot(grid[1 + j, :]) for j in range(3)]
    y_top = float(np.max(result.body_pos[inside, 1])) + 0.08
    if follow:
        camera = body[:, 0].copy()
        x_limits = None
    else:
        camera = None
        xs = np.concatenate([result.body_pos[inside, 0], result.q[inside, 2]])
        x_limits = (float(xs.min()) - 0.12, float(xs.max()) + 0.12)
    robot = RobotView(main, track, L, camera, force_scale, y_top, x_limits)
    for j, (name, colour) in enumerate(FRICTION_COLOURS.items()):
        main.text(0.99, 0.97 - 0.07 * j, name, color=colour, transform=main.transAxes,
                  ha="right", va="top", fontsize=9, fontweight="bold")
    penetration = float(np.max(-result.q[inside, 3], initial=0.0))
    deepest = max(penetration, 2e-3)
    ground = GroundView(zoom, track, (-1.4e3 * deepest, 0.8e3 * deepest))

    phase_t, phase_keys = controller_phases(result)
    liftoffs = result.event_times("liftoff")
    slow, fast = [], []
    for k, t in enumerate(times):
        phase = PHASE_LABELS[phase_keys[int(np.searchsorted(phase_t, t, side="right")) - 1]]
        gait = int(np.searchsorted(liftoffs, t, side="right"))
        f = friction[k]
        slow.append(f"{phase}\nfriction: {f}")
        forces = "" if f == "flight" else f"\nF_t {force[k, 0]:+.0f} N, F_g {force[k, 1]:.0f} N"
        fast.append(f"t = {t:.3f} s   gait {gait}{forces}")
    status = StatusText(main, slow, fast, body[:, 0] if follow else None)

    segments = result.stats.get("study", {}).get("segments", [])
    sel = lambda a: a[inside]
    strips[0].plot(sel(result.t), sel(result.body_pos[:, 1]), color="0.6", lw=0.8)
    strips[1].plot(sel(result.t), sel(result.body_vel[:, 0]), color="0.6", lw=0.8)
    strips[2].plot(sel(result.t), sel(result.tau), color="tab:blue", lw=0.8)
    gaits = [g for g in result.gaits if math.isfinite(g.apex_height) and t_from <= g.t_apex <= t_to]
    strips[0].plot([g.t_apex for g in gaits], [g.apex_height for g in gaits], "o", ms=3,
                   color="tab:blue", label="apex")
    strips[1].plot([g.t_apex for g in gaits], [g.apex_speed for g in gaits], "o", ms=3,
                   color="tab:blue", label="apex")
    _set_point_steps(strips[0], segments, "h_des_m", t_from, t_to)
    _set_point_steps(strips[1], segments, "xdot_des_mps", t_from, t_to)
    for ax, label in zip(strips, ("body y (m)", "body ẋ (m/s)", "τ (Nm)"), strict=True):
        ax.set_ylabel(label, fontsize=8)
        ax.set_xlim(t_from, times[-1] if len(times) > 1 else t_to)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in strips[:2]:
        ax.tick_params(labelbottom=False)
    strips[2].set_xlabel("time (s)")
    title = result.stats.get("study", {}).get("title", f"{result.model} run")
    fig.suptitle(f"{title}\n×{speed:g} speed; strip charts: apex dots, set points dashed",
                 fontsize=9)
    return Scene(fig, [robot, ground, status, Cursor(strips, times)], len(times))


def animate_run(result, path: str | Path, *, speed: float = DEFAULT_SPEED,
                fps: float = DEFAULT_FPS, t_from: float | None = None,
                t_to: float | None = None, follow: bool = False,
                crater_radius: float | None = None, dpi: float = DEFAULT_DPI) -> AnimationInfo:
    """Animate a simulated run into path (.gif, .mp4 or .html).

    Parameters
    ----------
    result : monopod.results.SimResult
        The run (Detailed or Simple Model). Its stats["study"], when present (the CLI and
        the reproductions record it), gives the title and the set points of the strip
        charts: {"title": str, "segments": [{"t_start_s", "duration_s", "h_des_m",
        "xdot_des_mps", "terrain"}]}.
    path : str or Path
        Output file; the extension picks the format (ANIMATION_FORMATS). Any other is refused.
    speed : float
        Slow-motion factor: simulated seconds per video second (0.1 by default).
    fps : float
        Frames per video second.
    t_from, t_to : float or None
        The simulated window (s); default the whole run.
    follow : bool
        The camera follows the body (else it shows the whole window's ground, to scale).
    crater_radius : float or None
        Half the width (m) drawn for a crater; default terrain.CONTACT_RADIUS_M, that of
        SimOptions.contact_radius (a SimResult does not record the options it ran with).
    dpi : float
        Pixels per inch of the 8 × 8 in figure.

    Returns
    -------
    AnimationInfo
    """
    path = check_path(path)
    scene = run_scene(result, speed=speed, fps=fps, t_from=t_from, t_to=t_to, follow=follow,
                      crater_radius=crater_radius, dpi=dpi)
    render(scene, path, fps)
    times = scene.parts[-1].times
    return AnimationInfo(path=path, frames=scene.n_frames, fps=fps, t_from=float(times[0]),
                         t_to=float(times[-1] + speed / fps))


# --- an optimal stride beside a simulated one -------------------------------------------------

def stride_scene(solution, reference, *, robot: DetailedModelParams = TABLE4_ROBOT,
                 speed: float = DEFAULT_SPEED, fps: float = DEFAULT_FPS,
                 dpi: float = DEFAULT_DPI, reference_label: str = "x-MP-II") -> Scene:
    """The figure and moving parts of animate_stride (see there)."""
    ref_durations = reference.guess.durations
    period = max(float(np.sum(solution.durations)), float(np.sum(ref_durations)))
    times = frame_times(0.0, period, speed=speed, fps=fps)
    radius = CONTACT_RADIUS_M
    forces = np.column_stack([solution.F_t, solution.F_g])
    tracks = [stride_track(solution.t, solution.q, solution.durations, solution.y_e, times,
                            forces, radius),
              stride_track(reference.t, reference.q, ref_durations, reference.guess.y_e,
                            times, None, radius)]
    fig = Figure(figsize=(12.0, 7.0), dpi=dpi)
    grid = fig.add_gridspec(3, 4, height_ratios=[2.6, 1.0, 1.0], width_ratios=[2, 1, 2, 1],
                            hspace=0.45, wspace=0.4, left=0.06, right=0.98, top=0.92,
                            bottom=0.08)
    f_max = float(np.nanmax(np.hypot(solution.F_t, solution.F_g), initial=0.0))
    force_scale = FORCE_ARROW_MAX / f_max if f_max > 0 else 0.0
    parts = []
    names = [f"optimal ({solution.objective})", reference_label]
    durations = [solution.durations, ref_durations]
    for j, (track, name, durs) in enumerate(zip(tracks, names, durations, strict=True)):
        main, zoom = fig.add_subplot(grid[0, 2 * j]), fig.add_subplot(grid[0, 2 * j + 1])
        xs = np.concatenate([track.body[:, 0], track.foot[:, 0]])
        y_top = float(np.max(track.body[:, 1])) + 0.08
        parts.append(RobotView(main, track, robot.L, None, force_scale, y_top,
                                (float(xs.min()) - 0.1, float(xs.max()) + 0.1)))
        main.set_title(f"{name}: period {np.sum(durs):.3f} s, stance {durs[1] + durs[2]:.3f} s",
                       fontsize=9)
        deepest = max(float(np.max(-track.foot[:, 1], initial=0.0)), 2e-3)
        parts.append(GroundView(zoom, track, (-1.4e3 * deepest, 0.8e3 * deepest)))
    tau_ax, y_ax = fig.add_subplot(grid[1, :]), fig.add_subplot(grid[2, :], sharex=None)
    t_step = np.append(solution.torque_t, solution.period)
    tau_ax.step(t_step, np.append(solution.torque, solution.torque[-1]), where="post",
                label=names[0])
    tau_ax.plot(reference.t, reference.tau, label=names[1])
    y_ax.plot(times, tracks[0].body[:, 1], label=names[0])
    y_ax.plot(times, tracks[1].body[:, 1], label=names[1])
    for ax, label in ((tau_ax, "τ (Nm)"), (y_ax, "body y (m)")):
        ax.set_ylabel(label, fontsize=8)
        ax.set_xlim(0.0, period)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    y_ax.set_xlabel("time from apex (s)")
    fig.suptitle(f"{solution.terrain}: h_des = {solution.h_des} m, ẋ_des = "
                 f"{solution.xdot_des} m/s (×{speed:g} speed; a stride that ends first holds "
                 "its final apex)", fontsize=10)
    parts.append(Cursor([tau_ax, y_ax], times))
    return Scene(fig, parts, len(times))


def animate_stride(solution, reference, path: str | Path, *,
                   robot: DetailedModelParams = TABLE4_ROBOT, speed: float = DEFAULT_SPEED,
                   fps: float = DEFAULT_FPS, dpi: float = DEFAULT_DPI,
                   reference_label: str = "x-MP-II") -> AnimationInfo:
    """Animate an optimal stride beside a simulated one (x-MP-II's), apex to apex.

    Both to scale with the ground at their feet, the torque and body height below with a
    cursor. Only the optimum shows its ground force (a SimulatedStride does not carry one).

    Parameters
    ----------
    solution : StrideSolution
        The optimum (monopod.ocp): durations, t, q, F_t, F_g, torque_t, torque, y_e, …
    reference : SimulatedStride
        A stride cut from a simulation (monopod.ocp.xmp2_stride): t, q, tau and
        guess.durations, guess.y_e.
    path : str or Path
        Output file (.gif, .mp4 or .html).
    robot : DetailedModelParams
        The robot both strides ran with (its leg length L sizes the drawing).
    speed, fps, dpi : float
        As for animate_run.
    reference_label : str
        The reference stride's name on the figure.

    Returns
    -------
    AnimationInfo (t_from = 0, t_to = the longer period, s).
    """
    path = check_path(path)
    scene = stride_scene(solution, reference, robot=robot, speed=speed, fps=fps, dpi=dpi,
                         reference_label=reference_label)
    render(scene, path, fps)
    return AnimationInfo(path=path, frames=scene.n_frames, fps=fps, t_from=0.0,
                         t_to=scene.n_frames * speed / fps)
