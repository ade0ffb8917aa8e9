"""The nearest set points with a periodic stride on the same ground, for a failure report:
from the envelope table when the ground is on its grid (monopod.ocp.feasibility.Envelope), else
by a short scan of set points around the failed one, solved within an iteration budget.
Speeds are the stride's mean forward speed (m/s), heights apex heights (m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from monopod.ocp.feasibility import NODE_REL_TOL, Envelope
from monopod.ocp.problem import IN_PLACE_INSTANCE, OcpSettings
from monopod.ocp.solution import OcpFailed
from monopod.ocp.solver import count_iterations
from monopod.ocp.stride import solve_stride
from monopod.params import DetailedModelParams, Terrain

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
        if not same or not p["allow_slip"] or not p["intervals_mps"]:
            continue
        nearest = min((min(max(xdot_des, low), high) for low, high in p["intervals_mps"]),
                      key=lambda v: abs(v - xdot_des))
        found.append(NearbyStride(h_des=float(p["h_des"]), xdot_des=float(nearest),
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
