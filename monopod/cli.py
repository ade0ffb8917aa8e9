"""The `monopod` command line: simulate, reproduce, demo, optimize.

    monopod simulate --controller xmp2 --terrain soft --h-des 0.33 --xdot-des 0.8 \\
                     --duration 5 --out run.npz --plot run.png --json gaits.json
    monopod simulate --terrain kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2
    monopod reproduce fig10 fig12
    monopod demo
    monopod optimize --terrain soft --objective effort --out stride.npz --plot stride.png

Heavy modules (the simulator, matplotlib, the optimal-control engine) are imported inside
the handlers, so `--help` is instant.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

CONTROLLERS = ("pd", "raibert", "mp", "xmp2", "xmp2_full")
NAMED_TERRAINS = ("soft", "moderate", "stiff", "rigid")
CUSTOM_KEYS = {"kg": "k_g", "k_g": "k_g", "mu_s": "mu_s", "mu_c": "mu_c", "c_a": "c_a",
               "n": "n", "max_lambda": "max_lambda"}


def parse_terrain(text: str):
    """A Table-3 name, 'rigid', or a custom 'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'.

    Custom keys: kg (N/m^n, required), mu_s, mu_c (-, default those of Table 3's moderate
    ground), c_a (s/m, default 0.2), n (default 1.5), max_lambda (>= 1: permanent
    deformation by (20) with a = max_lambda − 1, β = 1; default 1, no deformation).
    """
    from monopod import params

    if text in params.TABLE3_TERRAINS:
        return params.TABLE3_TERRAINS[text]
    if text == "rigid":
        return params.RIGID
    if "=" not in text:
        raise ValueError(f"terrain = {text!r} must be one of {NAMED_TERRAINS} or "
                         "key=value pairs such as 'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'")
    values: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in CUSTOM_KEYS:
            raise ValueError(f"terrain item {item!r}: keys are {sorted(set(CUSTOM_KEYS))}")
        try:
            values[CUSTOM_KEYS[key]] = float(value)
        except ValueError:
            raise ValueError(f"terrain {key} = {value!r} is not a number") from None
    if "k_g" not in values:
        raise ValueError(f"terrain = {text!r}: a custom terrain needs kg=<stiffness in N/m>")
    max_lambda = values.pop("max_lambda", 1.0)
    base = params.MODERATE.with_(name="custom", source="command line", **values)
    return params.permanent_deformation(base, max_lambda) if max_lambda != 1.0 else base


def _terrain_arg(text: str):
    try:
        return parse_terrain(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="monopod",
        description="Monopod hopping on compliant terrains (Vasilopoulos et al., RAS 2018): "
                    "hybrid simulation, the paper's controllers, reproductions and "
                    "optimal control.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser(
        "simulate", help="simulate one closed-loop run",
        description="Simulate the monopod under one controller on one terrain. The Detailed "
                    "Model (Table 4) on compliant terrain; the Simple Model (Fig. 2) on "
                    "'rigid' ground. Starts at apex height --h0 with speed --xdot0.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sim.add_argument("--controller", choices=CONTROLLERS, default="xmp2",
                     help="pd: fixed flight PD (5) + constant stance torque; raibert: (6)-(9); "
                          "mp: MultiPart (10)-(15); xmp2: x-MP-II, Table 2 (energies (45), "
                          "(46)); xmp2_full: x-MP-II with the full energies (43), (44) that "
                          "count the leg mass")
    sim.add_argument("--terrain", type=_terrain_arg, default="moderate",
                     help="soft | moderate | stiff (Table 3) | rigid (Simple Model) | custom "
                          "'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2' (also c_a, n)")
    sim.add_argument("--h-des", type=_positive, default=0.33, help="apex-height set point (m)")
    sim.add_argument("--xdot-des", type=float, default=0.8, help="forward-speed set point (m/s)")
    sim.add_argument("--h0", type=_positive, default=None,
                     help="initial apex height (m); default --h-des")
    sim.add_argument("--xdot0", type=float, default=None,
                     help="initial forward speed (m/s); default --xdot-des")
    sim.add_argument("--duration", type=_positive, default=5.0, help="simulated time (s)")
    sim.add_argument("--out", type=Path, default=None, help="save the full result (.npz)")
    sim.add_argument("--plot", type=Path, default=None, help="save a figure (.png)")
    sim.add_argument("--json", type=Path, default=None,
                     help="save the per-gait summary: a list of objects with apex_height_m, "
                          "apex_speed_mps, ...")

    rep = sub.add_parser("reproduce", help="reproduce the paper's figures into reproduction/",
                         description="Run the named reproductions (all when none is named) "
                                     "and update reproduction/summary.json and REPORT.md.")
    rep.add_argument("figs", nargs="*", metavar="FIG", help="e.g. fig2 fig10 (default: all)")

    demo = sub.add_parser("demo", help="x-MP-II on the three Table-3 terrains (plot + table)",
                          formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    demo.add_argument("--plot", type=Path, default=Path("runs/demo.png"),
                      help="where to save the figure")

    opt = sub.add_parser(
        "optimize", help="minimum-effort periodic stride by optimal control (issue 5)",
        description="Solve the periodic-stride optimal control problem of the Detailed Model "
                    "with CasADi Opti + IPOPT and compare it with x-MP-II.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    opt.add_argument("--terrain", type=_terrain_arg, default="soft",
                     help="Table-3 name or custom key=value terrain, as for simulate")
    opt.add_argument("--h-des", type=_positive, default=0.33, help="apex height (m)")
    opt.add_argument("--xdot-des", type=float, default=0.8, help="forward speed (m/s)")
    opt.add_argument("--objective", choices=("effort", "positive_work"), default="effort",
                     help="effort: ∫τ² dt; positive_work: ∫max(τγ̇, 0) dt (smoothed)")
    opt.add_argument("--out", type=Path, default=None, help="save the stride (.npz)")
    opt.add_argument("--plot", type=Path, default=None, help="save a figure (.png)")
    return parser


def cmd_simulate(args: argparse.Namespace) -> int:
    from monopod import studies

    run = studies.closed_loop(args.controller, args.terrain, h_des=args.h_des,
                              xdot_des=args.xdot_des, h0=args.h0, xdot0=args.xdot0,
                              duration=args.duration)
    studies.print_gait_table(run)
    if args.out:
        studies.save_npz(run, args.out)
    if args.json:
        studies.save_gaits_json(run, args.json)
    if args.plot:
        from monopod import plotting
        plotting.plot_run(run, args.plot)
    return 0 if not run.fell else 1


def cmd_reproduce(args: argparse.Namespace) -> int:
    from monopod.reproduce import runner
    runner.run(args.figs)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from monopod import studies
    studies.demo(args.plot)
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    from monopod import ocp  # provided by the optimal-control study (issue 5)
    return int(ocp.cli_optimize(args) or 0)


HANDLERS = {"simulate": cmd_simulate, "reproduce": cmd_reproduce, "demo": cmd_demo,
            "optimize": cmd_optimize}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return HANDLERS[args.command](args)
    except ValueError as exc:
        print(f"monopod {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
