"""The feasibility envelope: per terrain and apex height, the speeds at which a periodic
stride with |τ| ≤ τ_max exists; the table of those speeds and the queries on it.

A point is plain parameters (EnvelopePoint: k_g, max λ, friction, damping, exponent, h_des),
and speed_range maps it to a plain dict, one point at a time with nothing shared but the NLP
cache, so the sweep engine (monopod.sweep, kind 'envelope') runs the points in worker
processes. At each point the speed is continued from a seed up (and down) in steps of
ENVELOPE_STEP_MPS, every solve warm-started from the last stride found, until no stride is
found; the boundary is then bisected to ENVELOPE_RESOLUTION_MPS between the last speed with a
stride and the first without one found (a warm-started solve that fails within
ENVELOPE_SETTINGS' limits: outside means "no stride found", a lower bound of the true
envelope). A speed counts as feasible only when solve_stride returns a stride: IPOPT
succeeded and the stride re-simulates within OcpSettings.max_resimulation_defect. The cost of
transport of each minimum-effort stride found is its positive hip work over weight × stride
length, and the point reports the smallest along the way (none at ẋ = 0: no advance).

Queries: Envelope (a table of points, Envelope.load of the reproduction's envelope.parquet)
answers `contains` for a node of its grid; stride_exists solves one set point on any terrain;
nearest_strides names the nearest set points with a stride (from the table, or a short scan)
for a failure report.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from monopod.ocp.guesses import held_gait_guess, slip_guess
from monopod.ocp.problem import IN_PLACE_INSTANCE, OcpSettings, StrideProblem
from monopod.ocp.solution import OcpFailed, StrideSolution, WarmStartError
from monopod.ocp.solver import count_iterations
from monopod.ocp.stride import solve_by_replay, solve_stride
from monopod.params import MODERATE, DetailedModelParams, Terrain, make_terrain

ENVELOPE_STEP_MPS = 0.3
"""Continuation step in forward speed (m/s)."""
ENVELOPE_RESOLUTION_MPS = 0.05
"""Bisection stops when the bracket is this narrow (m/s)."""
ENVELOPE_SEEDS_MPS = (1.1, 0.8, 1.4)
"""Speeds tried, in order, for the first stride of a point (m/s). At each: on deforming
ground the replay route, then the stride of xmp2_robust's held gait
(guesses.held_gait_guess), then the spring-mass stride solved directly; elsewhere the
spring-mass stride, then the held gait. Then the crude route (with its continuation) at
the first speed. 1.1 m/s lies inside the speed range of every point of
the grid with strides, so a point with strides usually costs one seed solve."""
MAX_SPEED_MPS = 3.0
"""The search's upper end (StrideProblem's valid range, m/s)."""
ENVELOPE_MESH = {"elements": (12, 12, 12, 12)}
"""Collocation elements of the envelope's solves (flight down, compression, restitution,
flight up): the default stance mesh, coarser flights than the default (20, 12, 12, 20), so
each iteration costs about a quarter less; every stride found is still re-simulated
against OcpSettings.max_resimulation_defect. (A coarser stance, (12, 8, 8, 12), lost the
fast strides on stiff ground to re-simulation defects above the tolerance.)"""
SEED_SLIP_SETTINGS = OcpSettings(max_iter=150, max_wall_time_s=60.0, **ENVELOPE_MESH)
"""Settings of the seeds' spring-mass strides solved directly (a cold start: 60 iterations,
enough for a warm start, lost the soft deforming points at 0.335 m)."""
SEED_SETTINGS = OcpSettings(max_iter=150, max_wall_time_s=60.0, **ENVELOPE_MESH)
"""Settings of the crude route at the first seed when no seed solved (its continuation from
stiffer ground; the first stride with its recompressions modelled, from the replay cut at
as many recompressions as it shows, needs about 65 iterations on stiff deforming ground)."""
ENVELOPE_SETTINGS = OcpSettings(max_iter=60, max_wall_time_s=30.0, **ENVELOPE_MESH)
"""Settings of the envelope's solves: the default mesh; an iteration limit that fails fast
(a warm-started solve that succeeds needs 10 to 50 iterations, well under a second; near the
boundary IPOPT otherwise spends up to a minute proving infeasibility). The limit is in
iterations, not seconds, so that what the envelope finds does not depend on how busy the
cores are; the wall time is a backstop only."""
CRUDE_LIMIT_S = 30.0
"""A crude-route check counts as solved when it returns a stride within this (s)."""
CRUDE_SETTINGS = OcpSettings(max_iter=300, max_wall_time_s=10.0, **ENVELOPE_MESH)
"""The crude checks' solver limits: up to 10 s per solve (the slip solve, then up to three
continuation steps); on deforming ground the replay route's solve with its recompressions
modelled gets at least stride.REPLAY_SETTINGS."""
CRUDE_BUDGET_S = 20.0
"""A crude check starts no further route after this (s), so that it ends near
CRUDE_LIMIT_S."""


@dataclass(frozen=True)
class EnvelopePoint:
    """One envelope point in plain parameters.

    Parameters
    ----------
    k_g : float
        Ground stiffness of (18) (N/m^n).
    max_lambda : float
        Largest λ_r of (19)-(20) (-, >= 1; 1: no permanent deformation).
    h_des : float
        Apex height (m).
    mu_s, mu_c : float
        Static and Coulomb friction (-).
    c_a : float
        Damping factor of (17) (s/m).
    n : float
        Force exponent of (18) (-).
    """

    k_g: float
    max_lambda: float
    h_des: float
    mu_s: float = MODERATE.mu_s
    mu_c: float = MODERATE.mu_c
    c_a: float = MODERATE.c_a
    n: float = MODERATE.n

    def terrain(self) -> Terrain:
        """The point's terrain exactly as the sweeps build a custom one
        (params.make_terrain: permanent deformation as Fig. 12, a(i) = max λ − 1, β = 1,
        when max λ > 1)."""
        return make_terrain(None, kg=self.k_g, mu_s=self.mu_s, mu_c=self.mu_c, c_a=self.c_a,
                            n=self.n, max_lambda=self.max_lambda)


def cost_of_transport(solution: StrideSolution, robot: DetailedModelParams) -> float:
    """Positive hip work per stride over weight × stride length (-).

    Parameters
    ----------
    solution : StrideSolution
        A stride.
    robot : DetailedModelParams
        The robot (its weight (M + m_l) g).
    """
    distance = solution.stride_length
    weight = (robot.M + robot.m_l) * robot.g
    return solution.positive_work / (weight * distance) if distance > 0 else math.inf


def speed_range(robot: DetailedModelParams, point: EnvelopePoint, *,
                settings: OcpSettings = ENVELOPE_SETTINGS, step: float = ENVELOPE_STEP_MPS,
                resolution: float = ENVELOPE_RESOLUTION_MPS,
                seeds: tuple[float, ...] = ENVELOPE_SEEDS_MPS,
                sides: tuple[str, ...] = ("max", "min")) -> dict:
    """The fastest and slowest speeds of a periodic stride at one point.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    point : EnvelopePoint
        Terrain and apex height.
    settings : OcpSettings
        Settings of every solve.
    step, resolution : float
        Continuation step and bisection resolution (m/s).
    seeds : tuple of float
        Speeds tried for the first stride (m/s).
    sides : tuple of str
        Which ends to search: 'max' (the fastest stride), 'min' (the slowest).

    Returns
    -------
    dict
        The point's fields, xdot_max_mps and xdot_min_mps (None without any stride),
        xdot_max_infeasible_mps / xdot_min_infeasible_mps (the nearest speeds tried
        without a stride found beyond them, None when the search hit 3 m/s or 0 m/s; an
        end not in `sides` stays None),
        cost_of_transport_min (-), cost_of_transport_speed_mps, solves, failures, the
        failures' statuses by count, time_s.
    """
    terrain = point.terrain()
    started = time.perf_counter()
    tally = {"solves": 0, "failures": 0, "statuses": {}}
    best = {"cot": math.inf, "speed": None}

    def attempt(xdot: float, guess, limits: OcpSettings = settings,
                route=None) -> StrideSolution | None:
        tally["solves"] += 1
        try:
            s = (route(xdot) if route is not None else
                 solve_stride(robot, terrain, point.h_des, xdot, objective="effort", guess=guess,
                              settings=limits))
        except OcpFailed as exc:
            tally["failures"] += 1
            tally["statuses"][exc.status] = tally["statuses"].get(exc.status, 0) + 1
            return None
        cot = cost_of_transport(s, robot)
        if cot < best["cot"]:
            best.update(cot=cot, speed=xdot)
        return s

    def held_gait(xdot: float) -> StrideSolution:
        try:
            guess = held_gait_guess(robot, terrain, point.h_des, xdot)
        except WarmStartError as exc:
            raise OcpFailed(str(exc), "No_Held_Gait", 0, 0.0) from None
        return solve_stride(robot, terrain, point.h_des, xdot, objective="effort", guess=guess,
                            settings=SEED_SLIP_SETTINGS)

    def replay(xdot: float) -> StrideSolution:
        return solve_by_replay(StrideProblem(robot, terrain, point.h_des, xdot,
                                             settings=SEED_SLIP_SETTINGS))

    def spring_mass(xdot: float) -> StrideSolution:
        return solve_stride(robot, terrain, point.h_des, xdot, objective="effort",
                            guess=slip_guess(robot, terrain, point.h_des, xdot),
                            settings=SEED_SLIP_SETTINGS)

    # on deforming ground the stance may recompress: the replay route models it first
    starts = ((replay, held_gait, spring_mass) if float(terrain.lambda_r(1)) > 1.0 else
              (spring_mass, held_gait))
    seed = None
    for xdot in seeds:
        for start in starts:
            seed = attempt(xdot, None, route=start)
            if seed is not None:
                break
        if seed is not None:
            break
    if seed is None:     # the whole crude route, at the first seed only
        xdot = seeds[0]
        seed = attempt(xdot, "crude", SEED_SETTINGS)
    out = {**asdict(point), "xdot_max_mps": None, "xdot_min_mps": None,
           "xdot_max_infeasible_mps": None, "xdot_min_infeasible_mps": None}
    if seed is not None and "max" in sides:
        out["xdot_max_mps"], out["xdot_max_infeasible_mps"] = _boundary(
            attempt, seed, xdot, +step, MAX_SPEED_MPS, resolution)
    if seed is not None and "min" in sides:
        out["xdot_min_mps"], out["xdot_min_infeasible_mps"] = _boundary(
            attempt, seed, xdot, -step, 0.0, resolution)
    out.update(cost_of_transport_min=best["cot"] if best["speed"] is not None else None,
               cost_of_transport_speed_mps=best["speed"], solves=tally["solves"],
               failures=tally["failures"], failure_statuses=tally["statuses"],
               time_s=time.perf_counter() - started)
    return out


def _boundary(attempt, seed: StrideSolution, xdot: float, step: float, limit: float,
              resolution: float) -> tuple[float, float | None]:
    """Continue from (xdot, seed) in `step` towards `limit`, then bisect: the last speed with
    a stride and the first without (None when `limit` itself has one)."""
    good, last = xdot, seed
    bad = None
    while bad is None and good != limit:
        trial = min(good + step, limit) if step > 0 else max(good + step, limit)
        found = attempt(trial, last)
        if found is None:
            bad = trial
        else:
            good, last = trial, found
    while bad is not None and abs(bad - good) > resolution:
        middle = 0.5 * (good + bad)
        found = attempt(middle, last)
        if found is None:
            bad = middle
        else:
            good, last = middle, found
    return good, bad


def crude_checks(robot: DetailedModelParams, point: EnvelopePoint, found: dict, *,
                 settings: OcpSettings = CRUDE_SETTINGS,
                 limit_s: float = CRUDE_LIMIT_S) -> list[dict]:
    """The crude route (the spring-mass stride of the set point alone, no warm start) at the
    slowest, middle and fastest speed with a stride of a point.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    point : EnvelopePoint
        Terrain and apex height.
    found : dict
        speed_range's result at the point.
    settings : OcpSettings
        Settings of every solve of the route.
    limit_s : float
        A check counts as solved when it returns a stride within this (s).

    Returns
    -------
    list of dict
        Per speed checked: xdot_mps, status (IPOPT's), route (the route that succeeded,
        None on failure), time_s (s), success. Empty without a stride at the point.
    """
    if found["xdot_max_mps"] is None:
        return []
    low, high = found["xdot_min_mps"], found["xdot_max_mps"]
    checks = []
    for xdot in sorted({low, 0.5 * (low + high), high}):
        started = time.perf_counter()
        try:
            s = solve_stride(robot, point.terrain(), point.h_des, xdot, objective="effort",
                             guess="crude", settings=settings, budget_s=CRUDE_BUDGET_S)
            status, source = s.status, s.guess_source
        except OcpFailed as exc:
            status, source = exc.status, None
        elapsed = time.perf_counter() - started
        checks.append({"xdot_mps": xdot, "status": status, "route": source, "time_s": elapsed,
                       "success": source is not None and elapsed < limit_s})
    return checks


def envelope(robot: DetailedModelParams, points: list[EnvelopePoint], *,
             settings: OcpSettings = ENVELOPE_SETTINGS, progress=None) -> list[dict]:
    """speed_range at every point, in order, in this process (the sweep engine's kind
    'envelope' runs the same points in worker processes).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    points : list of EnvelopePoint
        The grid.
    settings : OcpSettings
        Settings of every solve.
    progress : callable, optional
        Called with each point's result as it finishes.

    Returns
    -------
    list of dict
        speed_range's result per point.
    """
    results = []
    for point in points:
        results.append(speed_range(robot, point, settings=settings))
        if progress is not None:
            progress(results[-1])
    return results


NODE_FIELDS = ("k_g", "max_lambda", "h_des", "mu_s", "mu_c", "c_a", "n")
"""The parameters that name a node of the envelope's grid."""
NODE_REL_TOL = 1e-6
"""Two values name the same node when they agree to this relative tolerance."""
SPEED_TOL_MPS = 1e-9
"""A set point this close (m/s) to an end of a node's speed range is inside it."""


class Envelope:
    """A table of envelope points and the membership query on its grid.

    Parameters
    ----------
    points : list of dict
        Per node: NODE_FIELDS, xdot_min_mps and xdot_max_mps (m/s; None or NaN when no
        stride was found there); further keys are kept.
    """

    def __init__(self, points: list[dict]):
        self.points = [dict(p) for p in points]
        for i, p in enumerate(self.points):
            missing = [k for k in (*NODE_FIELDS, "xdot_min_mps", "xdot_max_mps") if k not in p]
            if missing:
                raise ValueError(f"envelope point {i + 1} lacks {missing}")

    @classmethod
    def load(cls, path: str | Path) -> Envelope:
        """The envelope table written by `make reproduce FIGS=envelope`.

        Parameters
        ----------
        path : str or Path
            envelope.parquet (reproduction/, beside summary.json).

        Returns
        -------
        Envelope

        Raises
        ------
        ValueError
            The file does not exist or is not an envelope table.
        """
        import pandas as pd  # pandas and pyarrow only when a table is read

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"envelope = {str(path)!r} must be an existing envelope.parquet "
                             "(make reproduce FIGS=envelope writes reproduction/envelope.parquet)")
        try:
            table = pd.read_parquet(path)
        except (OSError, ValueError) as exc:
            raise ValueError(f"envelope = {str(path)!r} is not a readable Parquet file: "
                             f"{exc}") from None
        table = table.rename(columns={"kg": "k_g"})
        return cls(table.to_dict("records"))

    def node(self, k_g: float, max_lambda: float, h_des: float, mu_s: float, mu_c: float,
             c_a: float, n: float) -> dict | None:
        """The point of the grid node with these parameters (SI as EnvelopePoint), or None
        when they are not a node."""
        wanted = dict(zip(NODE_FIELDS, (k_g, max_lambda, h_des, mu_s, mu_c, c_a, n), strict=True))
        for p in self.points:
            if all(math.isclose(float(p[k]), float(v), rel_tol=NODE_REL_TOL, abs_tol=1e-12)
                   for k, v in wanted.items()):
                return p
        return None

    def contains(self, k_g: float, max_lambda: float, h_des: float, xdot_des: float, *,
                 mu_s: float = MODERATE.mu_s, mu_c: float = MODERATE.mu_c,
                 c_a: float = MODERATE.c_a, n: float = MODERATE.n) -> bool | None:
        """Whether a set point lies inside the envelope at a node of its grid.

        Parameters
        ----------
        k_g : float
            Ground stiffness (N/m^n).
        max_lambda : float
            Largest λ_r (-).
        h_des : float
            Apex height (m).
        xdot_des : float
            Forward speed (m/s).
        mu_s, mu_c, c_a, n : float
            Friction (-), damping factor (s/m) and exponent (-) of the terrain (default
            Table 3's moderate ground, as the sweeps' custom terrains).

        Returns
        -------
        bool or None
            True when xdot_min_mps <= xdot_des <= xdot_max_mps of the node (a stride was
            found at both ends, and at every continuation step between them); False
            outside; None when (k_g, max λ, h_des, friction, damping, exponent) is not a
            node of the grid, or when the search found no stride at the node at all
            (unknown: not found is not proven absent).
        """
        p = self.node(k_g, max_lambda, h_des, mu_s, mu_c, c_a, n)
        if p is None:
            return None
        low, high = p["xdot_min_mps"], p["xdot_max_mps"]
        if low is None or high is None or not (math.isfinite(low) and math.isfinite(high)):
            return None
        return low - SPEED_TOL_MPS <= float(xdot_des) <= high + SPEED_TOL_MPS


@dataclass(frozen=True, kw_only=True)
class StrideExistence:
    """Whether a periodic stride with |τ| ≤ τ_max exists at a set point.

    Attributes
    ----------
    exists : bool
        solve_stride (route 'auto') returned a stride that re-simulates.
    status : str
        IPOPT's return status of the route that succeeded, or of the last route tried.
    solve_time_s : float
        IPOPT's wall time (s).
    solution : StrideSolution or None
        The stride, when it exists.
    """

    exists: bool
    status: str
    solve_time_s: float
    solution: StrideSolution | None = None

    def __bool__(self) -> bool:
        return self.exists


def stride_exists(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                  xdot_des: float, *, settings: OcpSettings | None = None,
                  allow_slip: bool = False) -> StrideExistence:
    """Solve the periodic minimum-effort stride at one set point (route 'auto').

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (its τ_max bounds the torque).
    terrain : Terrain
        Any compliant terrain.
    h_des : float
        Apex height (m).
    xdot_des : float
        Forward speed (m/s).
    settings : OcpSettings, optional
        Mesh and solver settings.
    allow_slip : bool
        Let the foot slide after touchdown.

    Returns
    -------
    StrideExistence
        Truthy when a stride exists; IPOPT's status either way. A failed solve is "no
        stride found" within the solver's limits, a lower bound of what exists.

    Raises
    ------
    ValueError
        A parameter is out of range (the message names it).
    """
    try:
        solution = solve_stride(robot, terrain, h_des, xdot_des, objective="effort", guess="auto",
                                settings=settings, allow_slip=allow_slip)
    except OcpFailed as exc:
        return StrideExistence(exists=False, status=exc.status, solve_time_s=exc.solve_time_s)
    return StrideExistence(exists=True, status=solution.status, solve_time_s=solution.solve_time_s,
                           solution=solution)



NEAREST_COUNT = 3
"""Set points with a stride that a failure report names."""
SCAN_SPEED_STEPS_MPS = (0.1, 0.2, 0.3)
"""The short scan's speed offsets from the failed set point (m/s), each tried below and
above it, nearest first."""
SCAN_HEIGHT_STEPS_M = (0.01,)
"""The short scan's apex-height offsets (m), tried at the failed speed."""
SCAN_ITERATIONS = 100
"""IPOPT iterations after which the short scan starts no further route at a set point
(route 'auto'; each solve stops after as many), so that a scan of every candidate ends
within a minute or two."""
SCAN_SETTINGS = OcpSettings(max_iter=SCAN_ITERATIONS)
"""The scan's solver limits per solve."""
SCAN_BUDGET_ITERATIONS = 8 * SCAN_ITERATIONS
"""The whole scan starts no further set point once it has spent this many IPOPT iterations
(on ground where no candidate has a stride, about a minute)."""
DISTANCE_SCALES = (0.01, 0.1)
"""A set point's distance from another: |Δh_des| in units of 0.01 m and |Δẋ_des| in units
of 0.1 m/s, combined as a Euclidean norm (1 cm of height weighs as 0.1 m/s of speed)."""


@dataclass(frozen=True, kw_only=True)
class NearbyStride:
    """A set point on the same ground where a periodic stride exists.

    Attributes
    ----------
    h_des, xdot_des : float
        Apex height (m) and forward speed (m/s).
    source : str
        'envelope' (inside a node's speed range of the envelope table) or 'scan' (solved).
    effort : float or None
        ∫τ² dt of the stride (N² m² s), when solved.
    """

    h_des: float
    xdot_des: float
    source: str
    effort: float | None = None


def set_point_distance(a: tuple[float, float], b: tuple[float, float]) -> float:
    """The distance (-) between two (h_des in m, ẋ_des in m/s) set points (DISTANCE_SCALES),
    to 9 digits (so that equal offsets below and above tie, and sort in their given order)."""
    return round(math.hypot((a[0] - b[0]) / DISTANCE_SCALES[0],
                            (a[1] - b[1]) / DISTANCE_SCALES[1]), 9)


def terrain_node(terrain: Terrain) -> dict[str, float] | None:
    """The envelope-node parameters of a terrain (NODE_FIELDS but h_des): k_g, max λ (λ_r at
    the impact instance that stands for i → ∞), friction, damping, exponent; None for a
    terrain without k_g."""
    if terrain.k_g is None:
        return None
    return {"k_g": terrain.k_g, "max_lambda": float(terrain.lambda_r(IN_PLACE_INSTANCE)),
            "mu_s": terrain.mu_s, "mu_c": terrain.mu_c, "c_a": terrain.c_a, "n": terrain.n}


def envelope_neighbours(envelope: Envelope, terrain: Terrain, h_des: float,
                        xdot_des: float) -> list[NearbyStride]:
    """The nearest set point with a stride at every node of the envelope on `terrain` (any
    height): the node's speed nearest xdot_des (m/s) inside its speed range; nearest first.
    Empty when the terrain is not on the envelope's grid."""
    node = terrain_node(terrain)
    if node is None:
        return []
    found = []
    for p in envelope.points:
        same = all(math.isclose(float(p[k]), float(v), rel_tol=NODE_REL_TOL, abs_tol=1e-12)
                   for k, v in node.items())
        low, high = p["xdot_min_mps"], p["xdot_max_mps"]
        if not same or low is None or high is None or not (math.isfinite(low)
                                                           and math.isfinite(high)):
            continue
        found.append(NearbyStride(h_des=float(p["h_des"]),
                                  xdot_des=float(min(max(xdot_des, low), high)),
                                  source="envelope"))
    return sorted(found, key=lambda s: set_point_distance((s.h_des, s.xdot_des),
                                                          (h_des, xdot_des)))


def scan_candidates(robot: DetailedModelParams, h_des: float,
                    xdot_des: float) -> list[tuple[float, float]]:
    """The short scan's set points around (h_des in m, xdot_des in m/s), nearest first:
    SCAN_SPEED_STEPS_MPS below and above the speed, SCAN_HEIGHT_STEPS_M below and above the
    height, inside StrideProblem's valid ranges."""
    points = [(h_des, round(xdot_des + sign * dv, 6)) for dv in SCAN_SPEED_STEPS_MPS
              for sign in (-1, 1)]
    points += [(round(h_des + sign * dh, 6), xdot_des) for dh in SCAN_HEIGHT_STEPS_M
               for sign in (-1, 1)]
    valid = [(h, v) for h, v in points if robot.L < h <= robot.L + 0.5 and 0.0 <= v <= 3.0]
    return sorted(valid, key=lambda p: set_point_distance(p, (h_des, xdot_des)))


def nearest_strides(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                    xdot_des: float, *, envelope: Envelope | None = None,
                    count: int = NEAREST_COUNT, max_iterations: int = SCAN_ITERATIONS,
                    budget_iterations: int = SCAN_BUDGET_ITERATIONS,
                    progress=None) -> list[NearbyStride]:
    """The nearest set points on `terrain` where a stride exists: from the envelope table
    when the terrain is on its grid, else by a short scan (scan_candidates, each solved by
    route 'auto' within max_iterations IPOPT iterations and SCAN_SETTINGS, until `count`
    are found or budget_iterations are spent), nearest first.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    terrain : Terrain
        The ground of the failed set point.
    h_des, xdot_des : float
        The failed set point: apex height (m) and forward speed (m/s).
    envelope : Envelope, optional
        The envelope table (Envelope.load of reproduction/envelope.parquet).
    count : int
        Most set points returned; the scan stops when it has found this many.
    max_iterations : int
        The scan's budget per set point (IPOPT iterations).
    budget_iterations : int
        The scan's budget in all: no set point is started once it is spent.
    progress : callable, optional
        Called with each scanned (h_des, xdot_des) before it is solved.

    Returns
    -------
    list of NearbyStride
        Empty when neither finds a stride (a lower bound: not found is not absent).
    """
    if envelope is not None:
        found = envelope_neighbours(envelope, terrain, h_des, xdot_des)
        if found:
            return found[:count]
    found = []
    with count_iterations() as ledger:
        for h, v in scan_candidates(robot, h_des, xdot_des):
            if len(found) >= count or ledger.total >= budget_iterations:
                break
            if progress is not None:
                progress((h, v))
            try:
                s = solve_stride(robot, terrain, h, v, objective="effort", guess="auto",
                                 settings=SCAN_SETTINGS, max_iterations=max_iterations)
            except OcpFailed:
                continue
            found.append(NearbyStride(h_des=h, xdot_des=v, source="scan", effort=s.cost))
    return found
