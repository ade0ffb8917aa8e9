"""Terrain memory and terrain schedules for the hybrid simulator (Section 3).

Every terrain point the foot has hit keeps its memory (y_e, i, λ_r) — the residual depth
y_e^i (m, positive into the ground), the number of impact instances i so far and the
restitution coefficient λ_r^i of the last one — so a rebound or a hop in place lands back in
its own crater and continues the sequence of impact instances (Eq. (19)).

Models (params.Terrain.model):
- 'viscoplastic', Eqs. (18)-(22): compression with λ_c^i on top of y_e^{i-1}, restitution
  with λ_r^i on top of y_e^i (Eq. (22), from the generated `residual_depth`).
- 'hunt_crossley', Eqs. (16)-(17): λ_c = λ_r = 1 and y_e = 0 at every instance.
- fixed λ (Terrain.fixed_lambda, Fig. 4): λ_c = 1, λ_r = fixed_lambda at every instance.
- 'rigid': the Simple Model's revolute foot; no memory needed.

Crater holes (the rule at a crater's rim). The foot is a point and a crater's radius
(SimOptions.contact_radius) only says which touchdowns land in it, so its rim is not a
wall: a foot in flight below the undeformed surface y = 0 is in the hole of the crater it
left (or entered), and until it rises above y = 0 again it can land only on that crater's
surface y = −y_e, wherever it moves sideways; the crater's impact sequence then continues
(Eq. (19)). The penetration at every touchdown is therefore zero relative to the surface it
lands on, and the ground force starts from 0 (no force jump). Without this rule a foot
leaving its crater sideways below y = 0 met the undeformed ground "inside" it at once: a
touchdown with millimetres of initial penetration, a force step and contacts of ~0.2 ms.

A TerrainSchedule changes the ground by time (Fig. 10: stiff → moderate → soft): the
terrain in force at a touchdown governs that whole contact; a new terrain starts fresh
(no craters).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

from monopod.params import Terrain

CONTACT_RADIUS_M = 5e-3
"""A touchdown this close (m) to a crater lands in it (the default of
SimOptions.contact_radius, and the crater half-width the animations draw)."""


@dataclass
class TerrainPoint:
    """Memory of one terrain point (a crater).

    Parameters
    ----------
    x : float
        Horizontal position of the first impact (m).
    y_e : float
        Residual depth of the last completed compression (m, positive into the ground).
    i : int
        Impact instances so far.
    lambda_r : float
        λ_r of instance i (-).
    """

    x: float
    y_e: float = 0.0
    i: int = 0
    lambda_r: float = 1.0


@dataclass
class ImpactInstance:
    """Coefficients of one impact instance i at a point, Eqs. (18)-(19).

    Compression uses lambda_c on top of y_e_prev; restitution (after max compression) uses
    lambda_r on top of y_e (filled at maximum compression by `TerrainMemory.max_compression`).

    Parameters
    ----------
    i : int
        The impact instance (≥ 1).
    lambda_c : float
        λ_c^i of (19) (-).
    y_e_prev : float
        y_e^{i−1} (m).
    lambda_r : float, optional
        λ_r^i of (20) (-), known from maximum compression on.
    y_e : float, optional
        y_e^i of (22) (m), known from maximum compression on.
    """

    i: int
    lambda_c: float
    y_e_prev: float
    lambda_r: float | None = None
    y_e: float | None = None

    def coefficients(self, phase: str) -> tuple[float, float]:
        """The coefficients of (18) in a phase.

        Parameters
        ----------
        phase : str
            "compression" (λ_c on y_e^{i−1}) or anything else for restitution (λ_r on y_e^i).

        Returns
        -------
        (float, float)
            λ (-) and y_e (m).
        """
        if phase == "compression":
            return self.lambda_c, self.y_e_prev
        return self.lambda_r, self.y_e


class TerrainMemory:
    """Craters of one compliant terrain: the list of TerrainPoints, found by horizontal
    position.

    Parameters
    ----------
    terrain : Terrain
        Not rigid.
    radius : float
        A touchdown within `radius` (m) of a point's x lands in that crater.
    residual_depth : callable
        The generated Eq. (22) function (y_cmax, y_e_prev, lambda_c, lambda_r, n) -> y_e
        (m), returning a float.
    """

    def __init__(self, terrain: Terrain, radius: float,
                 residual_depth: Callable[..., float]):
        if terrain.model == "rigid":
            raise ValueError("terrain.model = 'rigid' has no compliant-contact memory; "
                             "use the Simple Model path for rigid ground")
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"contact_radius = {radius!r} must be in (0, inf) m")
        self.terrain = terrain
        self.radius = radius
        self._residual_depth = residual_depth
        self.points: list[TerrainPoint] = []

    def point_at(self, x: float) -> TerrainPoint:
        """The crater under horizontal position `x` (m), created fresh if there is none.

        Returns
        -------
        TerrainPoint
        """
        point = self.crater_at(x)
        if point is None:
            point = TerrainPoint(x=x)
            self.points.append(point)
        return point

    def crater_at(self, x: float) -> TerrainPoint | None:
        """The crater whose radius covers `x` (m), the nearest; None if there is none.

        Returns
        -------
        TerrainPoint or None
        """
        inside = [p for p in self.points if abs(p.x - x) <= self.radius]
        return min(inside, key=lambda p: abs(p.x - x)) if inside else None

    def region(self, x: float) -> tuple[float, float, float]:
        """The stretch of ground around `x` (m) with one surface depth.

        Where two craters' radii overlap, the nearer crater covers x (crater_at, point_at),
        so a crater's stretch ends at the midpoint to an overlapping neighbour, not at its
        radius: the surface a foot is over is always the crater a touchdown there lands in.

        Returns
        -------
        (float, float, float)
            x_a, x_b (m): the interval around x with a constant surface depth; y_e (m): that
            depth (the covering crater's residual depth, or 0).
        """
        p = self.crater_at(x)
        if p is not None:
            x_a, x_b = p.x - self.radius, p.x + self.radius
            for q in self.points:
                if q is not p and abs(q.x - p.x) <= 2.0 * self.radius:   # radii overlap
                    midpoint = 0.5 * (p.x + q.x)
                    x_a, x_b = (max(x_a, midpoint), x_b) if q.x < p.x else (x_a, min(x_b, midpoint))
            return x_a, x_b, p.y_e
        left = max((p.x + self.radius for p in self.points if p.x < x), default=-math.inf)
        right = min((p.x - self.radius for p in self.points if p.x > x), default=math.inf)
        return left, right, 0.0

    def start_instance(self, point: TerrainPoint) -> ImpactInstance:
        """A new impact instance i+1 at `point` (touchdown or recompression), Eq. (19).

        Parameters
        ----------
        point : TerrainPoint

        Returns
        -------
        ImpactInstance
            With λ_c and y_e^{i} of the point; λ_r, y_e unknown until maximum compression.
        """
        i = point.i + 1
        if self.terrain.fixed_lambda is not None or self.terrain.model == "hunt_crossley":
            lambda_c = 1.0
        else:
            lambda_c = 1.0 if i == 1 else point.lambda_r  # Eq. (19)
        return ImpactInstance(i=i, lambda_c=lambda_c, y_e_prev=point.y_e)

    def max_compression(self, point: TerrainPoint, inst: ImpactInstance,
                        y_cmax: float) -> ImpactInstance:
        """At maximum compression ẏ_g = 0 (Table 1, step 3): λ_r^i by (20), y_e^i by (22).

        Parameters
        ----------
        point : TerrainPoint
            Updated in place (i, y_e, lambda_r).
        inst : ImpactInstance
            The instance in progress, completed in place.
        y_cmax : float
            The maximum penetration of this instance (m).

        Returns
        -------
        ImpactInstance
            `inst`, completed.
        """
        if self.terrain.model == "hunt_crossley":
            lambda_r, y_e = 1.0, 0.0
        else:
            lambda_r = self.terrain.lambda_r(inst.i)  # Eq. (20) (or the fixed λ of Fig. 4)
            if lambda_r < inst.lambda_c:
                raise ValueError(f"lambda_r({inst.i}) = {lambda_r} < lambda_c = "
                                 f"{inst.lambda_c}: (20) must give λ_r^i >= λ_c^i >= 1")
            y_e = float(self._residual_depth(y_cmax, inst.y_e_prev, inst.lambda_c,
                                             lambda_r, self.terrain.n))  # Eq. (22)
        inst.lambda_r, inst.y_e = lambda_r, y_e
        point.i, point.y_e, point.lambda_r = inst.i, y_e, lambda_r
        return inst


@dataclass(frozen=True)
class TerrainSchedule:
    """Terrains by time (Fig. 10: stiff → moderate → soft).

    Parameters
    ----------
    entries : tuple of (float, Terrain)
        (t_start (s), terrain), strictly increasing times, the first at t = 0.
    """

    entries: tuple[tuple[float, Terrain], ...] = field(default=())

    def __post_init__(self) -> None:
        if not self.entries:
            raise ValueError("TerrainSchedule.entries must hold at least one (t, Terrain)")
        times = [t for t, _ in self.entries]
        if times[0] != 0.0 or any(b <= a for a, b in pairwise(times)):
            raise ValueError(f"TerrainSchedule times {times} must start at 0 and increase")
        for _, terr in self.entries:
            if not isinstance(terr, Terrain):
                raise ValueError(f"TerrainSchedule entry {terr!r} is not a params.Terrain")

    @staticmethod
    def of(terrain: Terrain | TerrainSchedule | Sequence[tuple[float, Terrain]]
           ) -> TerrainSchedule:
        """A schedule from a Terrain (in force from t = 0), a schedule (returned as is) or a
        list of (t_start (s), Terrain).

        Returns
        -------
        TerrainSchedule
        """
        if isinstance(terrain, TerrainSchedule):
            return terrain
        if isinstance(terrain, Terrain):
            return TerrainSchedule(((0.0, terrain),))
        return TerrainSchedule(tuple((float(t), tr) for t, tr in terrain))

    def index_at(self, t: float) -> int:
        """Index of the entry in force at time t (s)."""
        k = 0
        for j, (t0, _) in enumerate(self.entries):
            if t >= t0:
                k = j
        return k

    def at(self, t: float) -> Terrain:
        """The terrain in force at time `t` (s)."""
        return self.entries[self.index_at(t)][1]

    def change_times(self) -> list[float]:
        """The times (s) at which the terrain changes."""
        return [t for t, _ in self.entries[1:]]
