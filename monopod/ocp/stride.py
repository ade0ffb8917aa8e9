"""The study entry point: solve the periodic-stride OCP from any guess, check it in the
simulator.

Routes to an initial guess (solve_stride's `guess`):

- 'crude': from the set point alone, the spring-mass (SLIP) stride of guesses.slip_guess,
  solved directly; if IPOPT fails, by continuation: the same problem first on easier
  ground (stiffer, with more friction, no permanent deformation) and then, warm-started
  from each solution, in CONTINUATION_STEPS steps to the target terrain.
  On deforming ground (without slip) the replay route comes first (solve_by_replay: the
  stride of the same ground without permanent deformation, replayed on the target; when
  that replay recompresses, the stride with its recompressions modelled, else the target
  solved from the elastic stride itself; then on to the SLIP stride). Below SPEED_START_MPS
  the continuation in speed comes after the SLIP stride (solve_by_speed).
- 'xmp2': x-MP-II's simulated steady stride (guesses.xmp2_stride).
- 'auto': the cheapest route that succeeds: (on deforming ground the replay route,) the
  SLIP stride solved directly, then x-MP-II's stride, then xmp2_robust's held gait
  (guesses.held_gait_guess, with its recompressions), then the continuation; no route is
  started once the routes before have spent AUTO_BUDGET_ITERATIONS IPOPT iterations.
- a .npz file saved by StrideSolution.save, a StrideGuess, or a StrideSolution.

The routes' names (ROUTES) are those the failure messages give.

On ground with permanent deformation one impact instance per stance is the first model; when
the open-loop replay of that optimum recompresses (and so misses the stride), the stance is
solved again with the replay's number of recompressions modelled (StrideProblem's
recompressions, up to MAX_RECOMPRESSIONS), from the replay itself cut at its events
(guesses.guess_from_replay).

A solve that fails raises OcpFailed (IPOPT's status attached); it never returns a stride.
"""
from __future__ import annotations

import contextvars
import math
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca
import numpy as np

from monopod import stopping
from monopod.ocp.design import design_starts as design_starts_of
from monopod.ocp.design import regularisation_value
from monopod.ocp.guesses import (
    guess_from_replay,
    guess_from_solution,
    held_gait_guess,
    load_guess,
    slip_guess,
    xmp2_stride,
)
from monopod.ocp.problem import MAX_RECOMPRESSIONS, OcpSettings, StrideProblem
from monopod.ocp.resimulation import check_resimulation, resimulate
from monopod.ocp.solution import (
    NO_GUESS,
    NOT_TRIED,
    OcpFailed,
    ResimulationFailed,
    RouteAttempt,
    StrideGuess,
    StrideSolution,
    WarmStartError,
)
from monopod.ocp.solver import DirectCollocation, count_iterations
from monopod.ocp.transcription import load_functions
from monopod.params import DetailedModelParams, Terrain, constant
from monopod.terrain import CONTACT_RADIUS_M

SPEED_START_MPS = 0.3
"""Below this forward speed (m/s) the crude route also continues in speed from here: the
spring-mass stride of a slow set point is nearly vertical, where the hip torque does almost
no work (τ γ̇ with γ̇ ≈ 0), and IPOPT finds no direction that pumps energy."""
GUESSES = ("auto", "crude", "xmp2")
"""The named guess routes (besides a .npz path, a StrideGuess or a StrideSolution)."""
ROUTES = {
    "replay": "on deforming ground, the stride of the same ground without permanent "
              "deformation, replayed with its recompressions",
    "slip": "the spring-mass (SLIP) stride of the set point, solved directly",
    "speed": f"below {SPEED_START_MPS:g} m/s, a continuation in speed from {SPEED_START_MPS:g} m/s",
    "xmp2": "x-MP-II's simulated steady stride",
    "held_gait": "xmp2_robust's held gait, with its recompressions",
    "continuation": "a continuation from stiffer ground with more friction and no permanent "
                    "deformation",
}
"""The routes to an initial guess that 'auto' and 'crude' try, in the order they try them
(the failure messages and `monopod optimize --help` name them from here)."""
AUTO_ROUTES = ("replay", "slip", "speed", "xmp2", "held_gait", "continuation")
CRUDE_ROUTES = ("replay", "slip", "speed", "continuation")
"""The routes of 'auto' and 'crude' (replay only on deforming ground without slip, speed
only below SPEED_START_MPS)."""
CONTINUATION_STEPS = 3
"""Solves from the easy terrain to the target, the target included."""
EASY_K_G = 400_000.0
"""Ground stiffness (N/m^n) where the continuation starts when the target is softer
(Table 3's stiff ground)."""
EASY_MU_S = 1.0
"""Static friction where the continuation starts when the target has less (-)."""
AUTO_SOLVE_ITERATIONS = 300
"""IPOPT's iteration limit per solve of the 'auto' route when the caller gives no settings.
On the reproductions' set points (Fig. 12's segments, the map's strides) every solve of the
route that converged did so within 120 iterations."""
AUTO_ROUTE_SETTINGS = OcpSettings(max_iter=AUTO_SOLVE_ITERATIONS)
"""IPOPT's limits per solve of the 'auto' route when the caller gives no settings: the
iteration limit; the wall-time limit is OcpSettings' backstop."""
AUTO_BUDGET_ITERATIONS = 2 * AUTO_SOLVE_ITERATIONS
"""The 'auto' route starts no further route once the routes before have spent this many
IPOPT iterations (two failed solves), so that a set point without a stride fails within
about AUTO_BUDGET_ITERATIONS plus one solve's limit, not after every route; counted in
iterations, not seconds, so the same call gives the same answer on a loaded machine."""
REPLAY_SETTINGS = OcpSettings(max_iter=400, max_wall_time_s=120.0)
"""IPOPT's least limits of the replay route's solve with recompressions modelled. Its start,
the replay, is far from feasible; with every recompression of the replay modelled it
converges in about 65 iterations on stiff deforming ground (k_g 5e5, max λ 2-3), while a
stance modelled with fewer recompressions than the replay shows does not converge at all.
The limit is in iterations; the wall time is a backstop."""


def continuation_terrains(terrain: Terrain, *, steps: int = CONTINUATION_STEPS) -> list[Terrain]:
    """Terrains from easy to `terrain`: k_g geometrically from max(k_g, EASY_K_G), μ_s
    linearly from max(μ_s, EASY_MU_S), λ_r^1 linearly from 1 (no permanent deformation).

    Parameters
    ----------
    terrain : Terrain
        The target.
    steps : int
        Number of terrains (>= 1); the last is `terrain` itself.

    Returns
    -------
    list of Terrain
    """
    if steps < 1:
        raise ValueError(f"steps = {steps!r} must be >= 1")
    k_start, mu_start = max(terrain.k_g, EASY_K_G), max(terrain.mu_s, EASY_MU_S)
    lambda_end = float(terrain.lambda_r(1))
    out = []
    for i in range(1, steps):
        s = (i - 1) / (steps - 1)     # 0 at the easiest step
        mu_s = mu_start + s * (terrain.mu_s - mu_start)
        out.append(replace(terrain, name=f"{terrain.name} (continuation {i}/{steps})",
                           k_g=k_start * (terrain.k_g / k_start) ** s, mu_s=mu_s,
                           mu_c=min(terrain.mu_c, mu_s),
                           fixed_lambda=1.0 + s * (lambda_end - 1.0)))
    return [*out, terrain]


def _solve_once(problem: StrideProblem, guess: StrideGuess, *, resimulate_check: bool,
                functions: dict[str, ca.Function], tried: tuple[int, ...] = ()) -> StrideSolution:
    """One transcription, one IPOPT solve from `guess`, the re-simulation check. On ground
    with permanent deformation, a replay that misses because the stance recompresses more
    (or fewer) times than modelled is solved again with the replay's count modelled (at most
    MAX_RECOMPRESSIONS, each count once: `tried`), warm-started from the replay; a stride
    that advances less than the contact radius lands in its own crater and is solved again
    in place (crater memory)."""
    solution = DirectCollocation(problem, functions=functions).solve(guess)
    if problem.plastic and abs(solution.stride_length) <= CONTACT_RADIUS_M:
        return _solve_once(replace(problem, in_place=True),
                           guess_from_solution(solution, source=f"{guess.source}+crater"),
                           resimulate_check=resimulate_check, functions=functions)
    if resimulate_check:
        try:
            check_resimulation(solution, solution.robot, problem.terrain,
                               tolerance=problem.settings.max_resimulation_defect)
        except ResimulationFailed as exc:
            seen = min(exc.events.get("recompression", 0), MAX_RECOMPRESSIONS)
            tried = (*tried, problem.recompressions)
            if not (problem.plastic and not problem.allow_slip and seen not in tried):
                raise
            replay = resimulate(solution, solution.robot, problem.terrain)[1]["result"]
            return _solve_once(replace(problem, recompressions=seen),
                               guess_from_replay(replay, seen, f"{guess.source}+replay"),
                               resimulate_check=resimulate_check, functions=functions,
                               tried=tried)
    return solution


def recompressions_of(guess: StrideGuess) -> int:
    """Recompressions the phases of a guess model (0 for PHASES or SLIP_PHASES)."""
    return sum(name.startswith("recompression") for name in guess.phases)


def solve_by_replay(problem: StrideProblem, *, resimulate_check: bool = True,
                    functions: dict[str, ca.Function] | None = None) -> StrideSolution:
    """On deforming ground, the stride from the stride of the same ground without permanent
    deformation: with its recompressions modelled when its replay recompresses, else solved
    from it directly.

    On stiff ground the leg mass rings on the ground: ẏ_g changes sign several times per
    stance, so a stance with one impact instance (monotone branches of (18)) has no
    solution there. The stride of the same k_g without permanent deformation (where those
    sign changes are free) is solved by the crude route, replayed open loop on the target
    terrain, cut at the replay's events with its recompressions (at most
    MAX_RECOMPRESSIONS), and solved with that many modelled.

    Parameters
    ----------
    problem : StrideProblem
        The stride on the deforming ground, without slip; its recompressions are the
        replay's. The elastic stride and the stride without recompressions are solved with
        its settings, the stride with recompressions with their iteration and time limits
        raised to REPLAY_SETTINGS's at least.
    resimulate_check, functions :
        As for solve_stride.

    Returns
    -------
    StrideSolution
        guess_source 'slip+elastic+replay' (recompressions modelled) or 'slip+elastic'.

    Raises
    ------
    OcpFailed
        A solve failed.
    ValueError
        problem.allow_slip is set.
    """
    if problem.allow_slip:
        raise ValueError("allow_slip = True: the replay route models a stance without slip")
    functions = functions or load_functions()
    terrain = problem.terrain
    elastic = replace(terrain, name=f"{terrain.name} (no permanent deformation)",
                      model="hunt_crossley", a=constant(0.0))
    base = _solve_by_routes(replace(problem, terrain=elastic, recompressions=0,
                                    in_place=False), "crude",
                            resimulate_check=False, functions=functions)
    replay = resimulate(base, base.robot, terrain)[1]["result"]
    seen = min(sum(e.kind == "recompression" for e in replay.events), MAX_RECOMPRESSIONS)
    if seen == 0:   # one impact instance: the elastic stride itself is the start
        return _solve_once(replace(problem, recompressions=0),
                           guess_from_solution(base, source="slip+elastic"),
                           resimulate_check=resimulate_check, functions=functions)
    guess = guess_from_replay(replay, seen, "slip+elastic+replay")
    limits = problem.settings
    limits = replace(limits, max_iter=max(limits.max_iter, REPLAY_SETTINGS.max_iter),
                     max_wall_time_s=max(limits.max_wall_time_s,
                                         REPLAY_SETTINGS.max_wall_time_s))
    return _solve_once(replace(problem, settings=limits, recompressions=seen), guess,
                       resimulate_check=resimulate_check, functions=functions)


def solve_by_continuation(problem: StrideProblem, *, guess: StrideGuess | None = None,
                          resimulate_check: bool = True,
                          functions: dict[str, ca.Function] | None = None,
                          steps: int = CONTINUATION_STEPS) -> StrideSolution:
    """Solve `problem` on continuation_terrains(problem.terrain), each solve warm-started
    from the last.

    Parameters
    ----------
    problem : StrideProblem
        The stride on the target terrain.
    guess : StrideGuess, optional
        The first step's guess (default the SLIP stride on the easiest terrain).
    resimulate_check, functions :
        As for solve_stride.
    steps : int
        Number of terrains, the target included.

    Returns
    -------
    StrideSolution
        The target's stride (guess_source ends in '+continuation'); only the last step is
        re-simulated.

    Raises
    ------
    OcpFailed
        A step failed (its message names the step).
    """
    functions = functions or load_functions()
    terrains = continuation_terrains(problem.terrain, steps=steps)
    guess = guess or slip_guess(problem.robot, terrains[0], problem.h_des, problem.xdot_des)
    source, spent = guess.source, 0.0
    for i, step in enumerate(terrains):
        last = i == len(terrains) - 1
        try:
            solution = _solve_once(replace(problem, terrain=step), guess,
                                   resimulate_check=resimulate_check and last,
                                   functions=functions)
        except OcpFailed as exc:
            exc.args = (f"continuation step {i + 1}/{len(terrains)} ({step.name}): {exc}",)
            raise
        spent += solution.solve_time_s
        guess = guess_from_solution(solution, source=f"{source}+continuation")
    solution.guess_source, solution.solve_time_s = f"{source}+continuation", spent
    return solution


SPEED_STEPS = 3
"""Solves from SPEED_START_MPS to the target speed, the target included."""


def solve_by_speed(problem: StrideProblem, *, resimulate_check: bool = True,
                   functions: dict[str, ca.Function] | None = None) -> StrideSolution:
    """A slow stride by continuation in speed: the spring-mass stride solved at
    SPEED_START_MPS, then SPEED_STEPS solves down to problem.xdot_des, each warm-started
    from the last.

    Parameters
    ----------
    problem : StrideProblem
        The stride at the target speed (xdot_des < SPEED_START_MPS); its recompressions are
        the guess's.
    resimulate_check, functions :
        As for solve_stride.

    Returns
    -------
    StrideSolution
        guess_source 'slip+speed'; only the last step is re-simulated.

    Raises
    ------
    OcpFailed
        A step failed.
    """
    functions = functions or load_functions()
    guess = slip_guess(problem.robot, problem.terrain, problem.h_des, SPEED_START_MPS)
    speeds = np.linspace(SPEED_START_MPS, problem.xdot_des, SPEED_STEPS + 1)
    for i, speed in enumerate(speeds):
        last = i == len(speeds) - 1
        step = replace(problem, xdot_des=float(speed),
                       recompressions=0 if problem.allow_slip else recompressions_of(guess))
        solution = _solve_once(step, guess, resimulate_check=resimulate_check and last,
                               functions=functions)
        guess = guess_from_solution(solution, source="slip+speed")
    solution.guess_source = "slip+speed"
    return solution


def _xmp2_guess(problem: StrideProblem) -> StrideGuess:
    return xmp2_stride(problem.robot, problem.terrain, problem.h_des, problem.xdot_des).guess


def solve_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float, xdot_des: float,
                 *, objective: str = "effort",
                 guess: str | Path | StrideGuess | StrideSolution = "auto",
                 settings: OcpSettings | None = None, resimulate_check: bool = True,
                 functions: dict[str, ca.Function] | None = None,
                 allow_slip: bool = False, budget_s: float | None = None,
                 max_iterations: int | None = None, speed: str = "mean",
                 design: dict[str, tuple[float, float]] | None = None,
                 design_regularization: float = 0.0,
                 design_starts: int = 1) -> StrideSolution:
    """Solve the periodic-stride OCP and re-simulate the result open loop.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    terrain : Terrain
        A compliant terrain.
    h_des : float
        Apex height target (m).
    xdot_des : float
        Forward speed target (m/s), as `speed` says.
    objective : str
        One of problem.OBJECTIVES: 'effort' (∫τ² dt per stride, N² m² s), 'positive_work'
        (∫max(τγ̇, 0) dt, J), 'effort_per_m' (∫τ² dt per metre of travel, N² m s) or
        'cost_of_transport' (positive work per metre over the weight, -).
    guess : str, Path, StrideGuess or StrideSolution
        'auto', 'crude', 'xmp2' (see the module docstring), a .npz file saved by
        StrideSolution.save, a StrideGuess, or a StrideSolution to warm-start from.
    settings : OcpSettings, optional
        Mesh and solver settings. Without them the 'auto' route solves with
        AUTO_ROUTE_SETTINGS and starts no route after AUTO_BUDGET_ITERATIONS (a set point
        without a stride fails within a few hundred iterations), its replay route with
        REPLAY_SETTINGS; the 'crude' route solves with OcpSettings(), its replay route as
        the 'auto' route's.
    resimulate_check : bool
        Replay the optimal torque in the simulator and reject a stride it does not
        reproduce within settings.max_resimulation_defect.
    functions : dict, optional
        The generated Functions (transcription.load_functions()), to reuse across solves.
    allow_slip : bool
        Let the foot slide after touchdown (StrideProblem's allow_slip); the slip interval
        is StrideSolution.slip_interval.
    budget_s : float, optional
        With 'auto' or 'crude': start no further route once this much wall time (s) has
        passed (default none; the envelope's crude checks time themselves so).
    max_iterations : int, optional
        With 'auto' or 'crude': start no further route once the routes tried have spent
        this many IPOPT iterations (default: AUTO_BUDGET_ITERATIONS for 'auto' without
        settings, else none).
    speed : str
        What xdot_des holds the stride to (problem.SPEEDS): 'mean' (the default), the
        stride's mean forward speed (StrideSolution.mean_speed, the speed the closed-loop
        acceptance judges), or 'apex', the body's forward speed at the apex
        (StrideSolution.apex_speed, the paper's ẋ_des).
    design : dict, optional
        Robot parameters optimised with the stride, name → (lo, hi) in SI units, e.g.
        {"k": (2000, 20000), "b_l": (0, 40)} (monopod.ocp.design.DESIGN_PARAMETERS; I_l
        follows m_l and L when they are designed and it is not). Default none. Every route
        starts the design at `robot` (clipped into the bounds).
    design_regularization : float
        Weight of a pull of the design towards `robot` (monopod.ocp.design); 0, the
        default, is none.
    design_starts : int
        With a design: solve from this many starts spread over the bounds
        (design.design_starts; 1, the default: the robot's own values) and return the
        lowest cost. A start is the robot at the start's values, whose guesses (the
        spring-mass stride, x-MP-II's) start the routes; with design_regularization only
        the design variables start there. IPOPT finds a local optimum: on stiff ground the
        effort has more than one local minimum in k, and on deforming ground each number of
        recompressions in the stance is a stride family of its own.

    Returns
    -------
    StrideSolution
        The optimum, with resimulation_defect (SI) when checked; guess_source names the
        route that succeeded; `robot` is the stride's robot (the optimised one with a
        design), the one its re-simulation ran.

    Raises
    ------
    OcpFailed
        IPOPT did not succeed (its status attached; with 'auto' or 'crude', the last
        route's, the message lists every route tried, `attempts` their outcomes and
        `cause` the reason: solution.FAILURE_CAUSES).
    ResimulationFailed
        An OcpFailed: the replay misses the stride by more than the tolerance.
    WarmStartError
        guess='xmp2' and x-MP-II has no steady stride at the targets.
    ValueError
        A parameter is out of range (the message names it).
    """
    replay_settings = settings or AUTO_ROUTE_SETTINGS
    if guess == "auto" and settings is None:   # fail fast where no route converges
        settings = AUTO_ROUTE_SETTINGS
        max_iterations = AUTO_BUDGET_ITERATIONS if max_iterations is None else max_iterations
    if max_iterations is not None and not (isinstance(max_iterations, int)
                                           and max_iterations >= 1):
        raise ValueError(f"max_iterations = {max_iterations!r} must be an integer >= 1")
    problem = StrideProblem(robot, terrain, h_des, xdot_des, objective=objective,
                            speed=speed, settings=settings, allow_slip=allow_slip,
                            design=design or (),
                            design_regularization=design_regularization)  # validates
    if not (isinstance(design_starts, int) and design_starts >= 1):
        raise ValueError(f"design_starts = {design_starts!r} must be an integer >= 1")
    functions = functions or load_functions()

    def from_start(start: dict) -> StrideSolution:
        budget = RouteBudget(seconds=math.inf if budget_s is None else float(budget_s),
                             iterations=math.inf if max_iterations is None else max_iterations)
        # unregularised, a start is the robot at the start's values (its guesses too)
        begin = replace(problem, design_start=start,
                        **({"robot": robot.with_(**start)}
                           if start and problem.design_regularization == 0 else {}))
        return _solve_by_routes(begin, guess,
                                resimulate_check=resimulate_check, functions=functions,
                                budget=budget, replay_settings=replay_settings)

    if not problem.design or design_starts == 1:
        return from_start({})
    found, failure = [], None
    for start in design_starts_of(problem.design, design_starts):
        try:
            found.append(from_start(start))
        except OcpFailed as exc:
            failure = exc
    if not found:
        raise failure
    return min(found, key=lambda s: s.cost + regularisation_value(
        s.robot, robot, problem.design, problem.design_regularization))


@dataclass(frozen=True, kw_only=True)
class RouteBudget:
    """When solve_stride's routes stop: no route is started once `seconds` of wall time
    have passed or the routes tried have spent `iterations` IPOPT iterations (inf: no
    limit)."""

    seconds: float = math.inf
    iterations: float = math.inf

    def spent(self, elapsed_s: float, iterations: int) -> str | None:
        """What ran out after elapsed_s (s) and `iterations`, as a phrase, or None."""
        if iterations >= self.iterations:
            return f"the budget of {self.iterations:g} IPOPT iterations was spent"
        if elapsed_s > self.seconds:
            return f"the {self.seconds:g} s budget was spent"
        return None


def _solve_by_routes(problem: StrideProblem, guess, *, resimulate_check: bool,
                     functions: dict[str, ca.Function], budget: RouteBudget = RouteBudget(),
                     replay_settings: OcpSettings | None = None) -> StrideSolution:
    """solve_stride's routes to `problem` (no recompressions modelled, not in place) from
    `guess` (as for solve_stride), none started once the budget is spent; the replay route
    with replay_settings (default problem.settings)."""

    def direct(make_guess) -> StrideSolution:
        start = make_guess()
        recompressions = 0 if problem.allow_slip else recompressions_of(start)
        return _solve_once(replace(problem, recompressions=recompressions), start,
                           resimulate_check=resimulate_check, functions=functions)

    def continuation() -> StrideSolution:
        return solve_by_continuation(problem, resimulate_check=resimulate_check,
                                     functions=functions)

    def speed() -> StrideSolution:
        return solve_by_speed(problem, resimulate_check=resimulate_check, functions=functions)

    def replay() -> StrideSolution:
        return solve_by_replay(replace(problem, settings=replay_settings or problem.settings),
                               resimulate_check=resimulate_check, functions=functions)

    if isinstance(guess, StrideSolution):
        guess = guess_from_solution(guess)
    if isinstance(guess, (str, Path)) and str(guess).endswith(".npz"):
        guess = load_guess(guess)
    if isinstance(guess, StrideGuess):
        return direct(lambda: guess)
    if not isinstance(guess, str) or guess not in GUESSES:
        raise ValueError(f"guess = {guess!r} must be one of {GUESSES}, a .npz file, a "
                         "StrideGuess or a StrideSolution")
    if guess == "xmp2":
        return direct(lambda: _xmp2_guess(problem))
    set_point = (problem.robot, problem.terrain, problem.h_des, problem.xdot_des)
    slip = (lambda: slip_guess(*set_point))
    makers = {"replay": replay, "slip": lambda: direct(slip), "speed": speed,
              "xmp2": lambda: direct(lambda: _xmp2_guess(problem)),
              "held_gait": lambda: direct(lambda: held_gait_guess(*set_point)),
              "continuation": continuation}
    deforming = float(problem.terrain.lambda_r(1)) > 1.0 and not problem.allow_slip
    applies = {"replay": deforming, "speed": problem.xdot_des < SPEED_START_MPS}
    names = AUTO_ROUTES if guess == "auto" else CRUDE_ROUTES
    return _first_success([(name, makers[name]) for name in names if applies.get(name, True)],
                          budget)


ROUTE_PROGRESS: contextvars.ContextVar[Callable[[str], None] | None] = \
    contextvars.ContextVar("monopod_route_progress", default=None)
"""Called with a route's name as it starts, in this thread (`reporting_routes`), or None."""


@contextmanager
def reporting_routes(callback: Callable[[str], None]):
    """Call `callback(route name)` as every route of solve_stride starts in this thread (a
    progress bar)."""
    token = ROUTE_PROGRESS.set(callback)
    try:
        yield
    finally:
        ROUTE_PROGRESS.reset(token)


def _first_success(routes, budget: RouteBudget = RouteBudget()) -> StrideSolution:
    """The first route's solution that succeeds, no route started once the budget is spent;
    else OcpFailed with every route's outcome (its `attempts`) and the total IPOPT time."""
    attempts, spent, last = [], 0.0, None
    started = time.perf_counter()
    with count_iterations() as ledger:
        for name, route in routes:
            stopping.check()   # a stopped command tries no further route
            ran_out = budget.spent(time.perf_counter() - started, ledger.total)
            if ran_out is not None:
                attempts.append(RouteAttempt(route=name, outcome=NOT_TRIED, iterations=0,
                                             detail=ran_out))
                continue
            before = ledger.total
            if ROUTE_PROGRESS.get() is not None:
                ROUTE_PROGRESS.get()(name)
            try:
                return route()
            except OcpFailed as exc:
                attempts.append(RouteAttempt(route=name, outcome=exc.status,
                                             iterations=ledger.total - before,
                                             detail=str(exc)))
                spent += exc.solve_time_s
                last = exc
            except WarmStartError as exc:
                attempts.append(RouteAttempt(route=name, outcome=NO_GUESS, iterations=0,
                                             detail=str(exc)))
    elapsed = time.perf_counter() - started
    status = last.status if last is not None else NO_GUESS
    iterations = last.iterations if last is not None else 0
    outcomes = "; ".join(a.summary() for a in attempts)
    raise OcpFailed(f"every route failed in {elapsed:.1f} s ({outcomes})", status,
                    iterations, spent if math.isfinite(spent) else elapsed,
                    last.partial if last is not None else None,
                    attempts=tuple(attempts)) from last
