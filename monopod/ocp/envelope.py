"""The feasibility envelope: per terrain and apex height, the mean forward speeds at which a
periodic stride with |τ| ≤ τ_max exists, with the evidence for each verdict; the table of
those speeds and the queries on it.

A node is plain parameters (EnvelopePoint: k_g, max λ, friction, damping, exponent, h_des),
and speed_range maps it to a plain dict, one node at a time with nothing shared but the NLP
cache, so the sweep engine (monopod.sweep, kind 'envelope') runs the nodes in worker
processes. Speeds are the stride's mean forward speed (apex-to-apex distance over the
period, StrideProblem's speed 'mean').

The search at a node (speed_range):

- Strides may slip, as the controllers' do. The search runs first in the transcription
  where the foot sticks from touchdown (TRANSCRIPTIONS 'no_slip', which also models the
  recompressions of stiff deforming ground): that is the no-slip envelope. With allow_slip
  (the default) it is then extended in the transcription where the foot slides after
  touchdown until it sticks ('slip', single impact): from the ends of the no-slip runs,
  warm-started from their strides, then from its own starts at the speeds still without a
  stride. A no-slip stride is a stride whose slide lasts zero, so the envelope with slip
  holds the no-slip one.
- Starts: the seeds (ENVELOPE_SEEDS_MPS, each tried by the routes of SEED_ROUTES until one
  solves), then every held gait given (`held_gaits`: a gait a controller holds there is a
  stride that exists; its last stride, cut at the simulator's events, is the start). A start
  whose speed already has a stride is not tried.
- From each start that solves, the speed is continued up and down the grid
  ENVELOPE_SPEEDS_MPS (the map's speeds, then coarser to 3 m/s), every solve warm-started
  from the last stride of the chain, until a speed without a stride found (the bracket is
  then bisected, to ENVELOPE_RESOLUTION_MPS within the map's speeds) or one the search has
  already solved (the chains join).
- The ranges reported are the union of what every chain found (`intervals_mps`: runs of
  speeds tried in a row that all have a stride).

Verdicts at a speed (VERDICTS): 'stride' (a stride solved there, or between two speeds
solved in a row, and re-simulated within OcpSettings.max_resimulation_defect; its effort
stored), 'infeasible' (IPOPT reported local infeasibility there from more than one start),
else 'none_found' (the search above found none within ENVELOPE_SETTINGS' iteration limits;
the statuses stored): not found is not proven absent. The cost of transport of each
minimum-effort stride found is its positive hip work over weight × stride length, and the
node reports the smallest (none at zero advance).

The queries are in monopod.ocp.feasibility (Envelope: the table of nodes and the verdict on
a set point at a node of its grid; stride_exists: one set point on any terrain) and
monopod.ocp.nearest (the nearest set points with a stride, for a failure report).
"""
from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import asdict, dataclass, field

from monopod.controllers import CONTROLLERS
from monopod.ocp.guesses import held_gait_guess, slip_guess
from monopod.ocp.problem import OcpSettings, StrideProblem
from monopod.ocp.solution import OcpFailed, StrideSolution, WarmStartError
from monopod.ocp.stride import solve_by_replay, solve_stride
from monopod.params import MODERATE, DetailedModelParams, Terrain, make_terrain

MAP_STEP_MPS = 0.1
"""The grid's spacing up to FINE_UP_TO_MPS (m/s): the speeds of the studies' map, so that
every map speed with a stride has its own stride."""
FINE_UP_TO_MPS = 1.5
"""Up to this speed (m/s) the grid is MAP_STEP_MPS, above it COARSE_STEP_MPS."""
COARSE_STEP_MPS = 0.5
"""The grid's spacing above FINE_UP_TO_MPS, up to MAX_SPEED_MPS (m/s)."""
MAX_SPEED_MPS = 3.0
"""The search's upper end (StrideProblem's valid range, m/s)."""
ENVELOPE_SPEEDS_MPS = tuple(sorted(
    {round(MAP_STEP_MPS * i, 6) for i in range(round(FINE_UP_TO_MPS / MAP_STEP_MPS) + 1)}
    | {round(FINE_UP_TO_MPS + COARSE_STEP_MPS * i, 6)
       for i in range(round((MAX_SPEED_MPS - FINE_UP_TO_MPS) / COARSE_STEP_MPS) + 1)}))
"""The grid of mean speeds the search solves on (m/s)."""
ENVELOPE_RESOLUTION_MPS = 0.05
"""After a failure below FINE_UP_TO_MPS the boundary is bisected until the bracket is this
narrow (m/s); above it, once (to half COARSE_STEP_MPS)."""
ENVELOPE_SEEDS_MPS = (1.1, 0.8, 1.4)
"""The seeds' speeds (m/s), tried in this order; a seed whose speed already has a stride is
skipped, so a node with strides usually costs one seed."""
TRANSCRIPTIONS = ("no_slip", "slip")
"""The stance transcriptions, in the order searched: the foot sticking from touchdown
(StrideProblem allow_slip False; recompressions modelled as the start shows them), and
sliding after touchdown until it sticks (allow_slip True, one impact instance)."""
SEED_ROUTES = {"no_slip": ("replay", "held_gait", "spring_mass"), "slip": ("spring_mass",)}
"""The routes tried, in order, for the first seed in each transcription: the replay route
(on deforming ground only: the elastic stride replayed and cut at its recompressions), the
stride of xmp2_robust's held gait (guesses.held_gait_guess), the spring-mass stride; the
later seeds try the last route only (the held gaits given to the search start it too)."""
VERDICTS = ("stride", "none_found", "infeasible")
"""What the envelope can say of a set point at a node (module docstring)."""
INFEASIBLE_STATUS = "Infeasible_Problem_Detected"
"""IPOPT's status of local infeasibility."""
SEED_SETTINGS = OcpSettings(max_iter=150, max_wall_time_s=60.0)
"""Settings of the starts (cold, or from a held gait): the default mesh (a coarser flight
mesh loses strides on stiff ground to re-simulation defects above the tolerance)."""
ENVELOPE_SETTINGS = OcpSettings(max_iter=60, max_wall_time_s=30.0)
"""Settings of the chains' warm-started solves: the default mesh; an iteration limit that
fails fast (a warm-started solve that succeeds needs 10 to 50 iterations; near the boundary
IPOPT otherwise spends up to a minute proving infeasibility). The limit is in iterations,
so that what the envelope finds does not depend on how busy the cores are; the wall time
is a backstop only."""
CRUDE_SETTINGS = OcpSettings(max_iter=300, max_wall_time_s=10.0)
"""The crude checks' solver limits per solve."""
CRUDE_ITERATIONS = 600
"""A crude check starts no further route once its routes have spent this many IPOPT
iterations."""


@dataclass(frozen=True)
class EnvelopePoint:
    """One envelope node in plain parameters.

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
        """The node's terrain exactly as the sweeps build a custom one
        (params.make_terrain: permanent deformation as Fig. 12, a(i) = max λ − 1, β = 1,
        when max λ > 1)."""
        return make_terrain(None, kg=self.k_g, mu_s=self.mu_s, mu_c=self.mu_c, c_a=self.c_a,
                            n=self.n, max_lambda=self.max_lambda)


@dataclass(frozen=True)
class HeldGait:
    """A gait a controller holds at a node (it met the acceptance with |τ| ≤ τ_max): a
    witness that a stride exists near its set point, and a start of the search.

    Parameters
    ----------
    controller : str
        A name of monopod.controllers.CONTROLLERS.
    xdot_des : float
        The set point's forward speed (m/s; the acceptance judges the mean speed).
    """

    controller: str
    xdot_des: float

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller = {self.controller!r} must be one of "
                             f"{', '.join(CONTROLLERS)}")
        if not (isinstance(self.xdot_des, (int, float)) and 0.0 <= self.xdot_des <= MAX_SPEED_MPS):
            raise ValueError(f"xdot_des = {self.xdot_des!r} m/s must be in [0, "
                             f"{MAX_SPEED_MPS:g}]")


def format_held_gaits(gaits) -> str:
    """Held gaits as the sweep's text input: 'controller:speed' joined by commas, sorted
    (the same gaits give the same text)."""
    return ",".join(sorted(f"{g.controller}:{g.xdot_des:g}" for g in gaits))


def parse_held_gaits(text: str) -> tuple[HeldGait, ...]:
    """The held gaits of format_held_gaits' text ('' for none).

    Raises
    ------
    ValueError
        An entry is not 'controller:speed' with a known controller and a speed in m/s.
    """
    gaits = []
    for entry in filter(None, (e.strip() for e in str(text).split(","))):
        name, _, speed = entry.partition(":")
        try:
            value = float(speed)
        except ValueError:
            raise ValueError(f"held_gaits entry {entry!r} must be 'controller:speed' (m/s)") \
                from None
        gaits.append(HeldGait(name, value))
    return tuple(gaits)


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


def _grid_speed(xdot: float) -> float:
    """A speed rounded to 1e-6 m/s: the key of the search's records."""
    return round(float(xdot), 6)


@dataclass
class _SpeedRecord:
    """What the search met at one speed: the best stride of each transcription and every
    failed attempt's (transcription, start, status)."""

    strides: dict[str, dict] = field(default_factory=dict)
    failures: list[tuple[str, str, str]] = field(default_factory=list)

    def verdict(self, transcriptions: tuple[str, ...]) -> str:
        """VERDICTS over the strides and failures of these transcriptions."""
        if any(k in self.strides for k in transcriptions):
            return "stride"
        starts = {start for kind, start, status in self.failures
                  if status == INFEASIBLE_STATUS and kind in transcriptions}
        return "infeasible" if len(starts) > 1 else "none_found"

    def best(self, transcriptions: tuple[str, ...]) -> dict | None:
        """The least-effort stride of these transcriptions, with its transcription."""
        found = [{**self.strides[k], "transcription": k} for k in transcriptions
                 if k in self.strides]
        return min(found, key=lambda e: e["effort"], default=None)


class _NodeSearch:
    """The search at one node (speed_range): the records per speed, the strides found (the
    chains' warm starts) and the solves. `admitted` are the transcriptions whose strides
    count as solved for the phase running (no slip: its own; slip: both)."""

    def __init__(self, robot: DetailedModelParams, point: EnvelopePoint, *,
                 settings: OcpSettings, speeds: tuple[float, ...], resolution: float):
        self.robot, self.point, self.terrain = robot, point, point.terrain()
        self.settings, self.speeds, self.resolution = settings, speeds, resolution
        self.records: dict[float, _SpeedRecord] = {}
        self.found: dict[float, StrideSolution] = {}
        self.admitted: tuple[str, ...] = TRANSCRIPTIONS[:1]
        self.solves = 0

    def solved(self, xdot: float) -> bool:
        rec = self.records.get(_grid_speed(xdot))
        return rec is not None and any(k in rec.strides for k in self.admitted)

    def attempt(self, xdot: float, transcription: str, start: str, solve) -> StrideSolution | None:
        """One solve at xdot (m/s); its stride or failure recorded under `start`."""
        self.solves += 1
        key = _grid_speed(xdot)
        rec = self.records.setdefault(key, _SpeedRecord())
        try:
            s = solve()
        except (OcpFailed, WarmStartError) as exc:
            status = getattr(exc, "status", None) or "No_Held_Gait"
            rec.failures.append((transcription, start, status))
            return None
        entry = {"effort": float(s.effort), "apex_speed_mps": s.apex_speed,
                 "cost_of_transport": cost_of_transport(s, self.robot),
                 "slip_s": float(s.slip_interval[1] - s.slip_interval[0]), "start": start}
        known = rec.strides.get(transcription)
        if known is None or entry["effort"] < known["effort"]:
            rec.strides[transcription] = entry
        self.found.setdefault(key, s)
        return s

    def solve(self, xdot: float, transcription: str, guess,
              settings: OcpSettings | None = None) -> StrideSolution:
        return solve_stride(self.robot, self.terrain, self.point.h_des, xdot, objective="effort",
                            speed="mean", guess=guess, settings=settings or self.settings,
                            allow_slip=transcription == "slip")

    def route(self, name: str, transcription: str, xdot: float, controller: str = "xmp2_robust"):
        """The solve of a start route at xdot (a callable for attempt)."""
        h = self.point.h_des
        if name == "replay":
            return lambda: solve_by_replay(StrideProblem(
                self.robot, self.terrain, h, xdot, speed="mean", settings=SEED_SETTINGS))
        if name == "held_gait":
            return lambda: self.solve(xdot, transcription, held_gait_guess(
                self.robot, self.terrain, h, xdot, controller=controller), SEED_SETTINGS)
        return lambda: self.solve(xdot, transcription,
                                  slip_guess(self.robot, self.terrain, h, xdot), SEED_SETTINGS)

    def neighbour(self, xdot: float, direction: int) -> float | None:
        """The next speed above (direction +1) or below (-1) xdot among the grid and the
        speeds tried (a bisection's), None past the end."""
        speeds = {*self.speeds, *(v for v in self.records if v <= self.speeds[-1] + 1e-9)}
        side = [v for v in speeds if (v > xdot + 1e-9 if direction > 0 else v < xdot - 1e-9)]
        return (min(side) if direction > 0 else max(side)) if side else None

    def chain(self, xdot: float, stride: StrideSolution, kind: str, origin: str,
              directions: tuple[int, ...] = (+1, -1)) -> None:
        """Continue in transcription `kind` from (xdot, stride) along the grid, every solve
        warm-started from the chain's last stride, until a speed where none is found (the
        bracket is then bisected) or one already solved."""
        start = f"chain from {origin}"
        for direction in directions:
            good, last = xdot, stride
            while (trial := self.neighbour(good, direction)) is not None \
                    and not self.solved(trial):
                found = self.attempt(trial, kind, start,
                                     lambda t=trial, g=last: self.solve(t, kind, g))
                if found is None:
                    self._bisect(good, trial, last, kind, start)
                    break
                good, last = trial, found

    def _bisect(self, good: float, bad: float, last: StrideSolution, kind: str,
                start: str) -> None:
        """Bisect [good, bad] to the resolution (above FINE_UP_TO_MPS, once)."""
        resolution = self.resolution if min(good, bad) < FINE_UP_TO_MPS else \
            0.5 * COARSE_STEP_MPS
        while abs(bad - good) > resolution + 1e-9:
            middle = _grid_speed(0.5 * (good + bad))
            if self.solved(middle):
                return
            found = self.attempt(middle, kind, start,
                                 lambda m=middle, g=last: self.solve(m, kind, g))
            if found is None:
                bad = middle
            else:
                good, last = middle, found

    def run_starts(self, kind: str, seeds: tuple[float, ...], held_gaits, deforming: bool):
        """The seeds (by SEED_ROUTES[kind]), then the held gaits, in transcription `kind`, each
        whose speed is not solved yet, and a chain from each that solves. Returns the held
        gaits tried and solved."""
        for i, xdot in enumerate(seeds):
            for name in SEED_ROUTES[kind] if i == 0 else SEED_ROUTES[kind][-1:]:
                if self.solved(xdot) or (name == "replay" and not deforming):
                    continue
                found = self.attempt(xdot, kind, f"seed {xdot:g} {name}",
                                     self.route(name, kind, xdot))
                if found is not None:
                    self.chain(xdot, found, kind, f"seed {xdot:g}")
        tried = solved = 0
        for gait in held_gaits:
            xdot = _grid_speed(gait.xdot_des)
            if self.solved(xdot):
                continue
            tried += 1
            found = self.attempt(xdot, kind, f"held {gait.controller}",
                                 self.route("held_gait", kind, xdot, gait.controller))
            if found is not None:
                solved += 1
                self.chain(xdot, found, kind, f"held {gait.controller} {xdot:g}")
        return tried, solved

    def extend(self, kind: str) -> None:
        """From each end of the runs solved so far, the next speed tried in `kind`,
        warm-started from the end's stride, and a chain outward from each that solves."""
        rows = [{"xdot_mps": v, "verdict": "stride" if self.solved(v) else "none_found"}
                for v in sorted(self.records)]
        for low, high in intervals(rows):
            for end, direction in ((high, +1), (low, -1)):
                trial = self.neighbour(end, direction)
                if trial is None or self.solved(trial):
                    continue
                origin = f"end {end:g}"
                found = self.attempt(trial, kind, f"chain from {origin}",
                                     lambda t=trial, g=self.found[end]: self.solve(t, kind, g))
                if found is None:
                    self._bisect(end, trial, self.found[end], kind, f"chain from {origin}")
                else:
                    self.chain(trial, found, kind, origin, directions=(direction,))


def intervals(rows: list[dict], key: str = "verdict") -> list[list[float]]:
    """Maximal runs of speeds tried in a row (sorted by speed) that all have a stride, as
    [low, high] pairs (m/s), in order.

    Parameters
    ----------
    rows : list of dict
        speed_range's per-speed records (xdot_mps and the verdict under `key`).
    key : str
        Which verdict: 'verdict' (slip allowed as searched) or 'verdict_no_slip'.
    """
    runs: list[list[float]] = []
    previous = None
    for row in sorted(rows, key=lambda r: r["xdot_mps"]):
        if row[key] == "stride":
            if previous == "stride":
                runs[-1][1] = row["xdot_mps"]
            else:
                runs.append([row["xdot_mps"], row["xdot_mps"]])
        previous = row[key]
    return runs


def speed_range(robot: DetailedModelParams, point: EnvelopePoint, *,
                allow_slip: bool = True, held_gaits: tuple[HeldGait, ...] = (),
                seeds: tuple[float, ...] = ENVELOPE_SEEDS_MPS,
                settings: OcpSettings = ENVELOPE_SETTINGS,
                resolution: float = ENVELOPE_RESOLUTION_MPS,
                max_speed: float = MAX_SPEED_MPS) -> dict:
    """The mean forward speeds with a periodic stride at one node, and the evidence.

    The no-slip search runs first (seeds, held gaits, chains); with allow_slip the slip
    search then extends it: from the ends of the no-slip runs, then its own seeds and the
    held gaits at speeds still without a stride (module docstring).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    point : EnvelopePoint
        Terrain and apex height.
    allow_slip : bool
        Strides may slip (the default); False: the no-slip envelope alone.
    held_gaits : tuple of HeldGait
        Gaits controllers hold at the node: starts of the search besides the seeds.
    seeds : tuple of float
        The seeds' speeds (m/s, on ENVELOPE_SPEEDS_MPS), in order.
    settings : OcpSettings
        Settings of the chains' solves.
    resolution : float
        Bisection resolution (m/s).
    max_speed : float
        The search's upper end (m/s, at most MAX_SPEED_MPS).

    Returns
    -------
    dict
        The node's fields and allow_slip; intervals_mps ([low, high] runs of speeds tried
        in a row with a stride, slip allowed when allow_slip) and intervals_no_slip_mps
        (no-slip strides only); xdot_min_mps and xdot_max_mps, the slowest and fastest
        speed with a stride (None without any); first_none_below_mps /
        first_none_above_mps, the nearest speeds tried below and above them without a
        stride found (None when the search reached 0 m/s or max_speed); speeds, per speed
        tried: xdot_mps, verdict and verdict_no_slip (VERDICTS), statuses (IPOPT's of the
        failed attempts, by count) and, with a stride, its effort (∫τ² dt of the best
        found, N² m² s), transcription, apex_speed_mps, cost_of_transport and slip_s (its
        slide, s); cost_of_transport_min (-) and its speed; held_gaits_tried (held gaits
        whose speed had no stride when reached, per transcription searched) and
        held_gaits_solved; solves, failures, failure_statuses (by count), time_s.
    """
    if not 0.0 < max_speed <= MAX_SPEED_MPS:
        raise ValueError(f"max_speed = {max_speed!r} m/s must be in (0, {MAX_SPEED_MPS:g}]")
    off_grid = [v for v in seeds if _grid_speed(v) not in ENVELOPE_SPEEDS_MPS]
    if off_grid:
        raise ValueError(f"seeds = {seeds!r}: {off_grid} m/s are not on ENVELOPE_SPEEDS_MPS")
    started = time.perf_counter()
    search = _NodeSearch(robot, point, settings=settings, resolution=resolution,
                         speeds=tuple(v for v in ENVELOPE_SPEEDS_MPS if v <= max_speed + 1e-9))
    deforming = float(point.terrain().lambda_r(1)) > 1.0
    seeds = tuple(_grid_speed(v) for v in seeds if v <= max_speed)
    gaits = tuple(g for g in held_gaits if g.xdot_des <= max_speed)
    tried, solved = search.run_starts("no_slip", seeds, gaits, deforming)
    kinds = TRANSCRIPTIONS if allow_slip else TRANSCRIPTIONS[:1]
    if allow_slip:
        search.admitted = kinds
        search.extend("slip")
        more_tried, more_solved = search.run_starts("slip", seeds, gaits, deforming)
        tried, solved = tried + more_tried, solved + more_solved
    return _node_result(point, search, kinds, tried, solved, time.perf_counter() - started)


def _node_result(point: EnvelopePoint, search: _NodeSearch, kinds: tuple[str, ...],
                 tried: int, solved: int, elapsed: float) -> dict:
    """speed_range's dict from the search's records."""
    rows, statuses = [], Counter()
    plain = TRANSCRIPTIONS[:1]
    for xdot in sorted(search.records):
        rec = search.records[xdot]
        failed = Counter(status for _, _, status in rec.failures)
        statuses.update(failed)
        row = {"xdot_mps": xdot, "verdict": rec.verdict(kinds),
               "verdict_no_slip": rec.verdict(plain), "statuses": dict(failed)}
        best = rec.best(kinds)
        if best is not None:
            row.update({k: best[k] for k in ("effort", "transcription", "apex_speed_mps",
                                              "cost_of_transport", "slip_s")})
        rows.append(row)
    found = [r["xdot_mps"] for r in rows if r["verdict"] == "stride"]
    low, high = (min(found), max(found)) if found else (None, None)
    below = [r["xdot_mps"] for r in rows if low is not None and r["xdot_mps"] < low]
    above = [r["xdot_mps"] for r in rows if high is not None and r["xdot_mps"] > high]
    moving = [r for r in rows if "cost_of_transport" in r and math.isfinite(r["cost_of_transport"])]
    best_cot = min(moving, key=lambda r: r["cost_of_transport"], default=None)
    return {**asdict(point), "allow_slip": len(kinds) > 1, "intervals_mps": intervals(rows),
            "intervals_no_slip_mps": intervals(rows, key="verdict_no_slip"),
            "xdot_min_mps": low, "xdot_max_mps": high,
            "first_none_below_mps": max(below) if below else None,
            "first_none_above_mps": min(above) if above else None,
            "speeds": rows,
            "cost_of_transport_min": best_cot["cost_of_transport"] if best_cot else None,
            "cost_of_transport_speed_mps": best_cot["xdot_mps"] if best_cot else None,
            "held_gaits_tried": tried, "held_gaits_solved": solved,
            "solves": search.solves, "failures": sum(statuses.values()),
            "failure_statuses": dict(statuses), "time_s": elapsed}


def crude_checks(robot: DetailedModelParams, point: EnvelopePoint, found: dict, *,
                 settings: OcpSettings = CRUDE_SETTINGS,
                 max_iterations: int = CRUDE_ITERATIONS) -> list[dict]:
    """The crude route (the spring-mass stride of the set point alone, no warm start, no
    slip) at the middle of a node's no-slip speeds up to FINE_UP_TO_MPS (the map's
    speeds).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    point : EnvelopePoint
        Terrain and apex height.
    found : dict
        speed_range's result at the node.
    settings : OcpSettings
        Settings of every solve of the route.
    max_iterations : int
        The route starts no further step once its solves have spent this many IPOPT
        iterations (solve_stride's max_iterations): counted in iterations, not seconds.

    Returns
    -------
    list of dict
        Per speed checked (one): xdot_mps, status (IPOPT's), route (the route that
        succeeded, None on failure), time_s (s), success. Empty without a no-slip stride
        at the node.
    """
    solved = [r["xdot_mps"] for r in found["speeds"] if r["verdict_no_slip"] == "stride"
              and r["xdot_mps"] <= FINE_UP_TO_MPS]
    if not solved:
        return []
    middle = min(solved, key=lambda v: abs(v - 0.5 * (min(solved) + max(solved))))
    checks = []
    for xdot in (middle,):
        started = time.perf_counter()
        try:
            s = solve_stride(robot, point.terrain(), point.h_des, xdot, objective="effort",
                             speed="mean", guess="crude", settings=settings,
                             max_iterations=max_iterations)
            status, source = s.status, s.guess_source
        except OcpFailed as exc:
            status, source = exc.status, None
        checks.append({"xdot_mps": xdot, "status": status, "route": source,
                       "time_s": time.perf_counter() - started, "success": source is not None})
    return checks


def envelope(robot: DetailedModelParams, points: list[EnvelopePoint], *,
             allow_slip: bool = True, held_gaits: dict | None = None,
             settings: OcpSettings = ENVELOPE_SETTINGS, progress=None) -> list[dict]:
    """speed_range at every node, in order, in this process (the sweep engine's kind
    'envelope' runs the same nodes in worker processes).

    Parameters
    ----------
    robot : DetailedModelParams
        The robot.
    points : list of EnvelopePoint
        The grid.
    allow_slip : bool
        As for speed_range.
    held_gaits : dict, optional
        Per EnvelopePoint, its HeldGait tuple.
    settings : OcpSettings
        Settings of the chains' solves.
    progress : callable, optional
        Called with each node's result as it finishes.

    Returns
    -------
    list of dict
        speed_range's result per node.
    """
    results = []
    for point in points:
        results.append(speed_range(robot, point, allow_slip=allow_slip,
                                   held_gaits=(held_gaits or {}).get(point, ()),
                                   settings=settings))
        if progress is not None:
            progress(results[-1])
    return results
