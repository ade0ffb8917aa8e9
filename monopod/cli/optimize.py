"""`monopod optimize`: its options and what it runs."""
from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path

from monopod import stopping
from monopod.cli.common import (
    ExitCode,
    HelpFormatter,
    guess_arg,
    output_path,
    positive_integer,
    positive_number,
    terrain_arg,
)
from monopod.formats import ANIMATION_FORMATS
from monopod.ocp.design import DESIGN_PARAMETERS, normalise_design, parse_design
from monopod.ocp.problem import OBJECTIVE_UNITS, OBJECTIVES, SPEEDS, OcpSettings
from monopod.ocp.stride import (
    AUTO_BUDGET_ITERATIONS,
    AUTO_ROUTES,
    AUTO_SOLVE_ITERATIONS,
    CRUDE_ROUTES,
    GUESSES,
    ROUTES,
)

ENVELOPE_TABLE = Path("reproduction") / "envelope.parquet"
"""The envelope table a failure report reads the nearest strides from, when it exists
(relative to the working directory: the source tree's reproduction)."""


def routes_help() -> str:
    """The routes of 'auto' and 'crude' in their order, from the registry stride.ROUTES."""
    return (f"auto tries {', '.join(AUTO_ROUTES)}; crude tries {', '.join(CRUDE_ROUTES)} ("
            + "; ".join(f"{name}: {text}" for name, text in ROUTES.items()) + ")")


def add_budget_argument(parser: argparse.ArgumentParser) -> None:
    """--max-iterations: the route budget of solve_stride, in IPOPT iterations."""
    parser.add_argument(
        "--max-iterations", type=positive_integer, default=None, metavar="N",
        help=f"the budget of routes auto and crude in IPOPT iterations: no route is started "
             f"once the routes tried have spent N (default with auto: "
             f"{AUTO_BUDGET_ITERATIONS}, each solve of auto stopping after "
             f"{AUTO_SOLVE_ITERATIONS}; crude: no budget, up to {OcpSettings().max_iter} per "
             "solve). Counted in "
             "iterations, not seconds: the same command gives the same answer on a loaded "
             "machine")


def failure_report(exc, robot, terrain, h_des: float, xdot_des: float, *,
                   guess: str = "auto", max_iterations: int | None = None,
                   log=print) -> None:
    """What failed and what to do next: the cause with its evidence, the nearest set points
    on the ground where a stride exists (the envelope table ENVELOPE_TABLE when it covers the
    ground, else a short scan) and the option that raises the budget.

    Parameters
    ----------
    exc : OcpFailed
        The failure.
    robot, terrain, h_des, xdot_des :
        The failed set point (apex height in m, speed in m/s).
    guess : str
        The route asked for.
    max_iterations : int, optional
        The route budget given (--max-iterations; None: the route's default).
    log : callable
        Prints one line.
    """
    import sys

    from monopod.ocp.feasibility import Envelope
    from monopod.ocp.nearest import SCAN_BUDGET_ITERATIONS, SCAN_ITERATIONS, nearest_strides
    log(f"  cause: {exc.cause}: {exc.explanation()}")
    table = Envelope.load(ENVELOPE_TABLE) if ENVELOPE_TABLE.is_file() else None
    print(f"  looking for the nearest set points with a stride ("
          f"{'the envelope table, else ' if table else ''}a short scan: {SCAN_ITERATIONS} "
          f"IPOPT iterations per set point, {SCAN_BUDGET_ITERATIONS} in all)...",
          file=sys.stderr, flush=True)
    with scan_bar() as progress:
        nearby = nearest_strides(robot, terrain, h_des, xdot_des, envelope=table,
                                 progress=progress)
    if nearby:
        log("  a stride exists nearby at: " + "; ".join(
            f"h_des {s.h_des:g} m, xdot_des {s.xdot_des:g} m/s ({s.source})" for s in nearby))
    else:
        log("  no stride found nearby either (a short scan; not found is not proven absent)")
    budget = max_iterations if max_iterations is not None else (
        AUTO_BUDGET_ITERATIONS if guess == "auto" else "none")
    advice = {"budget": f"raise the budget: --max-iterations N (now {budget}), or "
                        f"--guess crude (up to {OcpSettings().max_iter} iterations per solve)",
              "iteration_limit": f"give each solve more iterations: --guess crude (up to "
                                 f"{OcpSettings().max_iter} per solve), with --max-iterations "
                                 "N for the routes together",
              "infeasible": "try another start (--guess crude, --guess xmp2, a saved stride "
                            "FILE.npz) or a set point above; local infeasibility from a start "
                            "is evidence, not proof, that no stride exists",
              "other": "try another start: --guess crude, --guess xmp2 or FILE.npz"}
    log(f"  next: {advice[exc.cause]}")


def design_arg(text: str) -> tuple[str, tuple[float, float]]:
    """One --design item NAME=LO:HI, checked (argparse: exit 2 on bad input)."""
    try:
        name, bounds = parse_design(text)
        normalise_design({name: bounds})
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return name, bounds


def add_parser(sub) -> argparse.ArgumentParser:
    """The `optimize` command and its options."""
    opt = sub.add_parser(
        "optimize", help="minimum-effort periodic stride by optimal control",
        description="Solve the periodic-stride optimal control problem of the Detailed Model "
                    "with CasADi Opti + IPOPT and compare it with x-MP-II's steady stride "
                    "(no ratio where x-MP-II fell, did not settle, or settles away from the "
                    "set point). Exit status 4 if the optimisation failed, 2 on bad input, "
                    "130 when interrupted (Ctrl-C) and 143 when terminated (SIGTERM): no "
                    "further route is tried and no stride file is written.",
        formatter_class=HelpFormatter)
    opt.add_argument("--terrain", type=terrain_arg, default="soft",
                     help="Table-3 name or custom key=value terrain, as for simulate "
                          "(see 'monopod simulate --help')")
    opt.add_argument("--h-des", type=positive_number, default=0.33, help="apex height (m)")
    opt.add_argument("--xdot-des", type=float, default=0.8,
                     help="forward speed (m/s), the one --speed names")
    opt.add_argument("--objective", choices=OBJECTIVES, default="effort",
                     help="effort: ∫τ² dt per stride (N² m² s); positive_work: ∫max(τγ̇, 0) "
                          "dt (J, by an epigraph slack, exact); effort_per_m: ∫τ² dt per "
                          "metre of travel (N² m s); cost_of_transport: positive work per "
                          "metre over the weight (-)")
    opt.add_argument("--design", type=design_arg, action="append", default=[],
                     metavar="NAME=LO:HI",
                     help="optimise a robot parameter with the stride within [LO, HI] (SI), "
                          "e.g. --design k=2000:20000 --design b_l=0:40; repeatable. NAME: "
                          + ", ".join(f"{k} ({v})" for k, v in DESIGN_PARAMETERS.items())
                          + ". I_l follows m_l and L (a rod of the same shape) when they are "
                          "designed and it is not; tau_max stays Table 4's bound")
    opt.add_argument("--design-starts", type=positive_integer, default=1, metavar="N",
                     help="with --design: solve from N starts of the design spread over its "
                          "bounds and keep the best (default 1: Table 4's values); the cost "
                          "can have more than one local minimum in the design")
    opt.add_argument("--design-regularization", type=float, default=0.0, metavar="W",
                     help="pull the design towards Table 4's robot: W × Σ((p − p⁰)/(HI − "
                          "LO))² added to the objective (its units; default 0, none)")
    opt.add_argument("--speed", choices=SPEEDS, default="mean",
                     help="what --xdot-des holds the stride to: mean, the stride's mean "
                          "forward speed (apex-to-apex distance over the period; the apex "
                          "speed is then free), the speed the closed-loop acceptance judges; "
                          "apex, the body's forward speed at the apex (the paper's ẋ_des). "
                          "x-MP-II's stride is compared by the same speed")
    opt.add_argument("--guess", type=guess_arg, default="auto",
                     metavar="{" + ",".join((*GUESSES, "FILE.npz")) + "}",
                     help="initial guess: crude = the spring-mass stride from the set point "
                          "alone (then, if IPOPT fails, a continuation from stiffer ground "
                          "with more friction and no permanent deformation); xmp2 = x-MP-II's "
                          "simulated steady stride; FILE.npz = a stride saved with --out; "
                          "auto = the cheapest route that succeeds. "
                          f"{routes_help()}. A failed solve prints the "
                          "cause, the nearest set points with a stride and the option that "
                          "raises the budget; exit status 4")
    add_budget_argument(opt)
    opt.add_argument("--allow-slip", action="store_true",
                     help="let the foot slide after touchdown (Coulomb friction mu_c, one "
                          "sliding direction, free duration) until it sticks for the rest of "
                          "the stance, as x-MP-II's stances do; prints the slip interval")
    opt.add_argument("--out", type=Path, default=None, help="save the stride (.npz)")
    opt.add_argument("--plot", type=Path, default=None, help="save a figure (.png)")
    opt.add_argument("--animate", type=Path, default=None, metavar="FILE",
                     help="animate the optimal stride beside x-MP-II's (when it has one) into "
                          f"FILE ({', '.join(ANIMATION_FORMATS)}) at 0.1x speed and 30 fps")
    return opt


def run(args: argparse.Namespace) -> int:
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
    names = [name for name, _ in args.design]
    if len(set(names)) != len(names):
        raise ValueError(f"--design names a parameter more than once ({names})")
    design = dict(args.design) or None
    try:
        reference = xmp2_stride(robot, terrain, args.h_des, args.xdot_des)
    except WarmStartError as exc:
        reference, no_reference = None, f"x-MP-II has no steady stride here ({exc})"
    if args.guess == "xmp2" and reference is None:
        print(f"optimize: FAILED: guess xmp2: {no_reference}")
        return 4
    guess = reference.guess if args.guess == "xmp2" else args.guess
    try:
        with route_bar():
            solution = solve_stride(robot, terrain, args.h_des, args.xdot_des,
                                    objective=args.objective, guess=guess,
                                    allow_slip=args.allow_slip, speed=args.speed,
                                    max_iterations=args.max_iterations, design=design,
                                    design_regularization=args.design_regularization,
                                    design_starts=args.design_starts)
    except OcpFailed as exc:
        print(f"optimize: FAILED (IPOPT status {exc.status}): {exc}")
        failure_report(exc, robot, terrain, args.h_des, args.xdot_des,
                       guess=args.guess if args.guess in ("auto", "crude") else "auto",
                       max_iterations=args.max_iterations)
        return ExitCode.OPTIMISATION_FAILED
    unit = OBJECTIVE_UNITS[args.objective]
    print(f"terrain {terrain.name}, h_des {args.h_des} m, xdot_des {args.xdot_des} m/s "
          f"({args.speed} speed), objective {args.objective}, guess {solution.guess_source}")
    comparison = (no_reference if reference is None else
                  reference.describe(args.h_des, args.xdot_des, args.speed))
    if design:
        comparison = "x-MP-II's stride (Table 4's robot) is not compared with a co-design"
    elif reference is not None and not hasattr(reference, args.objective):
        comparison = "x-MP-II's stride is compared by effort and positive work only"
    elif (reference is not None
            and reference.verdict(args.h_des, args.xdot_des, args.speed) == "comparable"):
        xmp2_cost = getattr(reference, args.objective)
        comparison = (f"x-MP-II {xmp2_cost:.4g} {unit} (ratio {xmp2_cost / solution.cost:.3g}; "
                      f"{comparison})")
    print(f"  optimal cost {solution.cost:.4g} {unit}; {comparison}")
    if design:
        ends = solution.on_bounds()
        print("  co-designed robot: " + ", ".join(
            f"{name} {getattr(solution.robot, name):.6g} in [{lo:g}, {hi:g}]"
            + (f" (on its {ends[name]} bound)" if name in ends else "")
            for name, lo, hi in solution.design)
            + f" (Table 4: {', '.join(f'{n} {getattr(robot, n):g}' for n in names)})")
    print(f"  peak torque {solution.peak_torque:.3f} Nm, stance {solution.stance_time:.4f} s, "
          f"period {solution.period:.4f} s, stride {solution.stride_length:.4f} m; "
          f"mean speed {solution.mean_speed:.4f} m/s, apex speed {solution.apex_speed:.4f} m/s")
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
    if args.plot:
        plot_comparison(solution, reference, solution.robot, args.plot)
        print(f"  wrote {args.plot}")
    if args.animate:
        from monopod.animate import animate_stride  # matplotlib's writers: only when asked
        info = animate_stride(solution, reference, args.animate, robot=solution.robot)
        print(f"animation: {info.path} ({info.frames} frames)")
    stopping.finish()   # the stride file, written last, is only ever a finished solve's
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        solution.save(args.out)
        print(f"  wrote {args.out}")
    return 0


@contextmanager
def _started_bar(noun: str):
    """A tqdm bar on stderr (a terminal only) counting the `noun`s started and the time
    spent: yields `start(description)`, which counts one more and redraws the bar at once
    with its description (a bar that waited for its second update would stay hidden
    through a single long first step); None off a terminal."""
    if not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm  # only when a bar is drawn: `monopod --help` skips it
    with tqdm(unit=noun, file=sys.stderr,
              bar_format="{desc}{n} " + noun + "(s) started, {elapsed}") as bar:
        def start(description: str) -> None:
            bar.update(1)
            bar.set_description(description)   # redrawn now, with the count
        yield start


@contextmanager
def route_bar():
    """The routes of solve_stride started, the current one's name (optimize, compare):
    _started_bar."""
    from monopod.ocp.stride import reporting_routes

    with _started_bar("route") as start:
        if start is None:
            yield
            return
        with reporting_routes(lambda name: start(f"route {name}")):
            yield


@contextmanager
def scan_bar():
    """The set points of the scan for the nearest strides started (_started_bar): yields
    nearest_strides' `progress` callback (None off a terminal)."""
    with _started_bar("set point") as start:
        yield None if start is None else (
            lambda set_point: start(f"scan h_des {set_point[0]:g} m, xdot_des "
                                    f"{set_point[1]:g} m/s"))
