"""Rendering a Scene (monopod.animate.scene) into a GIF, MP4 or one offline HTML file.

Every frame is blitted: the static parts of the figure (axes, ticks, the strip-chart traces)
are drawn once, each frame restores them and draws only the moving artists. GIF goes through
pillow (PillowWriter), MP4 through matplotlib's FFMpegWriter with the ffmpeg binary the
imageio-ffmpeg package ships, HTML through the HTMLWriter of `FuncAnimation.to_jshtml` (one
file with the frames embedded and the JavaScript player, plays offline). Each writer is given
the blitted canvas as it is.
"""
from __future__ import annotations

import base64
import sys
from io import BytesIO
from pathlib import Path

import imageio_ffmpeg
import matplotlib
from matplotlib import animation
from matplotlib.figure import Figure
from PIL import Image

from monopod import stopping
from monopod.animate.scene import (
    BODY_COLOUR,
    CURSOR_COLOUR,
    FOOT_COLOUR,
    FRICTION_COLOURS,
    GROUND_COLOUR,
    SKY_COLOUR,
    Scene,
)
from monopod.formats import ANIMATION_FORMATS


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


def check_path(path: str | Path) -> Path:
    """The output path of an animation, refused (ValueError) unless its extension is one of
    ANIMATION_FORMATS (any case).

    Parameters
    ----------
    path : str or Path
        The output file.

    Returns
    -------
    Path
    """
    path = Path(path)
    if path.suffix.lower() not in ANIMATION_FORMATS:
        raise ValueError(f"path = {str(path)!r}: the extension must be one of {ANIMATION_FORMATS} "
                         "(GIF, MP4 or HTML)")
    return path


def render(scene: Scene, path: Path, fps: float) -> None:
    """Write the scene's frames to path (.gif, .mp4 or .html), blitted, with a bar of the
    frames drawn on a terminal's stderr; an interrupted render still finishes the file with
    the frames so far.

    Parameters
    ----------
    scene : Scene
        The figure and its moving parts.
    path : Path
        The output file, checked by check_path (its folder is made if missing).
    fps : float
        Frames per video second.
    """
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
        from tqdm import tqdm  # only when a render runs: importing monopod skips it
        frames = tqdm(range(scene.n_frames), unit="frame", delay=1.0, file=sys.stderr,
                      disable=not sys.stderr.isatty(), desc=f"{path.name}")
        for k in frames:
            stopping.check()   # a stop signal that an ignored exception did not carry out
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
