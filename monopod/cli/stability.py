"""`monopod stability`: its options and what it runs."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from monopod import stability, stopping
from monopod.cli.common import (
    HelpFormatter,
    output_path,
    positive_number,
    terrain_arg,
    wrap,
)
from monopod.controllers import CONTROLLERS, DEFAULT_CONTROLLER
from monopod.params import TERRAIN_PRESETS
from monopod.results import SimulationError, SimulationInterrupted


def add_parser(sub) -> argparse.ArgumentParser:
    """The `stability` command and its options."""
    stab = sub.add_parser(
        "stability", help="Floquet multipliers of a controller's steady gait",
        description=wrap("Settle the controller at the set points, then linearise the "
                          "apex-to-apex return map of the closed loop by central finite "
                          "differences on the simulator (robot apex height and speed, the "
                          "program in force, the controller's gait-to-gait memory) and print "
                          "its eigenvalues, the Floquet multipliers: all |mu| < 1 is a stable "
                          "gait. Detailed Model on compliant ground only."),
        formatter_class=HelpFormatter,
        epilog="Exit status 0 when computed (stable or not; see the printed verdict), 1 if "
               "the settling run fell, 2 on bad input, 3 if the simulator stopped, 130 when "
               "interrupted (Ctrl-C), 143 when terminated (SIGTERM); --json is written only "
               "for a finished computation.")
    stab.add_argument("--controller", choices=tuple(CONTROLLERS), default=DEFAULT_CONTROLLER,
                      help="the controller (see 'monopod simulate --help'; the default is "
                           "every command's, monopod.controllers.DEFAULT_CONTROLLER)")
    stab.add_argument("--terrain", type=terrain_arg, default="moderate",
                      help=f"{' | '.join(p for p in TERRAIN_PRESETS if p != 'rigid')} "
                           "(Table 3) or custom key=value pairs, as for simulate")
    stab.add_argument("--h-des", type=positive_number, default=0.33,
                      help="apex-height set point (m)")
    stab.add_argument("--xdot-des", type=float, default=0.8,
                      help="forward-speed set point (m/s), the controller's apex-speed target")
    stab.add_argument("--settle-gaits", type=int, default=stability.SETTLE_GAITS,
                      help="gaits simulated before the steady apex is taken")
    stab.add_argument("--gaits", type=int, default=1, metavar="N",
                      help="linearise the return map over N gaits (the multipliers printed "
                           "are that map's eigenvalues; the largest |mu| is per gait, its "
                           "N-th root). The per-gait value depends on N where the section "
                           "misses some state or the map has a kink (it rises from 0.53 to "
                           "0.66 for xmp2_robust on soft ground from N = 1 to 2): compare")
    stab.add_argument("--json", type=Path, default=None,
                      help="save the result (.json, only when computed: \"complete\": true): "
                           "set points, steady apex, coordinates, "
                           "max_abs_multiplier, multipliers as [real, imaginary]")
    return stab


def run(args: argparse.Namespace) -> int:
    """`monopod stability`: the Floquet multipliers of the steady gait at the set points,
    printed and written to --json.

    Returns 0, 1 when no steady gait was found because the robot fell, 3 when the
    simulator stopped or no steady gait was reached."""
    output_path(args.json, (".json",), "--json")
    try:
        from tqdm import tqdm  # only when a bar is drawn: `monopod --help` skips it
        with tqdm(unit="run", file=sys.stderr, disable=not sys.stderr.isatty(),
                  desc="settling and perturbed runs") as bar:
            def progress(done: int, total: int) -> None:
                bar.total = total
                bar.update(done - bar.n)
            result = stability.floquet_multipliers(args.controller, args.terrain, args.h_des,
                                                   args.xdot_des, settle_gaits=args.settle_gaits,
                                                   gaits=args.gaits, progress=progress)
    except SimulationInterrupted:   # the command's exit status says which signal
        raise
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
    if result.gaits > 1:
        print(f"eigenvalues of the {result.gaits}-gait map (largest |mu| per gait: the "
              f"{result.gaits}-th root of the largest):")
    for mu in result.multipliers:
        print(f"  mu = {mu.real:+.4f} {mu.imag:+.4f}i   |mu| = {abs(mu):.4f}")
    print(f"largest |mu| = {result.max_abs:.4f}: "
          + ("stable" if result.max_abs < 1.0 else "NOT stable")
          + ("" if result.periodic else
             f" (NOT a steady gait: one more gait moves the apex by "
             f"{result.period_residual[0]:+.2e} m, {result.period_residual[1]:+.2e} m/s; "
             "the map is linearised where the run stands)"))
    stopping.finish()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        temporary = args.json.with_name(f".{args.json.name}.tmp")
        temporary.write_text(json.dumps({"complete": True, **result.to_dict()}, indent=1)
                             + "\n")
        temporary.replace(args.json)
    return 0
