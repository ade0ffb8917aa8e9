"""The drawing of an animation: the robot to scale on its ground (body, leg with its spring
compressed, foot, the ground-force vector coloured by the friction mode), a close-up of the
ground at the foot (mm), the status text, the strip charts' cursor, and the Scene that holds a
figure's moving parts. Each view draws a Track (monopod.animate.history) frame by frame:
update(k) moves its artists to frame k; a blitting renderer redraws only those artists.

Lengths in m (the close-up in mm), forces in N.
"""
from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.transforms import offset_copy

from monopod.animate.history import Track

FRICTION_COLOURS = {"flight": "0.55", "stick": "tab:green", "slip": "tab:red"}
"""Colour of the ground-force vector (and the mode label) per friction mode."""

FOOT_COLOUR = "#0a3d91"
GROUND_COLOUR = "#b5895a"
SKY_COLOUR = "#eef4fa"
BODY_COLOUR = "#4a4a4a"
CURSOR_COLOUR = "tab:red"

DEFAULT_DPI = 80
FOLLOW_HALF_WIDTH = 0.6   # m, half the main view's width with follow=True
ZOOM_HALF_WIDTH = 0.02    # m, half the close-up's width around the foot
FORCE_ARROW_MAX = 0.2     # m, length of the largest ground-force arrow in the window

_BODY_RADIUS = 0.03    # m (drawing only: the body is a point mass M in the model)
_SPRING_COILS = 8
_SPRING_WIDTH = 0.012  # m, half the zig-zag's width
_ROD_FRACTION = 0.45   # the rigid upper leg drawn as this fraction of the free length L


def _surface(xa: float, xb: float, craters: np.ndarray, y_bottom: float) -> np.ndarray:
    """The ground polygon between xa and xb (m): the surface y = 0 with a notch of depth
    y_e over every crater (x, r, y_e) (the nearest crater covering a point decides, as in
    TerrainMemory.region), closed down to y_bottom. Returns (n, 2) vertices."""
    if len(craters):
        edges = np.concatenate([craters[:, 0] - craters[:, 1], craters[:, 0] + craters[:, 1]])
        edges = np.sort(edges[(edges > xa) & (edges < xb)])
    else:
        edges = np.zeros(0)
    bounds = np.concatenate([[xa], edges, [xb]])
    mids = 0.5 * (bounds[:-1] + bounds[1:])
    depth = np.zeros(len(mids))
    if len(craters):
        dist = np.abs(mids[:, None] - craters[None, :, 0])
        dist = np.where(dist <= craters[None, :, 1], dist, np.inf)
        nearest = np.argmin(dist, axis=1)
        inside = np.isfinite(dist[np.arange(len(mids)), nearest])
        depth[inside] = craters[nearest[inside], 2]
    xs = np.repeat(bounds, 2)[1:-1]
    ys = -np.repeat(depth, 2)
    return np.column_stack([np.concatenate([[xa], xs, [xb]]),
                            np.concatenate([[y_bottom], ys, [y_bottom]])])


def _zigzag(start: np.ndarray, end: np.ndarray, coils: int, width: float) -> np.ndarray:
    """Points of a spring drawn as a zig-zag from start to end (m)."""
    s = np.linspace(0.0, 1.0, 2 * coils + 3)
    offset = np.zeros_like(s)
    offset[2:-2] = width * np.where(np.arange(2 * coils - 1) % 2 == 0, 1.0, -1.0)
    d = end - start
    length = float(np.hypot(*d)) or 1e-12
    normal = np.array([-d[1], d[0]]) / length
    return start[None, :] + s[:, None] * d[None, :] + offset[:, None] * normal[None, :]



class RobotView:
    """The robot to scale on its ground, in one axes: body, rigid upper leg, spring, foot,
    the ground with the craters the terrain memory holds, the ground-force arrow.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw (its limits are set here, equal scales on both axes).
    track : Track
        What to draw, per frame.
    L : float
        The leg's free length (m): sizes the rigid upper leg.
    camera : numpy.ndarray or None
        None: fixed limits, world coordinates. Else the camera's x (m) per frame: the view
        shows x − camera (blit-friendly: the axes never change).
    force_scale : float
        Arrow length per ground force (m/N).
    y_top : float
        The top of the view (m).
    x_limits : tuple of float or None
        The x range (m) to show with a fixed camera; None with a moving one.
    """

    def __init__(self, ax, track: Track, L: float, camera: np.ndarray | None, force_scale: float,
                 y_top: float, x_limits: tuple[float, float] | None = None):
        self.ax, self.track, self.L, self.camera = ax, track, L, camera
        self.force_scale = force_scale
        self.y_bottom = -0.06
        ax.set_facecolor(SKY_COLOUR)
        # equal scales on both axes, with limits that fill the axes box: x from the data
        # (or the follow width), y from the ground to y_top, the shorter one widened
        box = ax.get_position()
        fig_w, fig_h = ax.figure.get_size_inches()
        ratio = (box.width * fig_w) / (box.height * fig_h)    # box width / height
        if camera is None:
            xa, xb = x_limits
        else:
            xa, xb = -FOLLOW_HALF_WIDTH, FOLLOW_HALF_WIDTH
        height = max(y_top - self.y_bottom, (xb - xa) / ratio)
        width = height * ratio
        centre = 0.5 * (xa + xb)
        ax.set_xlim(centre - 0.5 * width, centre + 0.5 * width)
        ax.set_ylim(self.y_bottom, self.y_bottom + height)
        ax.set_aspect("equal", adjustable="box")
        if camera is None:
            ax.set_xlabel("x (m)")
        else:
            ax.set_xlabel("x − x_body (m)  (the camera follows the body)")
        ax.set_ylabel("y (m)")
        self.ground = Polygon(np.zeros((3, 2)), closed=True, facecolor=GROUND_COLOUR,
                              edgecolor="#6b4a2b", lw=0.8)
        ax.add_patch(self.ground)
        self.markers = LineCollection([], colors="#6b4a2b", lw=1.2)   # every 0.1 m (follow)
        ax.add_collection(self.markers)
        self.rod, = ax.plot([], [], color=BODY_COLOUR, lw=4, solid_capstyle="round")
        self.spring, = ax.plot([], [], color="0.25", lw=1.2)
        self.body = Circle((0.0, 0.0), _BODY_RADIUS, facecolor=BODY_COLOUR, edgecolor="k")
        ax.add_patch(self.body)
        self.arrow = ax.quiver([0.0], [0.0], [0.0], [0.0], angles="xy", scale_units="xy",
                               scale=1.0, width=0.012, color=FRICTION_COLOURS["flight"])
        self.foot, = ax.plot([], [], "o", color=FOOT_COLOUR, ms=6, mec="k", mew=0.6)
        self.artists = [self.ground, self.markers, self.rod, self.spring, self.body,
                        self.arrow, self.foot]

    def _shift(self, k: int) -> float:
        return 0.0 if self.camera is None else float(self.camera[k])

    def update(self, k: int) -> None:
        """Move the robot, ground and force arrow to frame k."""
        tr = self.track
        dx = self._shift(k)
        body = tr.body[k] - [dx, 0.0]
        foot = tr.foot[k] - [dx, 0.0]
        xa, xb = self.ax.get_xlim()
        craters = tr.craters(tr.t[k])
        if len(craters):
            craters = craters[:, :3] - [dx, 0.0, 0.0]
        self.ground.set_xy(_surface(xa - 1.0, xb + 1.0, craters, self.y_bottom))
        if self.camera is not None:
            ticks = np.arange(math.floor((xa + dx) / 0.1), math.ceil((xb + dx) / 0.1) + 1) * 0.1
            self.markers.set_segments([[(x - dx, 0.0), (x - dx, -0.03)] for x in ticks])
        u = (foot - body) / max(float(np.hypot(*(foot - body))), 1e-9)
        rod_end = body + _ROD_FRACTION * self.L * u
        self.rod.set_data([body[0], rod_end[0]], [body[1], rod_end[1]])
        coil = _zigzag(rod_end, foot, _SPRING_COILS, _SPRING_WIDTH)
        self.spring.set_data(coil[:, 0], coil[:, 1])
        self.body.set_center(tuple(body))
        force = tr.force[k]
        mode = tr.friction[k]
        if mode == "flight" or not np.all(np.isfinite(force)):
            self.arrow.set_visible(False)
        else:
            self.arrow.set_visible(True)
            self.arrow.set_offsets([foot])
            self.arrow.set_UVC([force[0] * self.force_scale], [force[1] * self.force_scale])
            self.arrow.set_color(FRICTION_COLOURS[mode])
        self.foot.set_data([foot[0]], [foot[1]])


class GroundView:
    """A close-up of the ground around the foot, in mm relative to the foot's x, with a
    label giving the crater under the foot (impact instances i, depth y_e).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    track : Track
        What to draw, per frame.
    y_limits_mm : tuple of float
        The y range shown (mm).
    """

    def __init__(self, ax, track: Track, y_limits_mm: tuple[float, float]):
        self.ax, self.track = ax, track
        ax.set_facecolor(SKY_COLOUR)
        half = 1e3 * ZOOM_HALF_WIDTH
        ax.set_xlim(-half, half)
        ax.set_ylim(*y_limits_mm)
        ax.set_xlabel("x − x_ft (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title("ground at the foot", fontsize=9)
        self.ground = Polygon(np.zeros((3, 2)), closed=True, facecolor=GROUND_COLOUR,
                              edgecolor="#6b4a2b", lw=0.8)
        ax.add_patch(self.ground)
        self.leg, = ax.plot([], [], color="0.25", lw=1.5)
        self.foot, = ax.plot([], [], "o", color=FOOT_COLOUR, ms=7, mec="k", mew=0.6)
        self.label = ax.text(0.03, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)
        self.artists = [self.ground, self.leg, self.foot]
        self.slow_artists = [self.label]

    def update(self, k: int) -> None:
        """Move the ground, leg and foot to frame k and relabel the crater."""
        tr = self.track
        t = tr.t[k]
        x_ft, y_ft = tr.foot[k]
        craters = tr.craters(t)
        half = 1e3 * ZOOM_HALF_WIDTH
        if len(craters):
            local = craters[:, :3].copy()
            local[:, 0] -= x_ft
            local *= 1e3
        else:
            local = craters
        self.ground.set_xy(_surface(-2 * half, 2 * half, local, self.ax.get_ylim()[0] - 10.0))
        d = tr.body[k] - tr.foot[k]
        d = d / max(float(np.hypot(*d)), 1e-9)
        self.leg.set_data([0.0, 1e3 * 0.05 * d[0]], [1e3 * y_ft, 1e3 * (y_ft + 0.05 * d[1])])
        self.foot.set_data([0.0], [1e3 * y_ft])
        near = [c for c in craters if abs(c[0] - x_ft) <= ZOOM_HALF_WIDTH]
        if near:
            c = min(near, key=lambda c: abs(c[0] - x_ft))
            self.label.set_text(f"crater: i = {int(c[3])}, y_e = {1e3 * c[2]:.2f} mm")
        else:
            self.label.set_text("no crater here")


class StatusText:
    """The controller phase and friction mode (slow: they change at events) above the time,
    gait number and ground force (fast: every frame); with the camera following, also the
    body's x.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to write (top left).
    slow, fast : list of str
        The slow and the fast text of every frame.
    body_x : numpy.ndarray or None
        The body's x (m) per frame, shown when given (the camera follows the body).
    """

    def __init__(self, ax, slow: list[str], fast: list[str], body_x: np.ndarray | None):
        self.slow_labels, self.fast_labels, self.body_x = slow, fast, body_x
        style = {"va": "top", "fontsize": 9, "family": "monospace"}
        self.slow = ax.text(0.01, 0.97, "", transform=ax.transAxes, **style)
        below = offset_copy(ax.transAxes, fig=ax.figure, y=-2.4 * 9 * 1.2,
                            units="points")   # two lines of 9 pt text lower
        self.fast = ax.text(0.01, 0.97, "", transform=below, **style)
        self.artists = [self.fast]
        self.slow_artists = [self.slow]

    def update(self, k: int) -> None:
        """Show the texts of frame k."""
        self.slow.set_text(self.slow_labels[k])
        where = "" if self.body_x is None else f"\nx_body = {self.body_x[k]:.2f} m"
        self.fast.set_text(self.fast_labels[k] + where)


class Cursor:
    """A vertical line per strip-chart axes at the frame's time.

    Parameters
    ----------
    axes : list of matplotlib.axes.Axes
        The strip charts (time in s on x).
    times : numpy.ndarray
        The frame times (s).
    """

    def __init__(self, axes, times: np.ndarray):
        self.times = times
        self.lines = [ax.axvline(times[0], color=CURSOR_COLOUR, lw=1.2) for ax in axes]
        self.artists = list(self.lines)

    def update(self, k: int) -> None:
        """Move the lines to the time of frame k."""
        for line in self.lines:
            line.set_xdata([self.times[k], self.times[k]])


class Scene:
    """A figure, its moving parts and the frame count: what the writers render.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (an Agg canvas is attached here).
    parts : list
        The moving parts: objects with update(k), artists (redrawn every frame) and
        optionally slow_artists (texts redrawn only when they change).
    n_frames : int
        The number of frames.
    """

    def __init__(self, fig: Figure, parts: list, n_frames: int):
        self.fig, self.parts, self.n_frames = fig, parts, n_frames
        self.canvas = FigureCanvasAgg(fig)

    @property
    def artists(self) -> list:
        """The artists every frame redraws."""
        return [a for part in self.parts for a in part.artists]

    @property
    def slow_artists(self) -> list:
        """Texts that change only at events (phase, friction mode, crater): redrawn into
        the blitting background when one of them changes (text is the costly part of a
        frame: ~75 µs per glyph)."""
        return [a for part in self.parts for a in getattr(part, "slow_artists", [])]

    def update(self, k: int) -> list:
        """Move every part to frame k; returns the moving artists (every frame's and the
        slow ones)."""
        for part in self.parts:
            part.update(k)
        return self.artists + self.slow_artists
