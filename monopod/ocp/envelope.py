"""The feasibility envelope: per terrain and apex height, the speeds at which a periodic
stride with |τ| ≤ τ_max exists.

A point is plain parameters (EnvelopePoint: k_g, max λ, friction, h_des), and speed_range
maps it to a plain dict, one point at a time with nothing shared but the NLP cache, so a
sweep engine can run the points in any order or in parallel. At each point the speed is
continued from a seed up (and down) in steps of ENVELOPE_STEP_MPS, every solve warm-started
from the last stride found, until no stride is found; the boundary is then bisected to
ENVELOPE_RESOLUTION_MPS between the last speed with a stride and the first without one
found (a warm-started solve that fails within ENVELOPE_SETTINGS' limits: outside means "no
stride found", a lower bound of the true envelope). A speed
counts as feasible only when solve_stride returns a stride: IPOPT succeeded and the stride
re-simulates within OcpSettings.max_resimulation_defect. The cost of transport of each
minimum-effort stride found is its positive hip work over weight × stride length, and the
point reports the smallest along the way.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from monopod.ocp.guesses import slip_guess
from monopod.ocp.problem import OcpSettings
from monopod.ocp.solution import OcpFailed, StrideSolution
from monopod.ocp.stride import solve_stride
from monopod.params import MODERATE, DetailedModelParams, Terrain, permanent_deformation

ENVELOPE_STEP_MPS = 0.3
"""Continuation step in forward speed (m/s)."""
ENVELOPE_RESOLUTION_MPS = 0.05
"""Bisection stops when the bracket is this narrow (m/s)."""
ENVELOPE_SEEDS_MPS = (0.8, 0.5, 1.1, 0.3)
"""Speeds tried, in order, for the first stride of a point (m/s): the spring-mass stride
solved directly at each, then the crude route (with its continuation) at the first."""
MAX_SPEED_MPS = 3.0
"""The search's upper end (StrideProblem's valid range, m/s)."""
ENVELOPE_SETTINGS = OcpSettings(max_iter=100, max_wall_time_s=3.0)
"""Settings of the envelope's solves: the default mesh; limits that fail fast (a warm-started
solve that succeeds needs 10 to 50 iterations, well under a second; near the boundary IPOPT
otherwise spends up to a minute proving infeasibility)."""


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
    """

    k_g: float
    max_lambda: float
    h_des: float
    mu_s: float = MODERATE.mu_s
    mu_c: float = MODERATE.mu_c

    def terrain(self) -> Terrain:
        """The point's terrain: MODERATE's damping and exponent, the point's k_g and
        friction, permanent deformation as Fig. 12 (a(i) = max λ − 1, β = 1) when max λ > 1."""
        base = MODERATE.with_(name=f"k_g {self.k_g:g}", source="envelope", k_g=self.k_g,
                              mu_s=self.mu_s, mu_c=self.mu_c)
        return permanent_deformation(base, self.max_lambda) if self.max_lambda > 1 else base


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


def speed_range(robot: DetailedModelParams, point: EnvelopePoint,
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

    def attempt(xdot: float, guess) -> StrideSolution | None:
        tally["solves"] += 1
        try:
            s = solve_stride(robot, terrain, point.h_des, xdot, "effort", guess, settings)
        except OcpFailed as exc:
            tally["failures"] += 1
            tally["statuses"][exc.status] = tally["statuses"].get(exc.status, 0) + 1
            return None
        cot = cost_of_transport(s, robot)
        if cot < best["cot"]:
            best.update(cot=cot, speed=xdot)
        return s

    seed = None
    for xdot in seeds:   # the spring-mass stride solved directly, the cheapest start
        seed = attempt(xdot, slip_guess(robot, terrain, point.h_des, xdot))
        if seed is not None:
            break
    if seed is None:     # the crude route's continuation, at the first seed only
        xdot = seeds[0]
        seed = attempt(xdot, "crude")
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


def envelope(robot: DetailedModelParams, points: list[EnvelopePoint],
             settings: OcpSettings = ENVELOPE_SETTINGS, progress=None) -> list[dict]:
    """speed_range at every point, in order.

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
        results.append(speed_range(robot, point, settings))
        if progress is not None:
            progress(results[-1])
    return results
