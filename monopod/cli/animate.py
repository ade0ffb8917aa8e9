"""`monopod animate`: its options and what it runs."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from monopod.cli.common import (
    HelpFormatter,
    output_path,
    positive_number,
    wrap,
)
from monopod.formats import ANIMATION_FORMATS
from monopod.params import TERRAIN_PRESETS


def add_parser(sub) -> argparse.ArgumentParser:
    """The `animate` command and its options."""
    ani = sub.add_parser(
        "animate", help="animate a saved run (.npz) into a GIF, MP4 or HTML file",
        description=wrap("Animate a run saved by 'monopod simulate --out RUN.npz': the robot "
                          "to scale, the ground with its craters (depth y_e as the terrain "
                          "memory holds it), the ground force at the foot coloured by "
                          "friction mode (flight, stick, slip), a close-up of the ground at "
                          "the foot, time, gait and controller phase, and strip charts with "
                          "a cursor. The extension of --out picks the format: .gif "
                          "(pillow), .mp4 (ffmpeg from imageio-ffmpeg), .html (one file "
                          "that plays offline).") + "\n\n" + wrap(
                    "Exit status 2 on a missing or unreadable RUN, an --out of another "
                    "extension or one that cannot be written, or a window outside the run."),
        formatter_class=HelpFormatter)
    ani.add_argument("run", type=Path, metavar="RUN.npz", help="a saved SimResult")
    ani.add_argument("--out", type=Path, required=True, metavar="FILE",
                     help="the animation: " + ", ".join(f"FILE{s}" for s in ANIMATION_FORMATS))
    ani.add_argument("--speed", type=positive_number, default=0.1,
                     help="slow motion: simulated seconds per second of video")
    ani.add_argument("--fps", type=positive_number, default=30.0, help="frames per second of video")
    ani.add_argument("--from", dest="t_from", type=float, default=None, metavar="T",
                     help="start of the window (s of simulated time); default: the start")
    ani.add_argument("--to", dest="t_to", type=float, default=None, metavar="T",
                     help="end of the window (s); default: the end of the run")
    ani.add_argument("--follow", action="store_true", default=None,
                     help="the camera follows the body (default: the whole window's ground)")
    return ani


def run(args: argparse.Namespace) -> int:
    """`monopod animate`: animate a saved run (.npz) into a GIF, MP4 or HTML file.

    Returns 0; an unreadable run or an unwritable output is a ValueError (exit status 2)."""
    import time
    import zipfile

    from monopod.results import SimResult

    output_path(args.out, ANIMATION_FORMATS, "--out")
    try:
        result = SimResult.load(args.run)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        stride = _stride_file(args.run)
        if stride is not None:
            raise ValueError(stride) from None
        raise ValueError(f"cannot read the run {args.run}: {exc}") from None
    started = time.perf_counter()
    try:
        info = result.animate(args.out, speed=args.speed, fps=args.fps, t_from=args.t_from,
                              t_to=args.t_to, follow=bool(args.follow))
    except OSError as exc:
        raise ValueError(f"cannot write the animation {args.out}: {exc}") from None
    except KeyboardInterrupt:
        print(f"monopod animate: interrupted; {args.out} holds only the frames drawn so far",
              file=sys.stderr)
        raise
    print(f"wrote {info.path}: {info.frames} frames, t = {info.t_from:.3f}-{info.t_to:.3f} s "
          f"at {args.speed:g}x and {args.fps:g} fps, in {time.perf_counter() - started:.1f} s")
    return 0


STRIDE_MEMBERS = {"objective", "durations", "torque_t", "h_des", "xdot_des"}
"""Members of a stride file (monopod.ocp StrideSolution.save) that a saved run lacks."""


def _stride_file(path: Path) -> str | None:
    """What to say when `path` is an optimal stride saved by `monopod optimize --out`
    rather than a run (None when it is not one)."""
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as data:
            if not STRIDE_MEMBERS <= set(data.files):
                return None
            terrain, objective = str(data["terrain"]), str(data["objective"])
            h_des, xdot_des = float(data["h_des"]), float(data["xdot_des"])
            speed = f" --speed {data['speed']}" if "speed" in data.files else ""
    except Exception:   # unreadable: SimResult.load's message stands
        return None
    if terrain not in TERRAIN_PRESETS:   # a custom terrain: its values are not in the file
        terrain = "KEY=VALUE,... (the stride's terrain)"
    return (f"{path} is an optimal stride (saved by 'monopod optimize --out'), not a "
            "simulated run: animate it beside x-MP-II's with 'monopod optimize --terrain "
            f"{terrain} --h-des {h_des:g} --xdot-des {xdot_des:g}{speed} --objective {objective} "
            f"--guess {path} --animate FILE.gif' (solves again from it), or animate a run "
            "saved by 'monopod simulate --out RUN.npz'")
