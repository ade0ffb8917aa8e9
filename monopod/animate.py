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
default: a stance lasts ~0.1 s). Every frame is blitted: the static parts of the figure
(axes, ticks, the strip-chart traces) are drawn once, each frame restores them and draws
only the moving artists. GIF goes through pillow (PillowWriter), MP4 through matplotlib's
FFMpegWriter with the ffmpeg binary the imageio-ffmpeg package ships, HTML through the
HTMLWriter of `FuncAnimation.to_jshtml` (one file with the frames embedded and the
JavaScript player, plays offline). Each writer is given the blitted canvas as it is.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m); the body (hip) is at
(x_ft − l sin γ, y_ft + l cos γ), Eq. (24); the ground surface is y = 0 and a crater's
floor y = −y_e. Times in s, forces in N, torque in Nm.
"""
from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import imageio_ffmpeg
import matplotlib
import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.transforms import offset_copy
from PIL import Image

from monopod.params import TABLE4_ROBOT, DetailedModelParams
from monopod.sim import SimOptions

FORMATS = (".gif", ".mp4", ".html")
"""Output formats, by file extension."""

FRICTION_COLOURS = {"flight": "0.55", "stick": "tab:green", "slip": "tab:red"}
"""Colour of the ground-force vector (and the mode label) per friction mode."""

FOOT_COLOUR = "#0a3d91"
GROUND_COLOUR = "#b5895a"
SKY_COLOUR = "#eef4fa"
BODY_COLOUR = "#4a4a4a"
CURSOR_COLOUR = "tab:red"

DEFAULT_SPEED = 0.1    # slow-motion factor: video seconds per simulated second is 1 / speed
DEFAULT_FPS = 30.0     # frames per video second
DEFAULT_DPI = 80
FOLLOW_HALF_WIDTH = 0.6   # m, half the main view's width with follow=True
ZOOM_HALF_WIDTH = 0.02    # m, half the close-up's width around the foot
FORCE_ARROW_MAX = 0.2     # m, length of the largest ground-force arrow in the window

_BODY_RADIUS = 0.03    # m (drawing only: the body is a point mass M in the model)
_SPRING_COILS = 8
_SPRING_WIDTH = 0.012  # m, half the zig-zag's width
_ROD_FRACTION = 0.45   # the rigid upper leg drawn as this fraction of the free length L


def friction_mode(name: str) -> str:
    """'flight', 'stick' or 'slip' of a SimResult mode name (monopod.results.MODES; the
    Simple Model's revolute foot, 'sm_stance', does not slip: 'stick')."""
    if name == "flight":
        return "flight"
    return "slip" if name.endswith("_slip") else "stick"


def frame_times(t_from: float, t_to: float, speed: float = DEFAULT_SPEED,
                fps: float = DEFAULT_FPS) -> np.ndarray:
    """Simulated times (s) of the frames of the window [t_from, t_to).

    The video lasts (t_to − t_from) / speed seconds at `fps` frames per second, so it has
    floor((t_to − t_from) / speed · fps) frames (at least 1), spaced speed / fps apart.

    Parameters
    ----------
    t_from, t_to : float
        The window (s), t_to > t_from.
    speed : float
        Slow-motion factor (simulated seconds per video second), > 0.
    fps : float
        Frames per video second, > 0.

    Returns
    -------
    numpy.ndarray of the frame times (s).
    """
    for name, value in (("speed", speed), ("fps", fps)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} must be in (0, inf)")
    if not (math.isfinite(t_from) and math.isfinite(t_to) and t_to > t_from):
        raise ValueError(f"the time window [{t_from!r}, {t_to!r}] s must have t_to > t_from")
    n = max(1, int(math.floor((t_to - t_from) / speed * fps + 1e-9)))
    return t_from + np.arange(n) * (speed / fps)


# --- the terrain memory, replayed from the events -------------------------------------------

@dataclass
class Crater:
    """One terrain point of the memory over time (monopod.terrain.TerrainPoint): x (m) of
    its first impact, created at t_start (s), forgotten at t_end (s; inf if the memory in
    force at the end of the run still holds it). From times[k] (s) on it has residual depth
    depths[k] (y_e, m) and impacts[k] impact instances (i)."""

    x: float
    t_start: float
    t_end: float = math.inf
    times: list = field(default_factory=list)
    depths: list = field(default_factory=list)
    impacts: list = field(default_factory=list)

    def step(self, t: float, *, y_e: float | None = None, i: int | None = None) -> None:
        """From time t (s) on: residual depth y_e (m) and/or impact count i (unchanged if None)."""
        self.times.append(t)
        self.depths.append(self.depths[-1] if y_e is None else float(y_e))
        self.impacts.append(self.impacts[-1] if i is None else int(i))

    def _index(self, t: float) -> int:
        return int(np.searchsorted(self.times, t, side="right")) - 1

    def depth_at(self, t: float) -> float:
        """Residual depth y_e (m) at time t (s); 0 outside [t_start, t_end)."""
        k = self._index(t)
        return self.depths[k] if (k >= 0 and t < self.t_end) else 0.0

    def impacts_at(self, t: float) -> int:
        """Impact instances i so far at time t (s); 0 before the first."""
        k = self._index(t)
        return self.impacts[k] if k >= 0 else 0

    def held_at(self, t: float) -> bool:
        """True while the terrain memory holds this crater."""
        return self.t_start <= t < self.t_end


def crater_history(result) -> list[Crater]:
    """Every crater of a Detailed-Model run with its depth over time, from the events.

    It replays the simulator's memory rules (monopod/terrain.py): a touchdown with impact
    instance i = 1 makes a crater at the touchdown's x; i > 1 continues the crater the foot
    is in the hole of, else the nearest crater with i − 1 impacts; a recompression starts
    instance i; a maximum compression sets y_e (Eq. (22)). A terrain change replaces the
    memory at once in flight outside a hole, else at the next foot-off or touchdown (as the
    simulator does): the old craters end there.

    Parameters
    ----------
    result : monopod.results.SimResult

    Returns
    -------
    list of Crater, in the order they were made.
    """
    craters: list[Crater] = []
    memory: list[Crater] = []
    current = hole = None
    in_contact = pending_reset = False

    def reset(t: float) -> None:
        nonlocal memory, pending_reset
        for crater in memory:
            crater.t_end = t
        memory, pending_reset = [], False

    for e in result.events:
        if e.kind == "terrain_change":
            if not in_contact and hole is None:
                reset(e.t)
            else:
                pending_reset = True
        elif e.kind == "touchdown" and "i" in e.info:
            if pending_reset:
                reset(e.t)
            i, x = int(e.info["i"]), float(e.info["x"])
            if i == 1:
                current = Crater(x=x, t_start=e.t, times=[e.t], depths=[0.0], impacts=[0])
                craters.append(current)
                memory.append(current)
            elif hole is not None:
                current = hole
            else:
                candidates = [c for c in memory if c.impacts[-1] == i - 1] or memory
                current = min(candidates, key=lambda c: abs(c.x - x))
            current.step(e.t, i=i)
            hole, in_contact = None, True
        elif e.kind == "recompression" and current is not None:
            current.step(e.t, i=int(e.info["i"]))
        elif e.kind == "max_compression" and current is not None:
            current.step(e.t, y_e=float(e.info["y_e"]))
        elif e.kind == "foot_off" and current is not None:
            in_contact = False
            if pending_reset:
                reset(e.t)
            hole = current if e.q[3] < 0.0 else None
        elif e.kind == "hole_cleared":
            hole = None
    return craters


# --- the controller's phase and the gait number ---------------------------------------------

PHASE_LABELS = {
    "flight_pd": "flight: PD (5) to the touchdown angle",
    "slip_torque": "stance: slip-compensation torque",
    "stance_torque": "stance: constant torque τ_s",
    "rebound": "rebound flight: stance torque held",
}


def controller_phases(result) -> tuple[np.ndarray, list[str]]:
    """The controller's phase over time, from the events: (start times (s), PHASE_LABELS
    keys). Flight PD from t = 0 and from every liftoff to the next touchdown; the
    slip-compensation torque from that touchdown to the program switch (if the program
    has one); then the stance torque; after a rebound (a foot-off with the CoM moving
    down) the stance torque stays on. A liftoff is taken as accepted by the controller:
    the events do not record a rejection."""
    times, keys = [0.0], ["flight_pd"]
    events = result.events
    for k, e in enumerate(events):
        if e.kind == "touchdown" and keys[-1] == "flight_pd":
            nxt = [f.kind for f in events[k + 1:] if f.kind in ("program_switch", "foot_off")]
            times.append(e.t)
            keys.append("slip_torque" if nxt[:1] == ["program_switch"] else "stance_torque")
        elif e.kind == "program_switch":
            times.append(e.t)
            keys.append("stance_torque")
        elif e.kind == "foot_off":
            times.append(e.t)
            keys.append("flight_pd" if e.info.get("liftoff", True) else "rebound")
    return np.array(times), keys


# --- drawing --------------------------------------------------------------------------------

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


@dataclass
class Track:
    """What the robot views draw, per frame: t (s), body (n, 2) and foot (n, 2) positions
    (m), friction mode names, ground force (n, 2) = (F_t, F_g) (N, NaN
    where unknown), craters: t (s) -> array (k, 4) of (x (m), radius (m), y_e (m), impact
    instances i) of the craters the terrain memory holds at t."""

    t: np.ndarray
    body: np.ndarray
    foot: np.ndarray
    friction: list
    force: np.ndarray
    craters: object


def _interp(times: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of the columns of values (n,) or (n, k) at times."""
    if values.ndim == 1:
        return np.interp(times, t, values)
    return np.column_stack([np.interp(times, t, values[:, j]) for j in range(values.shape[1])])


class _RobotView:
    """The robot to scale on its ground, in one axes; camera: None (fixed limits, world
    coordinates) or an array of camera x positions per frame (the view then shows
    x − camera, blit-friendly: the axes never change)."""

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


class _GroundView:
    """A close-up of the ground around the foot, in mm relative to the foot's x."""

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


class _StatusText:
    """The controller phase and friction mode (slow: they change at events) above the time,
    gait number and ground force (fast: every frame); with the camera following, also the
    body's x."""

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
        self.slow.set_text(self.slow_labels[k])
        where = "" if self.body_x is None else f"\nx_body = {self.body_x[k]:.2f} m"
        self.fast.set_text(self.fast_labels[k] + where)


class _Cursor:
    """A vertical line per strip-chart axes at the frame's time."""

    def __init__(self, axes, times: np.ndarray):
        self.times = times
        self.lines = [ax.axvline(times[0], color=CURSOR_COLOUR, lw=1.2) for ax in axes]
        self.artists = list(self.lines)

    def update(self, k: int) -> None:
        for line in self.lines:
            line.set_xdata([self.times[k], self.times[k]])


class _Scene:
    """A figure, its moving parts (views with update(k) and artists) and the frame count."""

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
        for part in self.parts:
            part.update(k)
        return self.artists + self.slow_artists


# --- writers that take the blitted canvas as it is --------------------------------------------

def _canvas_image(fig: Figure) -> Image.Image:
    w, h = fig.canvas.get_width_height()
    return Image.frombuffer("RGBA", (w, h), fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)


def _palette_for(frame: Image.Image) -> Image.Image:
    """A 256-colour palette image for every frame of an animation: made from its first frame
    and swatches of the colours that appear later (the friction modes), so that mapping a
    frame onto it costs ~1.5 ms where an adaptive palette per frame costs ~23 ms."""
    swatches = [tuple(int(255 * c) for c in matplotlib.colors.to_rgb(colour))
                for colour in (*FRICTION_COLOURS.values(), FOOT_COLOUR, GROUND_COLOUR,
                               SKY_COLOUR, BODY_COLOUR, CURSOR_COLOUR, "tab:blue", "tab:orange")]
    source = Image.new("RGB", (frame.width, frame.height + 8 * len(swatches)))
    source.paste(frame, (0, 0))
    for j, rgb in enumerate(swatches):
        source.paste(rgb, (0, frame.height + 8 * j, frame.width, frame.height + 8 * (j + 1)))
    return source.quantize(256, method=Image.Quantize.MEDIANCUT)


class _PalettedFrames:
    """Grabs the canvas as the caller blitted it, in the colours of one palette."""

    _palette: Image.Image | None = None

    def paletted_frame(self) -> Image.Image:
        frame = _canvas_image(self.fig).convert("RGB")
        if self._palette is None:
            self._palette = _palette_for(frame)
        return frame.quantize(palette=self._palette, dither=Image.Dither.NONE)


class _BlittedPillowWriter(_PalettedFrames, animation.PillowWriter):
    """PillowWriter that takes the blitted canvas (no redraw), each frame kept paletted (a
    quarter of an RGB frame's memory)."""

    def grab_frame(self, **savefig_kwargs):
        self._frames.append(self.paletted_frame())


class _BlittedFFMpegWriter(animation.FFMpegWriter):
    """FFMpegWriter that pipes the canvas's RGBA buffer as the caller blitted it."""

    def grab_frame(self, **savefig_kwargs):
        self._proc.stdin.write(self.fig.canvas.buffer_rgba())


class _BlittedHTMLWriter(_PalettedFrames, animation.HTMLWriter):
    """The HTMLWriter behind FuncAnimation.to_jshtml (embedded PNG frames and matplotlib's
    JavaScript player, one file that plays offline), fed the canvas as the caller blitted
    it (to_jshtml itself redraws the whole figure for every frame, ~10x slower); paletted
    PNGs are ~40 % of RGB ones."""

    def __init__(self, fps: float):
        super().__init__(fps=fps, embed_frames=True, default_mode="loop",
                         embed_limit=1e4)   # MB: keep every frame of a long window
        self.frame_format = "png"           # what grab_frame encodes, whatever the rcParams

    def grab_frame(self, **savefig_kwargs):
        png = BytesIO()
        self.paletted_frame().save(png, format="png")
        self._saved_frames.append(base64.encodebytes(png.getvalue()).decode("ascii"))


def _check_path(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"path = {str(path)!r}: the extension must be one of {FORMATS} "
                         "(GIF, MP4 or HTML)")
    return path


def _render(scene: _Scene, path: Path, fps: float) -> None:
    """Write the scene's frames to path (.gif, .mp4 or .html)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, canvas = scene.fig, scene.canvas
    suffix = path.suffix.lower()
    for a in scene.artists + scene.slow_artists:
        a.set_animated(True)
    context = {}
    if suffix == ".gif":
        writer = _BlittedPillowWriter(fps=fps)
    elif suffix == ".html":
        writer = _BlittedHTMLWriter(fps=fps)
    else:
        writer = _BlittedFFMpegWriter(fps=fps, codec="h264", bitrate=-1)
        context = {"animation.ffmpeg_path": imageio_ffmpeg.get_ffmpeg_exe()}
    # an interrupted render still finishes the file with the frames so far (saving's finally)
    with matplotlib.rc_context(context), writer.saving(fig, str(path), dpi=fig.dpi):
        canvas.draw()   # after the writer's setup, which may round the figure to even pixels
        static = canvas.copy_from_bbox(fig.bbox)
        background, shown = static, None
        for k in range(scene.n_frames):
            scene.update(k)
            texts = [a.get_text() for a in scene.slow_artists]
            if texts != shown:
                canvas.restore_region(static)
                for a in scene.slow_artists:
                    fig.draw_artist(a)
                background, shown = canvas.copy_from_bbox(fig.bbox), texts
            canvas.restore_region(background)
            for a in scene.artists:
                fig.draw_artist(a)
            writer.grab_frame()


@dataclass(frozen=True)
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
              crater_radius: float | None = None, dpi: float = DEFAULT_DPI) -> _Scene:
    """The figure and moving parts of animate_run (see there), for rendering or tests."""
    if len(result.t) < 2:
        raise ValueError("result has fewer than 2 samples: nothing to animate")
    t0, t1 = float(result.t[0]), float(result.t[-1])
    t_from = t0 if t_from is None else float(t_from)
    t_to = t1 if t_to is None else float(t_to)
    if not (t0 <= t_from < t_to <= t1 + 1e-12):
        raise ValueError(f"the window [t_from, t_to] = [{t_from}, {t_to}] s must lie in the "
                         f"run's [{t0}, {t1:.6g}] s with t_from < t_to")
    radius = SimOptions().contact_radius if crater_radius is None else float(crater_radius)
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"crater_radius = {crater_radius!r} must be in (0, inf) m")
    times = frame_times(t_from, t_to, speed, fps)
    idx = np.clip(np.searchsorted(result.t, times, side="right") - 1, 0, len(result.t) - 1)
    body = _interp(times, result.t, result.body_pos)
    q = _interp(times, result.t, result.q)
    names = result.mode_names()
    friction = [friction_mode(names[j]) for j in idx]
    force = np.column_stack([_interp(times, result.t, result.F_t),
                             _interp(times, result.t, result.F_g)])
    force[[f == "flight" for f in friction]] = 0.0
    history = crater_history(result) if result.model == "DM" else []

    def craters_at(t: float) -> np.ndarray:
        rows = [(c.x, radius, c.depth_at(t), c.impacts_at(t)) for c in history if c.held_at(t)]
        return np.array(rows, float).reshape(-1, 4)

    track = Track(times, body, q[:, 2:4], friction, force, craters_at)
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
    robot = _RobotView(main, track, L, camera, force_scale, y_top, x_limits)
    for j, (name, colour) in enumerate(FRICTION_COLOURS.items()):
        main.text(0.99, 0.97 - 0.07 * j, name, color=colour, transform=main.transAxes,
                  ha="right", va="top", fontsize=9, fontweight="bold")
    penetration = float(np.max(-result.q[inside, 3], initial=0.0))
    deepest = max(penetration, 2e-3)
    ground = _GroundView(zoom, track, (-1.4e3 * deepest, 0.8e3 * deepest))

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
    status = _StatusText(main, slow, fast, body[:, 0] if follow else None)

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
    for ax, label in zip(strips, ("body y (m)", "body ẋ (m/s)", "τ (Nm)")):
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
    return _Scene(fig, [robot, ground, status, _Cursor(strips, times)], len(times))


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
        Output file; the extension picks the format (FORMATS). Any other is refused.
    speed : float
        Slow-motion factor: simulated seconds per video second (0.1 by default).
    fps : float
        Frames per video second.
    t_from, t_to : float or None
        The simulated window (s); default the whole run.
    follow : bool
        The camera follows the body (else it shows the whole window's ground, to scale).
    crater_radius : float or None
        Half the width (m) drawn for a crater; default SimOptions().contact_radius (a
        SimResult does not record the options it ran with).
    dpi : float
        Pixels per inch of the 8 × 8 in figure.

    Returns
    -------
    AnimationInfo
    """
    path = _check_path(path)
    scene = run_scene(result, speed=speed, fps=fps, t_from=t_from, t_to=t_to, follow=follow,
                      crater_radius=crater_radius, dpi=dpi)
    _render(scene, path, fps)
    times = scene.parts[-1].times
    return AnimationInfo(path, scene.n_frames, fps, float(times[0]),
                         float(times[-1] + speed / fps))


# --- an optimal stride beside a simulated one -------------------------------------------------

def _stride_track(t: np.ndarray, q: np.ndarray, durations: np.ndarray, y_e: float,
                  times: np.ndarray, force: np.ndarray | None, radius: float) -> Track:
    """A Track of one apex-to-apex stride (times from its apex, s; frames past its end
    hold the final apex). Phases from durations (flight down, compression, restitution,
    flight up): the foot sticks in stance. The crater of depth y_e (m) appears at the
    end of the compression."""
    tt = np.minimum(times, t[-1])
    qq = _interp(tt, t, q)
    body = np.column_stack([qq[:, 2] - qq[:, 0] * np.sin(qq[:, 1]),
                            qq[:, 3] + qq[:, 0] * np.cos(qq[:, 1])])   # Eq. (24)
    edges = np.cumsum(durations)
    stance = (tt >= edges[0]) & (tt < edges[2])
    friction = ["stick" if s else "flight" for s in stance]
    if force is None:
        f = np.full((len(times), 2), np.nan)
    else:
        ok = np.all(np.isfinite(force), axis=1)
        f = _interp(tt, t[ok], force[ok])
    f[~stance] = 0.0
    x_hold = float(np.interp(edges[0] + 0.5 * durations[1], t, q[:, 2]))

    def craters_at(when: float) -> np.ndarray:
        if min(when, t[-1]) < edges[1]:
            return np.zeros((0, 4))
        return np.array([[x_hold, radius, max(y_e, 0.0), 1.0]])

    return Track(times, body, qq[:, 2:4], friction, f, craters_at)


def stride_scene(solution, reference, *, robot: DetailedModelParams = TABLE4_ROBOT,
                 speed: float = DEFAULT_SPEED, fps: float = DEFAULT_FPS,
                 dpi: float = DEFAULT_DPI, reference_label: str = "x-MP-II") -> _Scene:
    """The figure and moving parts of animate_stride (see there)."""
    ref_durations = reference.guess.durations
    period = max(float(np.sum(solution.durations)), float(np.sum(ref_durations)))
    times = frame_times(0.0, period, speed, fps)
    radius = SimOptions().contact_radius
    forces = np.column_stack([solution.F_t, solution.F_g])
    tracks = [_stride_track(solution.t, solution.q, solution.durations, solution.y_e, times,
                            forces, radius),
              _stride_track(reference.t, reference.q, ref_durations, reference.guess.y_e,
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
    for j, (track, name, durs) in enumerate(zip(tracks, names, durations)):
        main, zoom = fig.add_subplot(grid[0, 2 * j]), fig.add_subplot(grid[0, 2 * j + 1])
        xs = np.concatenate([track.body[:, 0], track.foot[:, 0]])
        y_top = float(np.max(track.body[:, 1])) + 0.08
        parts.append(_RobotView(main, track, robot.L, None, force_scale, y_top,
                                (float(xs.min()) - 0.1, float(xs.max()) + 0.1)))
        main.set_title(f"{name}: period {np.sum(durs):.3f} s, stance {durs[1] + durs[2]:.3f} s",
                       fontsize=9)
        deepest = max(float(np.max(-track.foot[:, 1], initial=0.0)), 2e-3)
        parts.append(_GroundView(zoom, track, (-1.4e3 * deepest, 0.8e3 * deepest)))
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
    parts.append(_Cursor([tau_ax, y_ax], times))
    return _Scene(fig, parts, len(times))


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
    path = _check_path(path)
    scene = stride_scene(solution, reference, robot=robot, speed=speed, fps=fps, dpi=dpi,
                         reference_label=reference_label)
    _render(scene, path, fps)
    return AnimationInfo(path, scene.n_frames, fps, 0.0, scene.n_frames * speed / fps)
