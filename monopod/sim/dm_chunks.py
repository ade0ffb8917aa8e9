"""How long the Detailed Model's integrator chunks are: sized to the phase, from the last
contact's segment durations, the predicted touchdown in flight and the stop of a slip on
huge friction. The chunks are a numerical device: the events do not depend on them beyond
the event tolerance (tests)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monopod.sim.dm_contact import Contact
from monopod.sim.dm_dae import OUT, DMStructures
from monopod.sim.options import SimOptions

SLIP_CHUNK_FLOOR_S = 1e-7  # s, the shortest chunk in slip (ChunkPlanner.slip_horizon)


@dataclass
class Segment:
    """A stretch of one structure and phase within a contact (or the whole flight), for
    sizing the chunks: its key (structure, phase), start time (s), ordinal since the
    touchdown and the contact it belongs to."""

    key: tuple | None = None
    t_start: float = 0.0
    ordinal: int = 0
    contact: Contact | None = None


class ChunkPlanner:
    """The chunk lengths of one run, and the durations (s) of the last contact's segments
    by (structure, phase, ordinal).

    Parameters
    ----------
    structures : DMStructures
        The DM's DAEs (their grid sizes).
    options : SimOptions
        dt_flight, dt_contact and stick_speed are read.
    gravity : float
        Gravitational acceleration (m/s²).
    """

    def __init__(self, structures: DMStructures, options: SimOptions, gravity: float):
        self.structures, self.opt, self.gravity = structures, options, gravity
        self.segment = Segment()
        self.segment_durations: dict[tuple, float] = {}

    def plan(self, t: float, structure: str, contact: Contact | None, y0: np.ndarray,
             slip_speed: float, mu_c: float) -> tuple[float, float]:
        """(longest next chunk (s), output-grid spacing (s)) at t (s).

        In flight: just past the predicted touchdown (flight_horizon). In contact: just past
        where the same segment (structure, phase, ordinal since touchdown) ended in the
        previous contact, since hopping is nearly periodic; n_grid samples where there is no
        such record. A chunk that ends short is followed by another; one that runs long
        costs the integration past the event, which is cheaper than a restart of IDAS (~40
        steps while its order builds up). It also files the duration of a contact segment
        that has just ended.

        Parameters
        ----------
        t : float
            Now (s).
        structure : str
            'free', 'slip' or 'stick'.
        contact : Contact or None
            The contact (None in flight).
        y0 : numpy.ndarray
            The outputs now.
        slip_speed : float
            ẋ_ft (m/s).
        mu_c : float
            The ground's Coulomb friction coefficient.
        """
        dae = self.structures.structures[structure]
        dt = self.opt.dt_flight if contact is None else self.opt.dt_contact
        key = None if contact is None else (structure, contact.phase)
        seg = self.segment
        if key != seg.key or contact is not seg.contact:
            if seg.key is not None:
                self.segment_durations[(*seg.key, seg.ordinal)] = t - seg.t_start
            ordinal = seg.ordinal + 1 if contact is seg.contact else 0
            self.segment = seg = Segment(key, t, ordinal, contact)
        if contact is None:
            length = self.flight_horizon(y0)
        else:
            last = self.segment_durations.get((*key, seg.ordinal))
            left = None if last is None else last - (t - seg.t_start)
            length = (dt * dae.n_grid if left is None or left <= 0.0
                      else 1.1 * left + 5.0 * dt)
            if structure == "slip":
                length = min(length, self.slip_horizon(t, seg.t_start, dt, slip_speed, mu_c))
        return min(dt * dae.max_points, length), dt

    def slip_horizon(self, t: float, slip_start: float, dt: float, slip_speed: float,
                     mu_c: float) -> float:
        """Longest chunk (s) in slip at t (s). Where Coulomb friction (coefficient mu_c)
        under the robot's weight stops the foot within one grid interval dt (s),
        |ẋ_ft| / (μ_c g) < dt (huge friction, μ_c ≳ 1e3), twice that time plus twice the
        time slipped since slip_start (s): integrating the slip's exploding dynamics past
        its end to the end of a 10 ms chunk cost ~10⁵ steps. Elsewhere (every ordinary
        ground, and a slip starting from rest) no bound."""
        speed = abs(float(slip_speed))
        stop = speed / (max(mu_c, 1e-300) * self.gravity)
        if stop >= dt or speed <= 10.0 * self.opt.stick_speed:   # (a slip from rest: none)
            return math.inf
        return max(2.0 * stop + 2.0 * (t - slip_start), SLIP_CHUNK_FLOOR_S)

    def flight_horizon(self, y: np.ndarray) -> float:
        """Chunk length (s) in flight: just past the touchdown predicted by the ballistic
        CoM with the foot at a fixed height below it, so that little is integrated beyond
        the touchdown (the leg's own motion shifts it by ~1 ms; a chunk that ends short is
        followed by a short one)."""
        h, v = max(float(y[OUT["g_td"]]), 0.0), float(y[OUT["yd_com"]])
        gravity = self.gravity
        return (v + math.sqrt(v * v + 2.0 * gravity * h)) / gravity * 1.05 + 2e-3
