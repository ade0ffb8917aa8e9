"""`monopod simulate`: its options and what it runs."""
from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path

from monopod import run_report, stopping, studies
from monopod.cli.common import (
    ExitCode,
    HelpFormatter,
    controller_options,
    custom_terrain_help,
    exit_status,
    output_path,
    positive_number,
    terrain_arg,
    wrap,
)
from monopod.controllers import CONTROLLERS, DEFAULT_CONTROLLER
from monopod.controllers.raibert import RAIBERT_STANCE_TORQUE_DM, RAIBERT_STANCE_TORQUE_SM
from monopod.formats import ANIMATION_FORMATS
from monopod.params import TERRAIN_PRESETS
from monopod.sim import SimOptions
from monopod.sim.hybrid import reporting_progress


def add_parser(sub) -> argparse.ArgumentParser:
    """The `simulate` command and its options."""
    sim = sub.add_parser(
        "simulate", help="simulate one closed-loop run",
        description=wrap("Simulate the monopod under one controller on one terrain: the "
                          "Detailed Model (Table 4) on compliant terrain, the Simple Model "
                          "(Fig. 2) on 'rigid' ground. Starts at apex height --h0 with "
                          "forward speed --xdot0 and prints the per-gait apex table."),
        formatter_class=HelpFormatter,
        epilog="controllers:\n" + "\n".join(
            f"  {name:<11} " + wrap(text, 75).replace("\n", "\n" + " " * 14)
            for name, text in ((n, entry.description) for n, entry in CONTROLLERS.items()))
        + "\n\nterrains:\n  soft, moderate, stiff: Table 3 (Hunt-Crossley/viscoplastic "
          "ground, no permanent\n  deformation); rigid: the Simple Model's revolute foot.\n"
        + wrap(custom_terrain_help())
        + "\n\ngait summary (the printed table and --json), one row per gait with an apex:\n"
        + "\n".join(f"  {key:<16} {text}" for key, text in studies.GAIT_ROW_FIELDS.items())
        + "\nGait 0 starts at the initial apex and has no apex of its own in flight.\n"
          "The robot fell when the body drops below 0.5 L or |γ| exceeds 60° (the first "
          "recorded\nsample: the one fall time of the table, --json and --plot).\n\n"
          "verdict (the last line, and --json's 'verdict'):\n"
        + "\n".join(f"  {key:<12} " + wrap(text, 74).replace("\n", "\n" + " " * 15)
                    for key, text in run_report.VERDICT_OUTCOMES.items())
        + "\nand whether the acceptance is met: apex within "
          f"{1e3 * studies.APEX_TOLERANCE_M:g} mm and mean speed within "
          f"{studies.SPEED_TOLERANCE_MPS:g} m/s of the set point within "
          f"{studies.SETTLE_GAITS} gaits, no fall.")
    sim.add_argument("--controller", choices=tuple(CONTROLLERS), default=DEFAULT_CONTROLLER,
                     help="the controller (see 'controllers' below; the default, "
                          "monopod.controllers.DEFAULT_CONTROLLER, is the one of every "
                          "command and study; xmp2 is the paper's Table 2 as printed)")
    sim.add_argument("--terrain", type=terrain_arg, default="moderate",
                     help=f"{' | '.join(TERRAIN_PRESETS)} (Table 3; rigid: the Simple Model) "
                          "| custom key=value pairs: kg, mu_s, mu_c, c_a, n, max_lambda (see "
                          "'terrains' below)")
    sim.add_argument("--h-des", type=positive_number, default=0.33,
                     help="apex-height set point (m)")
    sim.add_argument("--xdot-des", type=float, default=0.8,
                     help="forward-speed set point (m/s): the controllers aim at it as the "
                          "apex speed (the paper's ẋ_des); the acceptance judges the mean "
                          "speed over each stride")
    sim.add_argument("--h0", type=positive_number, default=None,
                     help="initial apex height (m); default: --h-des")
    sim.add_argument("--xdot0", type=float, default=None,
                     help="initial forward speed (m/s); default: --xdot-des")
    sim.add_argument("--duration", type=positive_number, default=5.0, help="simulated time (s)")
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
                     help="save a figure (.png): apex height and apex speed per gait, torque, "
                          "leg angle")
    sim.add_argument("--animate", type=Path, default=None, metavar="FILE",
                     help=f"animate the whole run into FILE ({', '.join(ANIMATION_FORMATS)}) "
                          "at 0.1x speed "
                          "and 30 fps (see 'monopod animate --help' for windows and options)")
    sim.add_argument("--json", type=Path, default=None,
                     help="save the per-gait summary (.json), written last: an object with "
                          "'complete' (false when interrupted), 'stage' (where an interrupted "
                          "run stopped: t_s, duration_s; else null), 'status' (the run's: "
                          "'complete', 'fell at ...', 'error: ...', 'interrupted at ...'), "
                          "'verdict' (outcome, accepted, fell_at_s, apex_height_m, "
                          "mean_speed_mps, apex_speed_mps, settle_gaits, line) and 'gaits', a "
                          "list of "
                          "objects, one per gait with an apex, with keys "
                          + ", ".join(studies.GAIT_ROW_FIELDS) + " (see 'gait summary' below)")
    return sim


def run(args: argparse.Namespace) -> int:
    """`monopod simulate`: run one closed-loop simulation, print the gait table and write
    what --out, --json, --plot and --animate ask.

    Returns the exit status: 0, 1 when the robot fell, 3 when the simulator stopped, 130
    when interrupted, 143 when terminated (the partial result is still written, --json
    with "complete": false)."""
    from monopod import plotting  # matplotlib: not needed for --help

    output_path(args.out, (".npz",), "--out")
    output_path(args.json, (".json",), "--json")
    output_path(args.plot, (".png",), "--plot")
    if args.animate is not None:
        output_path(args.animate, ANIMATION_FORMATS, "--animate")
    with _progress_bar(args.duration):
        run = studies.closed_loop(args.controller, args.terrain, h_des=args.h_des,
                                  xdot_des=args.xdot_des, h0=args.h0, xdot0=args.xdot0,
                                  duration=args.duration,
                                  options=SimOptions(record=args.record,
                                                     record_every=args.record_every),
                                  **controller_options(args))
    run.result.stats["study"] = plotting.study_record(run)
    run_report.print_gait_table(run)
    if args.out:
        run_report.save_npz(run, args.out)
    if args.plot:
        plotting.save_figure(run.result.plot(), args.plot)
    if args.animate:
        try:
            info = run.result.animate(args.animate)
        except OSError as exc:
            raise ValueError(f"cannot write the animation {args.animate}: {exc}") from None
        print(f"animation: {info.path} ({info.frames} frames)")
    stopping.finish()   # the --json, written last, says whether the run is complete
    if args.json:
        run_report.save_gaits_json(run, args.json)
    status = exit_status(run.result, run.fell)
    if status in (ExitCode.INTERRUPTED, ExitCode.TERMINATED):
        print(f"interrupted: {run.result.status}; the partial result is kept in what was "
              "asked (--out, --json, --plot)", file=sys.stderr)
    elif status == ExitCode.SIMULATOR_STOPPED:
        print(f"simulator stopped: {run.error}", file=sys.stderr)
    print(run_report.verdict(run).line)
    return status


@contextmanager
def _progress_bar(duration: float):
    """A tqdm bar of simulated time on stderr while the run is on (a terminal only; shown
    after a second, so short runs print none)."""
    if not sys.stderr.isatty():
        yield
        return
    from tqdm import tqdm  # only when a bar is drawn: `monopod --help` skips it
    with tqdm(total=duration, unit="s", unit_scale=False, delay=1.0, file=sys.stderr,
              desc="simulated", bar_format="{desc} {n:.2f}/{total:g} s |{bar}| "
                                           "{rate_fmt} ETA {remaining}") as bar:
        def advance(t: float, _duration: float) -> None:
            bar.update(t - bar.n)
        with reporting_progress(advance):
            yield
