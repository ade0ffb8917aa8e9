r"""The `monopod` command line: simulate, animate, reproduce, demo, optimize, sweep.

    monopod simulate --controller xmp2_robust --terrain soft --h-des 0.33 --xdot-des 0.8 \
                     --duration 5 --out run.npz --plot run.png --json gaits.json
    monopod animate run.npz --out run.gif --from 1 --to 2 --follow
    monopod simulate --terrain kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2
    monopod reproduce fig10 fig12
    monopod demo
    monopod optimize --terrain soft --objective effort --out stride.npz --plot stride.png
    monopod sweep study.toml --out runs/study --workers 2
    monopod sweep plot runs/study --x xdot_des --y kg --metric speed_error_mps
    monopod stability --controller xmp2_robust --terrain soft --h-des 0.33 --xdot-des 0.8

The controller choices and their descriptions come from the registry
`monopod.controllers.CONTROLLERS`. matplotlib is imported only by the handlers that draw,
so `--help` does not pay for it.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import textwrap
from pathlib import Path

from monopod import params, stability, studies
from monopod.controllers import CONTROLLERS
from monopod.controllers.raibert import RAIBERT_STANCE_TORQUE_DM, RAIBERT_STANCE_TORQUE_SM
from monopod.formats import ANIMATION_FORMATS
from monopod.params import parse_terrain
from monopod.reproduce import runner
from monopod.results import SimulationError, SimulationInterrupted
from monopod.sim import SimOptions
from monopod.version import __version__

DEFAULT_CONTROLLER = "xmp2_robust"
DEMO_PLOT = Path("runs/demo.png")
# the exit status of every command
EXIT_CODES = {"ok": 0, "fell": 1, "bad input": 2, "simulator stopped": 3,
              "optimisation failed": 4, "interrupted": 130}
EXIT_HELP = ("exit status: 0 success; 1 the robot fell; 2 bad input or an unusable output path "
             "(checked before the run); 3 the simulator stopped (integrator failure, tensile "
             "release or other unmodelled physics, chattering contact); 4 the optimisation "
             "failed; 130 interrupted (Ctrl-C: the partial result is written where asked).")
"""`monopod simulate`'s and `monopod stability`'s controller unless --controller says otherwise."""


def custom_terrain_help() -> str:
    """The custom-terrain keys with units and defaults (from params.MODERATE)."""
    m = params.MODERATE
    return ("A custom terrain is comma-separated key=value pairs, e.g. "
            "'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'. Keys: "
            "kg (or k_g): ground stiffness k_g of (18) in N/m^n, required; "
            f"mu_s: static friction coefficient (-), default {m.mu_s:g}; "
            f"mu_c: Coulomb friction coefficient (-, <= mu_s), default {m.mu_c:g}; "
            f"c_a: damping factor of (17) in s/m (b_g = 1.5 c_a k_g), default {m.c_a:g}; "
            f"n: force exponent of (18) (-, >= 1), default {m.n:g}; "
            "max_lambda: largest ratio λ_r of (19)-(20) (-, >= 1): permanent deformation as in "
            "Fig. 12, a(i) = max_lambda − 1 and β(i) = 1 in (20), so λ_r rises towards "
            "max_lambda with every impact on the same spot and the ground keeps a crater; "
            "default 1 (no permanent deformation, plain Hunt-Crossley). The friction and "
            "damping defaults are those of Table 3's moderate ground.")


def _terrain_arg(text: str):
    try:
        return parse_terrain(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _guess_arg(text: str) -> str:
    """--guess: auto, crude, xmp2 or an existing .npz file."""
    if text in ("auto", "crude", "xmp2"):
        return text
    if not (text.endswith(".npz") and Path(text).is_file()):
        raise argparse.ArgumentTypeError(f"{text!r} is neither auto, crude, xmp2 nor an "
                                         "existing .npz file (saved with --out)")
    return text


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Option defaults shown (unless None: the help says what happens then), description
    and epilog kept as written."""

    def _get_help_string(self, action):
        if action.default is None:
            return action.help
        return super()._get_help_string(action)


def _wrap(text: str, width: int = 88) -> str:
    return "\n".join(textwrap.wrap(text, width))


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (the help texts are the user's documentation)."""
    FIGURES, GAIT_ROW_FIELDS = runner.FIGURES, studies.GAIT_ROW_FIELDS
    parser = argparse.ArgumentParser(
        prog="monopod",
        description="Monopod hopping on compliant terrains (Vasilopoulos et al., RAS 2018): "
                    "hybrid simulation, the paper's controllers, reproductions and "
                    "optimal control.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser(
        "simulate", help="simulate one closed-loop run",
        description=_wrap("Simulate the monopod under one controller on one terrain: the "
                          "Detailed Model (Table 4) on compliant terrain, the Simple Model "
                          "(Fig. 2) on 'rigid' ground. Starts at apex height --h0 with "
                          "forward speed --xdot0 and prints the per-gait apex table."),
        formatter_class=_HelpFormatter,
        epilog="controllers:\n" + "\n".join(
            f"  {name:<11} " + _wrap(text, 75).replace("\n", "\n" + " " * 14)
            for name, text in ((n, entry.description) for n, entry in CONTROLLERS.items()))
        + "\n\nterrains:\n  soft, moderate, stiff: Table 3 (Hunt-Crossley/viscoplastic "
          "ground, no permanent\n  deformation); rigid: the Simple Model's revolute foot.\n"
        + _wrap(custom_terrain_help())
        + "\n\ngait summary (the printed table and --json), one row per gait with an apex:\n"
        + "\n".join(f"  {key:<16} {text}" for key, text in GAIT_ROW_FIELDS.items())
        + "\nGait 0 starts at the initial apex and has no apex of its own in flight.\n"
          "The robot fell when the body drops below 0.5 L or |γ| exceeds 60°.")
    sim.add_argument("--controller", choices=tuple(CONTROLLERS), default=DEFAULT_CONTROLLER,
                     help="the controller (see 'controllers' below; the default is the "
                          "project's robust x-MP-II, xmp2 is the paper's Table 2 as printed)")
    sim.add_argument("--terrain", type=_terrain_arg, default="moderate",
                     help="soft | moderate | stiff (Table 3) | rigid (Simple Model) | custom "
                          "key=value pairs: kg, mu_s, mu_c, c_a, n, max_lambda (see "
                          "'terrains' below)")
    sim.add_argument("--h-des", type=_positive, default=0.33, help="apex-height set point (m)")
    sim.add_argument("--xdot-des", type=float, default=0.8, help="forward-speed set point (m/s)")
    sim.add_argument("--h0", type=_positive, default=None,
                     help="initial apex height (m); default: --h-des")
    sim.add_argument("--xdot0", type=float, default=None,
                     help="initial forward speed (m/s); default: --xdot-des")
    sim.add_argument("--duration", type=_positive, default=5.0, help="simulated time (s)")
    sim.add_argument("--record", choices=("all", "events"), default="all",
                     help="what the time series (--out, --plot, --animate) keep: every grid "
                          "sample and event point, or the event points only (the gait table "
                          "and --json are complete either way)")
    sim.add_argument("--record-every", type=int, default=None, metavar="N",
                     help="keep every N-th grid sample; default: every sample while the run "
                          "fits 500 MB, else the smallest N that fits (a --duration that "
                          "cannot fit is refused)")
    sim.add_argument("--gamma-td", type=float, default=None, metavar="RAD",
                     help="pd only: the touchdown leg angle (rad, from the vertical, positive "
                          "with the foot ahead of the hip); default: the neutral point of (6), "
                          "asin(xdot_des · π√(m/k) / (2 L)), with the nominal stance time")
    sim.add_argument("--stance-torque", type=float, default=None, metavar="NM",
                     help="pd and raibert: the constant stance torque (Nm, within the "
                          "robot's ±tau_max, 4 Nm on Table 4's, none on the Simple Model; "
                          "negative pushes the body forward: positive work as γ decreases in "
                          "stance); default: "
                          "the energy-neutral torque of Raibert's gait at (0.33 m, 0.8 m/s), "
                          f"{RAIBERT_STANCE_TORQUE_DM} Nm on the Detailed Model, "
                          f"{RAIBERT_STANCE_TORQUE_SM} Nm on the Simple Model "
                          "(controllers/raibert.py)")
    sim.add_argument("--out", type=Path, default=None,
                     help="save the full result (.npz; monopod.results.SimResult.load reads it)")
    sim.add_argument("--plot", type=Path, default=None,
                     help="save a figure (.png): apex height and speed per gait, torque, leg angle")
    sim.add_argument("--animate", type=Path, default=None, metavar="FILE",
                     help="animate the whole run into FILE (.gif, .mp4 or .html) at 0.1x speed "
                          "and 30 fps (see 'monopod animate --help' for windows and options)")
    sim.add_argument("--json", type=Path, default=None,
                     help="save the per-gait summary (.json): an object with 'status' (the "
                          "run's: 'complete', 'fell at ...', 'error: ...', 'interrupted at "
                          "...') and 'gaits', a list of objects, one per gait with an apex, "
                          "with keys " + ", ".join(GAIT_ROW_FIELDS)
                          + " (see 'gait summary' below)")

    ani = sub.add_parser(
        "animate", help="animate a saved run (.npz) into a GIF, MP4 or HTML file",
        description=_wrap("Animate a run saved by 'monopod simulate --out RUN.npz': the robot "
                          "to scale, the ground with its craters (depth y_e as the terrain "
                          "memory holds it), the ground force at the foot coloured by "
                          "friction mode (flight, stick, slip), a close-up of the ground at "
                          "the foot, time, gait and controller phase, and strip charts with "
                          "a cursor. The extension of --out picks the format: .gif "
                          "(pillow), .mp4 (ffmpeg from imageio-ffmpeg), .html (one file "
                          "that plays offline).") + "\n\n" + _wrap(
                    "Exit status 2 on a missing or unreadable RUN, an --out of another "
                    "extension or one that cannot be written, or a window outside the run."),
        formatter_class=_HelpFormatter)
    ani.add_argument("run", type=Path, metavar="RUN.npz", help="a saved SimResult")
    ani.add_argument("--out", type=Path, required=True, metavar="FILE",
                     help="the animation: FILE.gif, FILE.mp4 or FILE.html")
    ani.add_argument("--speed", type=_positive, default=0.1,
                     help="slow motion: simulated seconds per second of video")
    ani.add_argument("--fps", type=_positive, default=30.0, help="frames per second of video")
    ani.add_argument("--from", dest="t_from", type=float, default=None, metavar="T",
                     help="start of the window (s of simulated time); default: the start")
    ani.add_argument("--to", dest="t_to", type=float, default=None, metavar="T",
                     help="end of the window (s); default: the end of the run")
    ani.add_argument("--follow", action="store_true", default=None,
                     help="the camera follows the body (default: the whole window's ground)")

    rep = sub.add_parser("reproduce", help="reproduce the paper's figures into reproduction/",
                         description="Run the named reproductions (all when none is named) "
                                     "and update reproduction/summary.json and REPORT.md. "
                                     f"Figures: {', '.join(FIGURES)}.")
    rep.add_argument("figs", nargs="*", metavar="FIG",
                     help=f"one or more of {', '.join(FIGURES)} (default: all)")
    rep.add_argument("--out", type=Path, default=None,
                     help="output folder (default: the source tree's reproduction/, or "
                          "./reproduction for an installed wheel)")

    demo = sub.add_parser("demo", help="x-MP-II on the three Table-3 terrains (plot + table): "
                                       "the default robust x-MP-II beside the paper's",
                          formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    demo.add_argument("--plot", type=Path, default=DEMO_PLOT,
                      help="where to save the figure")

    opt = sub.add_parser(
        "optimize", help="minimum-effort periodic stride by optimal control",
        description="Solve the periodic-stride optimal control problem of the Detailed Model "
                    "with CasADi Opti + IPOPT and compare it with x-MP-II's steady stride "
                    "(no ratio where x-MP-II fell, did not settle, or settles away from the "
                    "set point). Exit status 4 if the optimisation failed, 2 on bad input.",
        formatter_class=_HelpFormatter)
    opt.add_argument("--terrain", type=_terrain_arg, default="soft",
                     help="Table-3 name or custom key=value terrain, as for simulate "
                          "(see 'monopod simulate --help')")
    opt.add_argument("--h-des", type=_positive, default=0.33, help="apex height (m)")
    opt.add_argument("--xdot-des", type=float, default=0.8, help="forward speed (m/s)")
    opt.add_argument("--objective", choices=("effort", "positive_work"), default="effort",
                     help="effort: ∫τ² dt; positive_work: ∫max(τγ̇, 0) dt (by an epigraph "
                          "slack, exact)")
    opt.add_argument("--guess", type=_guess_arg, default="auto",
                     metavar="{auto,crude,xmp2,FILE.npz}",
                     help="initial guess: crude = the spring-mass stride from the set point "
                          "alone (then, if IPOPT fails, a continuation from stiffer ground "
                          "with more friction and no permanent deformation); xmp2 = x-MP-II's "
                          "simulated steady stride; FILE.npz = a stride saved with --out; "
                          "auto = the cheapest that succeeds (on deforming ground the stride "
                          "of the same ground without permanent deformation, replayed with "
                          "its recompressions; crude direct, xmp2, xmp2_robust's held gait, "
                          "then the continuation). A failed solve prints IPOPT's status, exit "
                          "status 4")
    opt.add_argument("--allow-slip", action="store_true",
                     help="let the foot slide after touchdown (Coulomb friction mu_c, one "
                          "sliding direction, free duration) until it sticks for the rest of "
                          "the stance, as x-MP-II's stances do; prints the slip interval")
    opt.add_argument("--out", type=Path, default=None, help="save the stride (.npz)")
    opt.add_argument("--plot", type=Path, default=None, help="save a figure (.png)")
    opt.add_argument("--animate", type=Path, default=None, metavar="FILE",
                     help="animate the optimal stride beside x-MP-II's (when it has one) into "
                          "FILE (.gif, .mp4 or .html) at 0.1x speed and 30 fps")

    stab = sub.add_parser(
        "stability", help="Floquet multipliers of a controller's steady gait",
        description=_wrap("Settle the controller at the set points, then linearise the "
                          "apex-to-apex return map of the closed loop by central finite "
                          "differences on the simulator (robot apex height and speed, the "
                          "program in force, the controller's gait-to-gait memory) and print "
                          "its eigenvalues, the Floquet multipliers: all |mu| < 1 is a stable "
                          "gait. Detailed Model on compliant ground only."),
        formatter_class=_HelpFormatter,
        epilog="Exit status 0 when computed (stable or not; see the printed verdict), 1 if "
               "the settling run fell, 2 on bad input, 3 if the simulator stopped.")
    stab.add_argument("--controller", choices=tuple(CONTROLLERS), default=DEFAULT_CONTROLLER,
                      help="the controller (see 'monopod simulate --help')")
    stab.add_argument("--terrain", type=_terrain_arg, default="moderate",
                      help="Table-3 name or custom key=value terrain, as for simulate")
    stab.add_argument("--h-des", type=_positive, default=0.33, help="apex-height set point (m)")
    stab.add_argument("--xdot-des", type=float, default=0.8, help="forward-speed set point (m/s)")
    stab.add_argument("--settle-gaits", type=int, default=stability.SETTLE_GAITS,
                      help="gaits simulated before the steady apex is taken")
    stab.add_argument("--json", type=Path, default=None,
                      help="save the result (.json): set points, steady apex, coordinates, "
                           "max_abs_multiplier, multipliers as [real, imaginary]")
    for command in sub.choices.values():
        command.epilog = (command.epilog + "\n\n" if command.epilog else "") + _wrap(EXIT_HELP)
        command.formatter_class = _HelpFormatter
    parser.epilog = _wrap(EXIT_HELP)
    parser.formatter_class = argparse.RawDescriptionHelpFormatter

    swp = sub.add_parser(
        "sweep", help="run a study (a grid of points) on dask; 'sweep plot' maps its results",
        description=_wrap(
            "Run every point of a study file not yet finished in --out, as tasks on "
            "dask.distributed (default: one worker process per core on this machine), and "
            "store one row per point in OUT/results.parquet as results arrive. A rerun skips "
            "the finished points; Ctrl-C keeps them. The study file (TOML) has [study] "
            "(name, kind = 'simulate' or 'optimize', settings shared by every point such as "
            "duration or objective), [fixed] (values shared by every point), [grid] (lists "
            "whose Cartesian product gives the points) or [[points]] tables. Keys: "
            "terrain (a preset: soft, moderate, stiff, rigid) or kg, mu_s, mu_c, c_a, n, "
            "max_lambda; h_des, xdot_des, h0, xdot0; controller, duration (simulate); "
            "objective (optimize).")
        + "\n\nmaps: monopod sweep plot DIR --x xdot_des --y kg --metric speed_error_mps "
          "[--facet max_lambda]\n      [--hue controller] [--out map.png] "
          "(monopod sweep plot --help)\n\nExit status 0 when every point is stored (whatever "
          "its status), 2 for a bad study or an\nunusable --out, 130 when interrupted (the "
          "finished points are kept).",
        formatter_class=_HelpFormatter)
    swp.add_argument("study", type=Path, metavar="STUDY.toml", help="the study file")
    swp.add_argument("--out", type=Path, required=True, metavar="DIR",
                     help="output folder (results.parquet, parts/, runs/, the study file and "
                          "sweep.json with the versions)")
    swp.add_argument("--workers", type=int, default=None, metavar="N",
                     help="worker processes of the local cluster; default: one per core")
    swp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="an existing dask scheduler, e.g. tcp://host:8786 (default: the "
                          "environment's DASK_SCHEDULER_ADDRESS, else a local cluster)")
    swp.add_argument("--keep-runs", action="store_true",
                     help="also keep every point's full result as DIR/runs/<key>.npz")
    return parser


def build_sweep_plot_parser() -> argparse.ArgumentParser:
    """`monopod sweep plot DIR ...`: a map of one metric over two inputs."""
    parser = argparse.ArgumentParser(
        prog="monopod sweep plot", formatter_class=_HelpFormatter,
        description=_wrap("Draw a heatmap of --metric over --x and --y from DIR/results.parquet, "
                          "one panel per value of --facet (columns) and --hue (rows); cells "
                          "average the points that differ in other inputs; points that fell, "
                          "stopped or raised have their own colours."))
    parser.add_argument("dir", type=Path, metavar="DIR", help="a sweep's output folder")
    parser.add_argument("--x", required=True, help="input column on the x axis, e.g. xdot_des")
    parser.add_argument("--y", required=True, help="input column on the y axis, e.g. kg")
    parser.add_argument("--metric", required=True, help="result column, e.g. speed_error_mps")
    parser.add_argument("--facet", default=None, help="input column: one panel per value")
    parser.add_argument("--hue", default=None, help="input column: one row of panels per value")
    parser.add_argument("--out", type=Path, default=None,
                        help="the PNG; default DIR/map_<metric>_<x>_<y>.png")
    parser.add_argument("--envelope", type=Path, default=None, metavar="FILE",
                        help="an OCP feasibility envelope table (envelope.parquet, as 'make "
                             "reproduce FIGS=envelope' writes into reproduction/): hatch the "
                             "cells whose set points lie outside it")
    return parser


def controller_options(args: argparse.Namespace) -> dict[str, float]:
    """--gamma-td and --stance-torque as controller options, for the controllers whose
    registry entry accepts them (pd: both; raibert: --stance-torque)."""
    options = {}
    for option, value in (("gamma_td", args.gamma_td), ("stance_torque", args.stance_torque)):
        if value is None:
            continue
        if option not in CONTROLLERS[args.controller].options:
            takers = " or ".join(n for n, e in CONTROLLERS.items() if option in e.options)
            raise ValueError(f"--{option.replace('_', '-')} is for --controller {takers}, "
                             f"not {args.controller}")
        options[option] = value
    return options


def output_path(path: Path | None, suffixes: tuple[str, ...], option: str) -> Path | None:
    """Check an output file before anything runs: the documented extension (never replaced
    by another), not a directory, in an existing folder that can be written.

    Parameters
    ----------
    path : Path or None
        The file asked for (None: nothing to check).
    suffixes : tuple of str
        The extensions the option documents (e.g. ``(".npz",)``).
    option : str
        The option's name, for the message.

    Returns
    -------
    Path or None
        `path`, unchanged.

    Raises
    ------
    ValueError
        Naming the option, the path and what is wrong (exit status 2).
    """
    if path is None:
        return None
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a directory; give a file ending in "
                         f"{' or '.join(suffixes)}")
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"{option} {path}: must end in {' or '.join(suffixes)}")
    folder = path.parent
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{option} {path}: cannot be written (permissions)")
    return path


def exit_status(result, fell: bool) -> int:
    """The exit status of a finished, fallen, stopped or interrupted run (EXIT_CODES)."""
    if result is not None and result.status.startswith("interrupted"):
        return EXIT_CODES["interrupted"]
    if fell:
        return EXIT_CODES["fell"]
    if result is None or result.status.startswith("error"):
        return EXIT_CODES["simulator stopped"]
    return EXIT_CODES["ok"]


def cmd_simulate(args: argparse.Namespace) -> int:
    """`monopod simulate`: run one closed-loop simulation, print the gait table and write
    what --out, --json, --plot and --animate ask.

    Returns the exit status: 0, 1 when the robot fell, 3 when the simulator stopped, 130
    when interrupted (the partial result is still written)."""
    from monopod import plotting  # matplotlib: not needed for --help

    output_path(args.out, (".npz",), "--out")
    output_path(args.json, (".json",), "--json")
    output_path(args.plot, (".png",), "--plot")
    if args.animate is not None:
        output_path(args.animate, ANIMATION_FORMATS, "--animate")
    run = studies.closed_loop(args.controller, args.terrain, h_des=args.h_des,
                              xdot_des=args.xdot_des, h0=args.h0, xdot0=args.xdot0,
                              duration=args.duration,
                              options=SimOptions(record=args.record,
                                                 record_every=args.record_every),
                              **controller_options(args))
    run.result.stats["study"] = plotting.study_record(run)
    studies.print_gait_table(run)
    if args.out:
        studies.save_npz(run, args.out)
    if args.json:
        studies.save_gaits_json(run, args.json)
    if args.plot:
        plotting.save_figure(run.result.plot(), args.plot)
    if args.animate:
        try:
            info = run.result.animate(args.animate)
        except OSError as exc:
            raise ValueError(f"cannot write the animation {args.animate}: {exc}") from None
        print(f"animation: {info.path} ({info.frames} frames)")
    status = exit_status(run.result, run.fell)
    if status == EXIT_CODES["interrupted"]:
        print(f"interrupted: {run.result.status}; the partial result is kept in what was "
              "asked (--out, --json, --plot)", file=sys.stderr)
    elif status == EXIT_CODES["simulator stopped"]:
        print(f"simulator stopped: {run.error}", file=sys.stderr)
    return status


def cmd_animate(args: argparse.Namespace) -> int:
    """`monopod animate`: animate a saved run (.npz) into a GIF, MP4 or HTML file.

    Returns 0; an unreadable run or an unwritable output is a ValueError (exit status 2)."""
    import time
    import zipfile

    from monopod.results import SimResult

    output_path(args.out, ANIMATION_FORMATS, "--out")
    try:
        result = SimResult.load(args.run)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ValueError(f"cannot read the run {args.run}: {exc}") from None
    started = time.perf_counter()
    try:
        info = result.animate(args.out, speed=args.speed, fps=args.fps, t_from=args.t_from,
                              t_to=args.t_to, follow=bool(args.follow))
    except OSError as exc:
        raise ValueError(f"cannot write the animation {args.out}: {exc}") from None
    print(f"wrote {info.path}: {info.frames} frames, t = {info.t_from:.3f}-{info.t_to:.3f} s "
          f"at {args.speed:g}x and {args.fps:g} fps, in {time.perf_counter() - started:.1f} s")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """`monopod reproduce`: rerun the paper's figures and tables given (all by default)
    into the reproduction folder (--out).

    Returns 0; an --out that is a file or has no parent folder is a ValueError (exit
    status 2)."""
    out = args.out or runner.REPRODUCTION_DIR
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file; give a folder")
    if not out.exists() and not out.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {out.parent} does not exist")
    runner.run(args.figs, out)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """`monopod demo`: the x-MP-II variants on the three Table-3 terrains (studies.demo);
    prints a table and saves the figure to --plot.

    Returns 0."""
    if args.plot == DEMO_PLOT:
        DEMO_PLOT.parent.mkdir(parents=True, exist_ok=True)   # the default's own folder
    output_path(args.plot, (".png",), "--plot")
    studies.demo(args.plot)
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    """`monopod optimize`: solve the stride OCP, compare it with x-MP-II, print the result.

    Returns 0, or 4 when the optimisation failed (IPOPT's status is printed).
    """
    from monopod.ocp import (
        OcpFailed,
        WarmStartError,
        plot_comparison,
        solve_stride,
        xmp2_stride,  # heavy: see the module docstring
    )
    from monopod.ocp.problem import validate
    from monopod.params import TABLE4_ROBOT
    output_path(args.out, (".npz",), "--out")
    output_path(args.plot, (".png",), "--plot")
    if args.animate is not None:
        output_path(args.animate, ANIMATION_FORMATS, "--animate")
    robot, terrain = TABLE4_ROBOT, args.terrain
    validate(robot, terrain, args.h_des, args.xdot_des, args.objective)
    try:
        reference = xmp2_stride(robot, terrain, args.h_des, args.xdot_des)
    except WarmStartError as exc:
        reference, no_reference = None, f"x-MP-II has no steady stride here ({exc})"
    if args.guess == "xmp2" and reference is None:
        print(f"optimize: FAILED: guess xmp2: {no_reference}")
        return 4
    guess = reference.guess if args.guess == "xmp2" else args.guess
    try:
        solution = solve_stride(robot, terrain, args.h_des, args.xdot_des, objective=args.objective,
                                guess=guess, allow_slip=args.allow_slip)
    except OcpFailed as exc:
        print(f"optimize: FAILED (IPOPT status {exc.status}): {exc}")
        return 4
    unit = "N^2 m^2 s" if args.objective == "effort" else "J"
    print(f"terrain {terrain.name}, h_des {args.h_des} m, xdot_des {args.xdot_des} m/s, "
          f"objective {args.objective}, guess {solution.guess_source}")
    comparison = no_reference if reference is None else reference.describe(args.h_des,
                                                                          args.xdot_des)
    if reference is not None and reference.verdict(args.h_des, args.xdot_des) == "comparable":
        xmp2_cost = getattr(reference, args.objective)
        comparison = (f"x-MP-II {xmp2_cost:.4g} {unit} (ratio {xmp2_cost / solution.cost:.3g}; "
                      f"{comparison})")
    print(f"  optimal cost {solution.cost:.4g} {unit}; {comparison}")
    print(f"  peak torque {solution.peak_torque:.3f} Nm, stance {solution.stance_time:.4f} s, "
          f"period {solution.period:.4f} s, stride {solution.stride_length:.4f} m")
    if args.allow_slip:
        start, end = solution.slip_interval
        xmp2_slip = ("" if reference is None else
                     f" (x-MP-II's stride: {1e3 * reference.slip_duration:.2f} ms)")
        print(f"  slip from {start:.4f} s to {end:.4f} s after the apex: "
              f"{1e3 * (end - start):.2f} ms after touchdown{xmp2_slip}")
    recompressions = sum(p.startswith("recompression") for p in solution.phases)
    if recompressions:
        print(f"  the stance recompresses {recompressions} time(s) on this deforming ground: "
              f"modelled as phases {', '.join(solution.phases[1:-1])}")
    if solution.in_place:
        print(f"  the foot lands in its own crater (hop in place, crater memory): residual "
              f"depth {1e3 * solution.y_e:.2f} mm")
    print(f"  IPOPT {solution.status}, {solution.iterations} iterations, "
          f"{solution.solve_time_s:.2f} s; re-simulation defect "
          f"{solution.resimulation_defect:.2e} (max |Δ(q, q̇)|, SI)")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        solution.save(args.out)
        print(f"  wrote {args.out}")
    if args.plot:
        plot_comparison(solution, reference, robot, args.plot)
    if args.animate:
        from monopod.animate import animate_stride  # matplotlib's writers: only when asked
        info = animate_stride(solution, reference, args.animate, robot=robot)
        print(f"animation: {info.path} ({info.frames} frames)")
        print(f"  wrote {args.plot}")
    return 0


def cmd_stability(args: argparse.Namespace) -> int:
    """`monopod stability`: the Floquet multipliers of the steady gait at the set points,
    printed and written to --json.

    Returns 0, 1 when no steady gait was found because the robot fell, 3 when the
    simulator stopped or no steady gait was reached."""
    output_path(args.json, (".json",), "--json")
    try:
        result = stability.floquet_multipliers(args.controller, args.terrain, args.h_des,
                                               args.xdot_des, settle_gaits=args.settle_gaits)
    except stability.NoSteadyGait as exc:
        print(f"monopod stability: {exc}", file=sys.stderr)
        return 1 if exc.fell_at is not None else 3
    except SimulationError as exc:
        print(f"monopod stability: simulator stopped: {exc}", file=sys.stderr)
        return 3
    print(f"{result.controller} on {result.terrain}, set points {result.h_des} m, "
          f"{result.xdot_des} m/s; steady apex {result.apex_height:.4f} m, "
          f"{result.apex_speed:.4f} m/s")
    print("section coordinates: " + ", ".join(result.coordinates))
    for mu in result.multipliers:
        print(f"  mu = {mu.real:+.4f} {mu.imag:+.4f}i   |mu| = {abs(mu):.4f}")
    print(f"largest |mu| = {result.max_abs:.4f}: "
          + ("stable" if result.max_abs < 1.0 else "NOT stable")
          + ("" if result.periodic else
             f" (NOT a steady gait: one more gait moves the apex by "
             f"{result.period_residual[0]:+.2e} m, {result.period_residual[1]:+.2e} m/s; "
             "the map is linearised where the run stands)"))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result.to_dict(), indent=1) + "\n")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """`monopod sweep`: run a study file's parameter sweep into --out (resumable).

    Returns 0, or 130 when interrupted (the finished points are kept)."""
    from monopod.sweep import sweep  # dask, pandas: only when a sweep runs

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers} must be >= 1")
    try:
        sweep(args.study, out=args.out, workers=args.workers, scheduler=args.scheduler,
              keep_runs=args.keep_runs)
    except KeyboardInterrupt:   # the sweep kept every finished point and said so
        return EXIT_CODES["interrupted"]
    return EXIT_CODES["ok"]


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    """`monopod sweep plot`: draw a metric of a finished sweep as a map and print its path.

    Returns 0."""
    from monopod.sweep import plots

    path = plots.plot_results(args.dir, x=args.x, y=args.y, metric=args.metric,
                              facet=args.facet, hue=args.hue, out=args.out,
                              envelope=args.envelope)
    print(f"map: {path}")
    return 0


HANDLERS = {"simulate": cmd_simulate, "animate": cmd_animate, "reproduce": cmd_reproduce,
            "demo": cmd_demo, "optimize": cmd_optimize, "stability": cmd_stability,
            "sweep": cmd_sweep, "sweep plot": cmd_sweep_plot}


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit status (EXIT_CODES)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:2] == ["sweep", "plot"]:
        args = build_sweep_plot_parser().parse_args(argv[2:])
        args.command = "sweep plot"
    else:
        args = build_parser().parse_args(argv)
    try:
        return HANDLERS[args.command](args)
    except ValueError as exc:
        print(f"monopod {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_CODES["bad input"]
    except OSError as exc:
        print(f"monopod {args.command}: error: cannot write: {exc}", file=sys.stderr)
        return EXIT_CODES["bad input"]
    except SimulationInterrupted as exc:
        print(f"monopod {args.command}: interrupted at t = {exc.t:.6f} s", file=sys.stderr)
        return EXIT_CODES["interrupted"]
    except SimulationError as exc:
        print(f"monopod {args.command}: simulator stopped: {exc}", file=sys.stderr)
        return EXIT_CODES["simulator stopped"]
    except KeyboardInterrupt:
        print(f"monopod {args.command}: interrupted", file=sys.stderr)
        return EXIT_CODES["interrupted"]


if __name__ == "__main__":
    sys.exit(main())
