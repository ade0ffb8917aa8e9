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

CONTROLLERS = {
    "pd": "fixed flight PD (5) to a constant touchdown angle --gamma-td and a constant "
          "stance torque --stance-torque; no feedback from gait to gait, so its speed drifts",
    "raibert": "Raibert (6)-(9): foot placement for speed (k_x = {kx} s) and a constant "
               "stance torque (default {tau_dm} Nm on the DM, {tau_sm} Nm on the SM; "
               "--stance-torque sets it); no apex-height feedback",
    "mp": "MultiPart (10)-(15): touchdown angle for the apex height and constant stance "
          "torque for the speed from the nominal rigid-ground model",
    "xmp2": "x-MP-II per Table 2: equivalent k', b' measured each stance, touchdown angle "
            "(42), energy-based stance torque (43)-(50) with the energies (45), (46), slip "
            "compensation, rebound rejection (51)",
    "xmp2_full": "x-MP-II with the full energies (43), (44) that count the leg mass",
}
"""--controller choices and their one-line descriptions (the --help text; {…} filled in by
_raibert_numbers)."""


def _raibert_numbers() -> dict[str, float]:
    """Raibert's gain and default stance torques, for the help texts."""
    from monopod.controllers import raibert
    return {"kx": raibert.RAIBERT_KX, "tau_dm": raibert.RAIBERT_STANCE_TORQUE_DM,
            "tau_sm": raibert.RAIBERT_STANCE_TORQUE_SM}
NAMED_TERRAINS = ("soft", "moderate", "stiff", "rigid")
CUSTOM_KEYS = {"kg": "k_g", "k_g": "k_g", "mu_s": "mu_s", "mu_c": "mu_c", "c_a": "c_a",
               "n": "n", "max_lambda": "max_lambda"}


def custom_terrain_help() -> str:
    """The custom-terrain keys with units and defaults (from params.MODERATE)."""
    from monopod import params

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


def parse_terrain(text: str):
    """A Table-3 name, 'rigid', or a custom 'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'.

    Custom keys, units and defaults: see custom_terrain_help().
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
        raise ValueError(f"terrain = {text!r}: a custom terrain needs kg=<stiffness in N/m^n>")
    max_lambda = values.pop("max_lambda", 1.0)
    base = params.MODERATE.with_(name="custom", source="command line", **values)
    return params.permanent_deformation(base, max_lambda) if max_lambda != 1.0 else base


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
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return value


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Option defaults shown (unless None: the help says what happens then), description
    and epilog kept as written."""

    def _get_help_string(self, action):
        if action.default is None:
            return action.help
        return super()._get_help_string(action)


def _wrap(text: str, width: int = 88) -> str:
    import textwrap
    return "\n".join(textwrap.wrap(text, width))


def build_parser() -> argparse.ArgumentParser:
    from monopod.reproduce.runner import FIGURES  # a plain dict of module names: light

    from monopod.studies import GAIT_ROW_FIELDS

    numbers = _raibert_numbers()

    parser = argparse.ArgumentParser(
        prog="monopod",
        description="Monopod hopping on compliant terrains (Vasilopoulos et al., RAS 2018): "
                    "hybrid simulation, the paper's controllers, reproductions and "
                    "optimal control.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser(
        "simulate", help="simulate one closed-loop run",
        description=_wrap("Simulate the monopod under one controller on one terrain: the "
                          "Detailed Model (Table 4) on compliant terrain, the Simple Model "
                          "(Fig. 2) on 'rigid' ground. Starts at apex height --h0 with "
                          "forward speed --xdot0 and prints the per-gait apex table."),
        formatter_class=_HelpFormatter,
        epilog="controllers:\n" + "\n".join(
            f"  {name:<10} " + _wrap(text, 76).replace("\n", "\n" + " " * 13)
            for name, text in ((n, t.format(**numbers)) for n, t in CONTROLLERS.items()))
        + "\n\nterrains:\n  soft, moderate, stiff: Table 3 (Hunt-Crossley/viscoplastic "
          "ground, no permanent\n  deformation); rigid: the Simple Model's revolute foot.\n"
        + _wrap(custom_terrain_help())
        + "\n\ngait summary (the printed table and --json), one row per gait with an apex:\n"
        + "\n".join(f"  {key:<16} {text}" for key, text in GAIT_ROW_FIELDS.items())
        + "\nGait 0 starts at the initial apex and has no apex of its own in flight.\n"
          "Exit status 1 if the robot fell (body below 0.5 L or |γ| > 60°), 2 on bad input.")
    sim.add_argument("--controller", choices=tuple(CONTROLLERS), default="xmp2",
                     help="the controller (see 'controllers' below)")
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
    sim.add_argument("--gamma-td", type=float, default=None, metavar="RAD",
                     help="pd only: the touchdown leg angle (rad, from the vertical, positive "
                          "with the foot ahead of the hip); default: the neutral point of (6), "
                          "asin(xdot_des · π√(m/k) / (2 L)), with the nominal stance time")
    sim.add_argument("--stance-torque", type=float, default=None, metavar="NM",
                     help="pd and raibert: the constant stance torque (Nm, negative pushes "
                          "the body forward: positive work as γ decreases in stance); default: "
                          "the energy-neutral torque of Raibert's gait at (0.33 m, 0.8 m/s), "
                          "{tau_dm} Nm on the Detailed Model, {tau_sm} Nm on the Simple Model "
                          "(controllers/raibert.py)".format(**numbers))
    sim.add_argument("--out", type=Path, default=None,
                     help="save the full result (.npz; monopod.results.SimResult.load reads it)")
    sim.add_argument("--plot", type=Path, default=None,
                     help="save a figure (.png): apex height and speed per gait, torque, leg angle")
    sim.add_argument("--json", type=Path, default=None,
                     help="save the per-gait summary (.json): a list of objects, one per "
                          "gait with an apex, with keys " + ", ".join(GAIT_ROW_FIELDS)
                          + " (see 'gait summary' below)")

    rep = sub.add_parser("reproduce", help="reproduce the paper's figures into reproduction/",
                         description="Run the named reproductions (all when none is named) "
                                     "and update reproduction/summary.json and REPORT.md. "
                                     f"Figures: {', '.join(FIGURES)}.")
    rep.add_argument("figs", nargs="*", metavar="FIG",
                     help=f"one or more of {', '.join(FIGURES)} (default: all)")
    rep.add_argument("--out", type=Path, default=None,
                     help="output folder (default: the source tree's reproduction/, or "
                          "./reproduction for an installed wheel)")

    demo = sub.add_parser("demo", help="x-MP-II on the three Table-3 terrains (plot + table)",
                          formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    demo.add_argument("--plot", type=Path, default=Path("runs/demo.png"),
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
                          "auto = the cheapest that succeeds (crude direct, xmp2, then the "
                          "continuation). A failed solve prints IPOPT's status, exit status 4")
    opt.add_argument("--allow-slip", action="store_true",
                     help="let the foot slide after touchdown (Coulomb friction mu_c, one "
                          "sliding direction, free duration) until it sticks for the rest of "
                          "the stance, as x-MP-II's stances do; prints the slip interval")
    opt.add_argument("--out", type=Path, default=None, help="save the stride (.npz)")
    opt.add_argument("--plot", type=Path, default=None, help="save a figure (.png)")
    return parser


def controller_options(args: argparse.Namespace) -> dict[str, float]:
    """--gamma-td (pd) and --stance-torque (pd, raibert) as controller options."""
    options = {}
    if args.gamma_td is not None:
        if args.controller != "pd":
            raise ValueError(f"--gamma-td is for --controller pd, not {args.controller}")
        options["gamma_td"] = args.gamma_td
    if args.stance_torque is not None:
        if args.controller not in ("pd", "raibert"):
            raise ValueError(f"--stance-torque is for --controller pd or raibert, not "
                             f"{args.controller}")
        options["stance_torque"] = args.stance_torque
    return options


def cmd_simulate(args: argparse.Namespace) -> int:
    from monopod import studies

    run = studies.closed_loop(args.controller, args.terrain, h_des=args.h_des,
                              xdot_des=args.xdot_des, h0=args.h0, xdot0=args.xdot0,
                              duration=args.duration, **controller_options(args))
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
    runner.run(args.figs, args.out or runner.REPRODUCTION_DIR)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from monopod import studies
    studies.demo(args.plot)
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    """`monopod optimize`: solve the stride OCP, compare it with x-MP-II, print the result.

    Returns 0, or 4 when the optimisation failed (IPOPT's status is printed).
    """
    from monopod.ocp import (OcpFailed, WarmStartError, plot_comparison, solve_stride,
                             xmp2_stride)  # heavy: see the module docstring
    from monopod.ocp.problem import validate
    from monopod.params import TABLE4_ROBOT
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
        solution = solve_stride(robot, terrain, args.h_des, args.xdot_des, args.objective,
                                guess, allow_slip=args.allow_slip)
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
    print(f"  IPOPT {solution.status}, {solution.iterations} iterations, "
          f"{solution.solve_time_s:.2f} s; re-simulation defect "
          f"{solution.resimulation_defect:.2e} (max |Δ(q, q̇)|, SI)")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        solution.save(args.out)
        print(f"  wrote {args.out}")
    if args.plot:
        plot_comparison(solution, reference, robot, args.plot)
        print(f"  wrote {args.plot}")
    return 0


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
