"""`monopod compare`: its options and what it runs."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from monopod.cli.common import (
    ExitCode,
    HelpFormatter,
    output_path,
    positive_number,
    terrain_arg,
    wrap,
)
from monopod.cli.optimize import add_budget_argument, failure_report, route_bar
from monopod.comparison import COMPARE_DURATION_S, OPTIMUM
from monopod.controllers import CONTROLLERS
from monopod.studies import APEX_TOLERANCE_M, SETTLE_GAITS, SPEED_TOLERANCE_MPS, TAIL_GAITS


def controllers_arg(text: str) -> tuple[str, ...]:
    """--controllers: comma-separated registry names."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"{text!r}: each controller must be one of "
                                         f"{', '.join(CONTROLLERS)}")
    return names


def add_parser(sub) -> argparse.ArgumentParser:
    """The `compare` command and its options."""
    cmp = sub.add_parser(
        "compare", help="the effort-optimal stride beside every controller at one set point",
        description=wrap(
            "At one set point and ground, solve the minimum-effort periodic stride (as "
            "'monopod optimize', route auto, held to the mean forward speed --xdot-des) and "
            "run each controller from an apex at the set "
            f"point for --duration s; print one table (and --json): effort per stride ∫τ² dt "
            f"(N²m²s, the measure the optimum minimises; a controller's mean over its last "
            f"{TAIL_GAITS} strides), the ratio to the optimum (only where the controller "
            f"holds the set point: no fall, mean apex error < {1e3 * APEX_TOLERANCE_M:g} mm "
            f"and mean-speed error < {SPEED_TOLERANCE_MPS:g} m/s over those gaits), the peak "
            f"torque, the apex height, the mean speed (apex-to-apex distance over the period) "
            f"and the apex speed held, the fall, and the acceptance (settled "
            f"within {SETTLE_GAITS} gaits). Exit status 4 when the optimisation failed (the "
            "controllers' rows are still printed), 2 on bad input, 130 interrupted."),
        formatter_class=HelpFormatter,
        epilog="controllers: " + ", ".join(CONTROLLERS) + " (monopod.controllers.CONTROLLERS)")
    cmp.add_argument("--terrain", type=terrain_arg, default="soft",
                     help="Table-3 name or custom key=value terrain, as for simulate "
                          "(see 'monopod simulate --help')")
    cmp.add_argument("--h-des", type=positive_number, default=0.33, help="apex height (m)")
    cmp.add_argument("--xdot-des", type=float, default=0.8,
                     help="mean forward speed over the stride (m/s), as judged; the "
                          "controllers aim at it as their apex speed")
    cmp.add_argument("--controllers", type=controllers_arg, default=None, metavar="A,B,...",
                     help="the controllers to compare, comma-separated (default: every "
                          "controller that runs on the Detailed Model: "
                          + ", ".join(CONTROLLERS) + ")")
    cmp.add_argument("--duration", type=positive_number, default=COMPARE_DURATION_S,
                     help="simulated time of each controller's run (s)")
    add_budget_argument(cmp)
    cmp.add_argument("--json", type=Path, default=None, metavar="FILE",
                     help="write the table as JSON (SI units, one object per row)")
    return cmp


def run(args: argparse.Namespace) -> int:
    """`monopod compare`: the optimum and the controllers side by side.

    Returns 0, or 4 when the optimisation failed (the controllers' rows are printed).
    """
    from monopod.comparison import compare
    from monopod.ocp.problem import validate
    from monopod.params import TABLE4_ROBOT
    output_path(args.json, (".json",), "--json")
    robot, terrain = TABLE4_ROBOT, args.terrain
    validate(robot, terrain, args.h_des, args.xdot_des, "effort")
    with route_bar():
        result = compare(robot, terrain, args.h_des, args.xdot_des,
                         controllers=args.controllers, duration=args.duration,
                         max_iterations=args.max_iterations)
    print(f"terrain {terrain.name}, h_des {args.h_des} m, xdot_des {args.xdot_des} m/s; "
          f"effort per stride ∫τ² dt, ratio to the {OPTIMUM} stride where the set point is "
          "held; mean: the mean forward speed over the stride (judged), apex: the speed at "
          "the apex")
    print(result.table())
    if args.json:
        args.json.write_text(json.dumps(result.to_dict(), indent=1) + "\n")
        print(f"wrote {args.json}")
    if result.failure is not None:
        print(f"compare: the optimisation FAILED (IPOPT status {result.failure.status}): "
              f"{result.failure}")
        failure_report(result.failure, robot, terrain, args.h_des, args.xdot_des,
                       max_iterations=args.max_iterations)
        return ExitCode.OPTIMISATION_FAILED
    return ExitCode.OK
