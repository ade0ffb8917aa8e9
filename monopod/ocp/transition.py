"""Multi-stride transitions: the minimum-effort N strides from one steady stride to another.

The strides are StrideMesh copies in one NLP, each on its own terrain (fresh ground at every
touchdown when the strides move forward; with in_place, every stride after the first lands
in the crater the one before left: crater memory, λ_c^{k+1} = λ_r^k on y_e^k, Eq. (19), the
footholds within the contact radius of the first), joined apex to apex: stride k's final
state is stride k+1's initial state, and each joint is an apex (body ẏ = 0). The first
stride starts at the initial steady stride's apex state; the last ends at the final steady
stride's apex state (every state but x_ft). The cost is the effort ∫τ² dt over all strides
(N² m² s). The optimal torque, replayed open loop in the simulator across the strides (and
the terrain change, at the apex before the first stride on the new ground), must land on the
final state within OcpSettings.max_resimulation_defect. solve_hop_in_place starts a hop in
place at the apex at rest instead (no periodic stride at ẋ_des = 0 was found to start from);
its guesses are the simulator's own hops with crater memory (in_place_guesses).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from itertools import pairwise

import casadi as ca
import numpy as np

from monopod.controllers.base import Targets
from monopod.controllers.pd import OpenLoopController
from monopod.functions import PerThread
from monopod.ocp.guesses import guess_from_solution
from monopod.ocp.layout import FLIGHT
from monopod.ocp.problem import PHASES, OcpSettings, validate
from monopod.ocp.solution import OcpFailed, StrideGuess, StrideSolution
from monopod.ocp.solver import extract_mesh, run_ipopt, set_mesh_guess
from monopod.ocp.transcription import (
    TERRAIN_PARAMETERS,
    CollocationScheme,
    StrideMesh,
    apex_body_state,
    configure_ipopt,
    load_functions,
    scale_rows,
)
from monopod.params import DetailedModelParams, Terrain
from monopod.sim import DMState, SimulationError, flight_state, simulate
from monopod.terrain import CONTACT_RADIUS_M, TerrainSchedule

DEFAULT_STRIDES = 4
"""Strides of a transition unless the caller says otherwise."""
IN_CRATER_M = 0.8 * CONTACT_RADIUS_M
"""A hop in place keeps every foothold this close (m) to the first: inside the simulator's
contact radius with a margin, so every touchdown lands in the first stride's crater."""
GUESS_TORQUE_NM = 0.2
"""Constant hip torque (Nm) of the simulated hops that seed a hop in place. The passive
vertical hop (τ = 0) is the mirror-symmetric point of the NLP (γ = 0, x_ft = 0, F_t = 0):
from it IPOPT needed 84-103 iterations and 110-280 s (wall time on a shared, loaded
machine) with Hessian regularisation up to 1e12 on 2 strides of soft ground (max λ 2, from
0.33 m to 0.31 m); from the hops under 0.2 Nm, 28 iterations and 2 s to the mirror image of
the same optimum."""


class TransitionNLP:
    """The NLP of an N-stride transition (one structure: robot, mesh, per-stride plasticity).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    settings : OcpSettings
        Mesh and solver settings (every stride has the same mesh).
    plastic : tuple of bool
        Per stride: the terrain deforms permanently (one impact instance per stance).
    functions : dict
        The generated Functions (transcription.load_functions()).
    in_place : bool
        Every stride after the first lands in the previous stride's crater (its y_e and
        λ_r), every foothold within IN_CRATER_M of the first; the last apex has the final
        apex's body height and forward speed (the leg's state free).
    """

    def __init__(self, robot, settings: OcpSettings, plastic: tuple[bool, ...], functions,
                 in_place: bool = False):
        started = time.perf_counter()
        self.opti = opti = ca.Opti()
        self.robot, self.settings, self.in_place = robot, settings, in_place
        scheme = CollocationScheme.legendre(settings.degree)
        self.param = [{k: opti.parameter() for k in TERRAIN_PARAMETERS} for _ in plastic]
        self.x_start, self.x_end = opti.parameter(FLIGHT.size), opti.parameter(FLIGHT.size)
        self.meshes = []
        for deforms, param in zip(plastic, self.param, strict=True):
            before = self.meshes[-1] if in_place and self.meshes else None
            landing = None if before is None else (before.y_e, before.param["lambda_r"])
            self.meshes.append(StrideMesh(opti, robot, settings, "effort", PHASES, deforms,
                                          functions, param, scheme, landing))
            if before is not None:   # the foot lands where the first stride's did
                opti.subject_to(opti.bounded(-IN_CRATER_M, self.meshes[-1].x_foot
                                             - self.meshes[0].x_foot, IN_CRATER_M))
        scale = 1 / FLIGHT.scale
        opti.subject_to(scale_rows(scale, self.meshes[0].start - self.x_start) == 0)
        for before, after in pairwise(self.meshes):
            opti.subject_to(scale_rows(scale, after.start - before.end) == 0)
        for mesh in self.meshes:   # every joint, and the end, is an apex
            opti.subject_to(apex_body_state(functions, robot, mesh.end)[1][1] == 0)
        if in_place:   # ends at the final apex's height and speed, the leg free
            body_pos, body_vel = apex_body_state(functions, robot, self.meshes[-1].end)
            end_pos, end_vel = apex_body_state(functions, robot, self.x_end)
            opti.subject_to(ca.vertcat(body_pos[1] - end_pos[1], body_vel[0] - end_vel[0])
                            == 0)
        else:
            keep = FLIGHT.indices(*(k for k in FLIGHT.names if k != "x_ft"))
            opti.subject_to(scale_rows(scale[keep], self.meshes[-1].end[keep]
                                        - self.x_end[keep]) == 0)
        self.effort_expr = sum(mesh.effort_expr for mesh in self.meshes)
        opti.minimize(self.effort_expr)
        configure_ipopt(opti, settings, functions)
        self.build_time_s = time.perf_counter() - started


_TRANSITION_CACHE = PerThread()   # each thread's NLPs (an Opti holds its values)


@dataclass(kw_only=True)
class TransitionSolution:
    """An optimal N-stride transition.

    Attributes
    ----------
    terrains : list of str
        Each stride's terrain.
    strides : list of dict
        Each stride's trajectories (solver.extract_mesh; times from the stride's start).
    effort : float
        ∫τ² dt over all strides (N² m² s).
    status, iterations, solve_time_s :
        IPOPT's status and iterations, its wall time (s).
    resimulation_defect : float
        End-state defect max |Δ(q, q̇)| (SI) of the open-loop replay (nan until checked).
    resimulation_events : dict
        The replay's event counts.
    crater_depths : list of float
        Each stride's residual depth y_e (m) at its liftoff.
    resimulation_touchdown_depths : list of float
        The depth (m) of the surface each touchdown of the replay lands on (the simulator's
        terrain memory: 0 on fresh ground, else the crater's y_e).
    """

    terrains: list[str]
    strides: list[dict]
    effort: float
    status: str
    iterations: int
    solve_time_s: float
    resimulation_defect: float = math.nan
    resimulation_events: dict = field(default_factory=dict)
    crater_depths: list = field(default_factory=list)
    resimulation_touchdown_depths: list = field(default_factory=list)

    @property
    def durations(self) -> np.ndarray:
        """Each stride's duration, apex to apex (s)."""
        return np.array([float(np.sum(s["durations"])) for s in self.strides])

    @property
    def starts(self) -> np.ndarray:
        """Each stride's start time (s) from the first apex."""
        return np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])

    @property
    def peak_torque(self) -> float:
        """Max |τ| over the transition (Nm)."""
        return float(max(np.max(np.abs(s["torque"])) for s in self.strides))

    @property
    def torque_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """The piecewise-constant torque: element start times (s) and values (Nm)."""
        return (np.concatenate([t0 + s["torque_t"]
                                for t0, s in zip(self.starts, self.strides, strict=True)]),
                np.concatenate([s["torque"] for s in self.strides]))

    @property
    def stride_efforts(self) -> list[float]:
        """∫τ² dt of each stride (N² m² s)."""
        return [s["effort"] for s in self.strides]


def _shifted(guess, dx: float, source: str):
    """A stride guess moved forward by dx (m)."""
    q = np.array(guess.q, dtype=float)
    q[:, 2] += dx
    return replace(guess, q=q, source=source)


def solve_transition(robot: DetailedModelParams, start: StrideSolution, end: StrideSolution,
                     terrains: list[Terrain], *, settings: OcpSettings | None = None,
                     resimulate_check: bool = True,
                     functions: dict[str, ca.Function] | None = None,
                     in_place: bool = False) -> TransitionSolution:
    """The minimum-effort strides from `start`'s steady stride to `end`'s.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    start, end : StrideSolution
        Periodic strides (solve_stride) at the initial and final set points; the
        transition starts at start's apex state and ends at end's (x_ft aside).
    terrains : list of Terrain
        The terrain of each stride (N = len(terrains) >= 1).
    settings : OcpSettings, optional
        Mesh and solver settings.
    resimulate_check : bool
        Replay the torque open loop and reject a transition missing the final state by
        more than settings.max_resimulation_defect.
    functions : dict, optional
        The generated Functions.
    in_place : bool
        Hop in place on one deforming terrain: stride k + 1 lands in stride k's crater
        (impact instance k + 1 of (19)-(22) at the same terrain point); the guesses are the
        simulator's hops from start's apex state (in_place_guesses).

    Returns
    -------
    TransitionSolution

    Raises
    ------
    OcpFailed
        IPOPT did not succeed (status attached), or the replay missed the final state
        (status 'Resimulation_Defect_Too_Large').
    ValueError
        No terrain, or a terrain or stride that is not valid.
    """
    if not terrains:
        raise ValueError("terrains must name at least one stride's terrain")
    for terrain in terrains:
        validate(robot, terrain, end.h_des, end.xdot_des, "effort")
    for name, stride in (("start", start), ("end", end)):
        if not isinstance(stride, StrideSolution) or tuple(stride.phases) != PHASES:
            raise ValueError(f"{name} must be a StrideSolution without slip")
    settings = settings or OcpSettings()
    functions = functions or load_functions()
    if in_place and not (len(set(terrains)) == 1 and terrains[0].lambda_r(1) > 1.0):
        raise ValueError("in_place needs one deforming terrain (max lambda > 1) for every "
                         "stride")
    plastic = tuple(t.lambda_r(1) > 1.0 for t in terrains)
    nlp = _transition_nlp(robot, settings, plastic, functions, in_place)
    x_start = np.concatenate([start.q[0], start.qdot[0]])
    if in_place:
        guesses = in_place_guesses(robot, terrains[0], x_start, len(terrains))
    else:
        guesses, offset = [], 0.0
        for k in range(len(terrains)):
            reference = start if k < len(terrains) / 2 else end
            guesses.append(_shifted(guess_from_solution(reference), offset, "transition"))
            offset += reference.stride_length
    _set_problem(nlp, guesses, terrains, x_start, np.concatenate([end.q[0], end.qdot[0]]))
    describe = (f"{len(terrains)}-stride transition from ({start.h_des} m, {start.xdot_des} "
                f"m/s) to ({end.h_des} m, {end.xdot_des} m/s)")
    return _solve(nlp, terrains, robot, settings, resimulate_check, describe)


def solve_hop_in_place(robot: DetailedModelParams, terrain: Terrain, h_start: float,
                       h_end: float, *, strides: int = DEFAULT_STRIDES,
                       settings: OcpSettings | None = None, resimulate_check: bool = True,
                       functions: dict[str, ca.Function] | None = None) -> TransitionSolution:
    """The minimum-effort hop in place on deforming ground from an apex at rest.

    The first stride starts at the apex at rest at body height h_start (leg at free length
    L, vertical, no motion: sim.flight_state) and lands on fresh ground; every later stride
    lands in the crater the stride before left (TransitionNLP's in_place). The last apex is
    at body height h_end with zero forward speed.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    terrain : Terrain
        A deforming terrain (max λ > 1), the same for every stride.
    h_start, h_end : float
        Body height (m) of the first and of the last apex.
    strides : int
        Number of strides N (>= 1).
    settings, resimulate_check, functions :
        As for solve_transition.

    Returns
    -------
    TransitionSolution

    Raises
    ------
    OcpFailed
        As solve_transition.
    ValueError
        A parameter out of range (the message names it).
    """
    for name, h in (("h_start", h_start), ("h_end", h_end)):
        try:
            validate(robot, terrain, h, 0.0, "effort")
        except ValueError as exc:   # the message names the parameter the caller gave
            raise ValueError(str(exc).replace("h_des", name, 1)) from None
    if not (isinstance(strides, int) and strides >= 1):
        raise ValueError(f"strides = {strides!r} must be an integer >= 1")
    if not terrain.lambda_r(1) > 1.0:
        raise ValueError(f"terrain = {terrain.name!r} must deform (max lambda > 1) for a hop "
                         "in place in its crater")
    settings = settings or OcpSettings()
    functions = functions or load_functions()
    nlp = _transition_nlp(robot, settings, (True,) * strides, functions, True)
    rest = flight_state(robot, h_start, 0.0)
    x_start = np.concatenate([rest.q, rest.qdot])
    at_end = flight_state(robot, h_end, 0.0)
    terrains = [terrain] * strides
    _set_problem(nlp, in_place_guesses(robot, terrain, x_start, strides), terrains, x_start,
                 np.concatenate([at_end.q, at_end.qdot]))
    describe = f"{strides}-stride hop in place from rest at {h_start} m to {h_end} m"
    return _solve(nlp, terrains, robot, settings, resimulate_check, describe)


def solve_start(robot: DetailedModelParams, terrain: Terrain, h_start: float,
                xdot_start: float, end: StrideSolution, *, strides: int = DEFAULT_STRIDES,
                settings: OcpSettings | None = None, resimulate_check: bool = True,
                functions: dict[str, ca.Function] | None = None) -> TransitionSolution:
    """The minimum-effort strides from the apex a closed-loop run starts at to a steady
    stride.

    The first stride starts at sim.flight_state(robot, h_start, xdot_start): body at height
    h_start moving forward at xdot_start, leg at free length L and vertical, no relative
    motion (where `monopod.studies.closed_loop` starts a run); every stride lands on fresh
    ground; the last ends at `end`'s apex state (x_ft aside). Whether such strides exist
    says whether a fall from that start is the controller's or the robot's.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    terrain : Terrain
        The ground of every stride.
    h_start, xdot_start : float
        Body height (m) and forward speed (m/s) of the first apex.
    end : StrideSolution
        The periodic stride (solve_stride, without slip) to end in, on `terrain`.
    strides : int
        Number of strides N (>= 1).
    settings, resimulate_check, functions :
        As for solve_transition.

    Returns
    -------
    TransitionSolution

    Raises
    ------
    OcpFailed
        As solve_transition.
    ValueError
        A parameter out of range (the message names it).
    """
    if not isinstance(end, StrideSolution) or tuple(end.phases) != PHASES:
        raise ValueError("end must be a StrideSolution without slip")
    validate(robot, terrain, end.h_des, end.xdot_des, "effort")
    try:
        validate(robot, terrain, h_start, xdot_start, "effort")
    except ValueError as exc:   # the message names the parameters the caller gave
        raise ValueError(str(exc).replace("xdot_des", "xdot_start").replace(
            "h_des", "h_start")) from None
    if not (isinstance(strides, int) and strides >= 1):
        raise ValueError(f"strides = {strides!r} must be an integer >= 1")
    settings = settings or OcpSettings()
    functions = functions or load_functions()
    terrains = [terrain] * strides
    nlp = _transition_nlp(robot, settings, (terrain.lambda_r(1) > 1.0,) * strides, functions,
                          False)
    first = flight_state(robot, h_start, xdot_start)
    steady, guesses, offset = guess_from_solution(end), [], 0.0
    for _ in range(strides):
        guesses.append(_shifted(steady, offset, "start"))
        offset += end.stride_length
    _set_problem(nlp, guesses, terrains, np.concatenate([first.q, first.qdot]),
                 np.concatenate([end.q[0], end.qdot[0]]))
    describe = (f"{strides}-stride start from the apex ({h_start} m, {xdot_start} m/s) to "
                f"({end.h_des} m, {end.xdot_des} m/s)")
    return _solve(nlp, terrains, robot, settings, resimulate_check, describe)


def _transition_nlp(robot, settings, plastic, functions, in_place) -> TransitionNLP:
    """The TransitionNLP of one structure, cached per thread."""
    key = (robot, settings, plastic, in_place,
           tuple(id(functions[k]) for k in sorted(functions)))
    return _TRANSITION_CACHE.get(key, lambda: TransitionNLP(robot, settings, plastic,
                                                            functions, in_place))


def in_place_guesses(robot: DetailedModelParams, terrain: Terrain, x_start: np.ndarray,
                     strides: int) -> list[StrideGuess]:
    """Stride guesses of a hop in place: the simulator's first two hops from `x_start`
    under the constant torque GUESS_TORQUE_NM, with its crater memory (the first on fresh
    ground, the second in its crater), cut at their apexes and events; every later stride
    repeats the second (open loop the hopping tips over within a few strides).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    terrain : Terrain
        The deforming terrain.
    x_start : numpy.ndarray
        The first apex state (q, q̇) (SI).
    strides : int
        Number of strides.

    Returns
    -------
    list of StrideGuess
        One per stride, times from its apex; y_e the stride's residual depth.

    Raises
    ------
    OcpFailed
        The simulated hops end before their apexes (status 'Guess_Failed').
    """
    hops = min(strides, 2)
    knots = np.array([0.0])
    result = simulate(robot, terrain, OpenLoopController(knots, np.array([GUESS_TORQUE_NM])),
                      DMState(tuple(x_start[:4]), tuple(x_start[4:])), 0.4 * (hops + 1),
                      Targets(robot.L, 0.0))
    apexes = [0.0] + [e.t for e in result.events if e.kind == "apex"]
    if len(apexes) <= hops:
        raise OcpFailed(f"the simulated hops seeding the hop in place ({result.status}) have "
                        f"{len(apexes) - 1} apexes, fewer than {hops}", "Guess_Failed", 0,
                        0.0, None)
    guesses = []
    for a, b in pairwise(apexes[:hops + 1]):
        inside = [e for e in result.events if a < e.t < b]
        kinds = {e.kind for e in inside}
        if not {"touchdown", "max_compression", "foot_off"} <= kinds:
            raise OcpFailed(f"the simulated hop seeding the hop in place between the apexes "
                            f"at {a:.3f} s and {b:.3f} s has no stance", "Guess_Failed", 0,
                            0.0, None)
        first = {kind: next(e for e in inside if e.kind == kind)
                 for kind in ("touchdown", "max_compression")}
        lift = [e.t for e in inside if e.kind == "foot_off"][-1]
        window = (result.t >= a) & (result.t <= b)
        t, keep = np.unique(result.t[window], return_index=True)
        durations = np.diff([a, first["touchdown"].t, first["max_compression"].t, lift, b])
        guesses.append(StrideGuess(durations=durations, t=t - a, q=result.q[window][keep],
                                   qdot=result.qdot[window][keep], tau=result.tau[window][keep],
                                   F_t=result.F_t[window][keep],
                                   y_e=float(first["max_compression"].info["y_e"]),
                                   source="hop in place", phases=PHASES))
    return guesses + [guesses[-1]] * (strides - hops)


def _set_problem(nlp: TransitionNLP, guesses: list[StrideGuess], terrains: list[Terrain],
                 x_start: np.ndarray, x_end: np.ndarray) -> None:
    """The guesses, each stride's terrain parameters (impact instance k + 1 at the k-th
    stride of a hop in place, Eq. (20)) and the boundary states."""
    opti = nlp.opti
    for k, (mesh, terrain, param, guess) in enumerate(zip(nlp.meshes, terrains, nlp.param,
                                                          guesses, strict=True)):
        # a stride landing in the crater before it: its compression from that crater
        direction = set_mesh_guess(opti, mesh, guess,
                                   guesses[k - 1].y_e if mesh.landing is not None else None)
        instance = k + 1 if nlp.in_place else 1
        values = {"k_g": terrain.k_g, "b_g": terrain.b_g, "n": terrain.n, "mu_s": terrain.mu_s,
                  "mu_c": terrain.mu_c, "lambda_r": float(terrain.lambda_r(instance)),
                  "slip_direction": direction}
        for name, parameter in param.items():
            opti.set_value(parameter, values[name])
    opti.set_value(nlp.x_start, x_start)
    opti.set_value(nlp.x_end, x_end)


def _solve(nlp: TransitionNLP, terrains: list[Terrain], robot: DetailedModelParams,
           settings: OcpSettings, resimulate_check: bool, describe: str) -> TransitionSolution:
    """IPOPT on the set-up NLP, then (optionally) the open-loop replay."""

    def extract(value, status, iterations, elapsed) -> TransitionSolution:
        strides = [extract_mesh(value, mesh) for mesh in nlp.meshes]
        return TransitionSolution(terrains=[t.name for t in terrains], strides=strides,
                                  effort=float(value(nlp.effort_expr)), status=status,
                                  iterations=iterations, solve_time_s=elapsed,
                                  crater_depths=[s["y_e"] for s in strides])

    solution = run_ipopt(nlp.opti, describe, extract)
    if resimulate_check:
        check_transition(solution, robot, terrains, tolerance=settings.max_resimulation_defect)
    return solution


def check_transition(solution: TransitionSolution, robot: DetailedModelParams,
                     terrains: list[Terrain], *, tolerance: float) -> None:
    """Replay the transition's torque open loop and store the end-state defect on it.

    Parameters
    ----------
    solution : TransitionSolution
        The transition; resimulation_defect and resimulation_events are set.
    robot : DetailedModelParams
        The simulated robot.
    terrains : list of Terrain
        Each stride's terrain (a TerrainSchedule switching at the strides' apexes).
    tolerance : float
        Largest accepted defect max |Δ(q, q̇)| (SI).

    Raises
    ------
    OcpFailed
        Status 'Resimulation_Defect_Too_Large': the replay failed, ended early or
        missed the final state by more than `tolerance`.
    """
    entries, last = [], None
    for t0, terrain in zip(solution.starts, terrains, strict=True):
        if terrain != last:
            entries.append((float(t0), terrain))
            last = terrain
    first = solution.strides[0]
    knots, torque = solution.torque_profile
    try:
        result = simulate(robot, TerrainSchedule(tuple(entries)),
                          OpenLoopController(knots, torque),
                          DMState(tuple(first["q"][0]), tuple(first["qdot"][0])),
                          float(np.sum(solution.durations)), Targets(robot.L, 0.0))
    except SimulationError as exc:
        raise OcpFailed(f"the transition's re-simulation failed: {exc}",
                        "Resimulation_Defect_Too_Large", solution.iterations,
                        solution.solve_time_s, None) from exc
    last_stride = solution.strides[-1]
    defect = np.concatenate([result.q[-1] - last_stride["q"][-1],
                             result.qdot[-1] - last_stride["qdot"][-1]])
    kinds = [e.kind for e in result.events]
    solution.resimulation_defect = float(np.max(np.abs(defect)))
    solution.resimulation_events = {k: kinds.count(k) for k in ("touchdown", "foot_off",
                                                                 "recompression")}
    solution.resimulation_touchdown_depths = [float(e.info["y_e"]) for e in result.events
                                              if e.kind == "touchdown"]
    if result.status != "complete" or not solution.resimulation_defect <= tolerance:
        raise OcpFailed(f"the transition's re-simulation ({result.status}) misses the final "
                        f"state by {solution.resimulation_defect:.2e} (tolerance "
                        f"{tolerance:.1e})", "Resimulation_Defect_Too_Large",
                        solution.iterations, solution.solve_time_s, None)
