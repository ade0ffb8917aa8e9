"""The Detailed Model's foot and the ground: the terrain schedule and memory, the crater
region or hole under the foot in flight, and the contact with its impact instances and
friction state (touchdown, maximum compression, recompression, stick/slip, foot-off).

DetailedModel (monopod.sim.dm) calls these at its resets and logs the events; the state
x = [q, q̇] it passes is the run's, changed here in place where a reset changes it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monopod.params import Terrain
from monopod.results import BOOKS
from monopod.sim import events as ev
from monopod.sim.contact import ContactPhase
from monopod.sim.dm_dae import RATES, Coordinate, DMStructures, StateIndex, generated
from monopod.sim.options import SimOptions
from monopod.terrain import TerrainMemory, TerrainPoint, TerrainSchedule

FAR_M = 1.0e9  # m, stands for "no crater edge on this side"


@dataclass
class Contact(ContactPhase):
    """One contact: its terrain point and impact instance (ContactPhase) and the friction
    state, 'slip' (with slip direction s = ±1) or 'stick'. The slip→stick guard
    s ẋ_ft − v_stick fires only on a fall from > 0, so a slip that starts below the
    threshold (after stick→slip) must first speed up; a reversal of the slip direction is
    caught by s ẋ_ft + v_stick."""

    friction: str = "slip"
    s: float = 1.0


class TerrainContact:
    """The ground under the foot: which terrain, its craters, and the contact if any.

    Parameters
    ----------
    terrain : Terrain, TerrainSchedule or sequence of (float, Terrain)
        Hunt–Crossley or viscoplastic ground, possibly changing in time (t_start in s).
    structures : DMStructures
        The DM's DAEs (the mass matrix and kinetic energy of the slip→stick impulse).
    options : SimOptions
        contact_radius, stick_speed, event_tol and contact_end_force are read.
    x0 : numpy.ndarray
        The initial state [q, q̇] (the foot in flight, not below the ground).
    """

    def __init__(self, terrain, structures: DMStructures, options: SimOptions,
                 x0: np.ndarray):
        self.schedule = TerrainSchedule.of(terrain)
        for _, entry in self.schedule.entries:
            if entry.model == "rigid":
                raise ValueError("terrain.model = 'rigid' is for the Simple Model; the "
                                 "Detailed Model needs 'hunt_crossley' or 'viscoplastic'")
        self.structures = structures
        self.opt = options
        self.residual_depth = ev.FastCall(generated("residual_depth"), 1)   # Eq. (22)
        self.terrain_index = 0
        self.memory = self.new_memory(0)
        self.contact: Contact | None = None
        # (x_a, x_b, y_e): the crater region under the foot in flight (m)
        self.region = self.memory.region(x0[StateIndex.X_FT])
        # the crater whose hole the foot is in while below y = 0 in flight (monopod.terrain)
        self.hole: TerrainPoint | None = None

    # -- terrain
    def new_memory(self, index: int) -> TerrainMemory:
        """A fresh terrain memory for schedule entry `index`."""
        return TerrainMemory(self.schedule.entries[index][1], self.opt.contact_radius,
                             lambda *a: float(self.residual_depth(*a)[0].item()))

    def sync_terrain(self) -> None:
        """Take up a terrain change that happened while the foot could not leave its crater."""
        if self.memory.terrain is not self.schedule.entries[self.terrain_index][1]:
            self.memory = self.new_memory(self.terrain_index)

    @property
    def terrain(self) -> Terrain:
        """The terrain the foot is on now (the current schedule entry, or the one whose crater
        the foot has not left yet)."""
        return self.memory.terrain

    def change_times(self, t: float) -> list[float]:
        """The schedule's terrain changes after t (s)."""
        return [t_change for t_change in self.schedule.change_times() if t_change > t]

    def schedule_change(self, t: float) -> str:
        """The schedule moved on at t (s): the name of the terrain that starts."""
        self.terrain_index = self.schedule.index_at(t)
        return self.schedule.entries[self.terrain_index][1].name

    def take_up_change(self, x: np.ndarray) -> None:
        """After schedule_change: a foot in flight outside a hole is over the new terrain
        at once (else at the next foot-off or touchdown)."""
        if self.contact is None and self.hole is None:
            self.memory = self.new_memory(self.terrain_index)
            self.region = self.memory.region(x[StateIndex.X_FT])

    # -- what the DAEs see
    def structure(self) -> str:
        """'free' in flight, else the contact's friction state, 'slip' or 'stick'."""
        return "free" if self.contact is None else self.contact.friction

    def mode_name(self) -> str:
        """'flight', or '<phase>_<friction>' in contact (e.g. 'compression_stick')."""
        if self.contact is None:
            return "flight"
        return f"{self.contact.phase}_{self.contact.friction}"

    def contact_coefficients(self) -> tuple[float, float, float]:
        """(λ, y_e (m), s) of Eq. (18) and (23): the contact's, or in flight λ = 1 on the
        residual depth of the region under the foot."""
        c = self.contact
        return (c.lam, c.y_e, c.s) if c is not None else (1.0, self.region[2], 1.0)

    def region_bounds(self) -> tuple[float, float]:
        """(x_a, x_b) (m): the crater region's edges, ±FAR_M for none."""
        return max(self.region[0], -FAR_M), min(self.region[1], FAR_M)

    def watched_guards(self) -> set[str]:
        """The flight guards (touchdown, apex, crater edge or hole) or the contact guards
        of the current phase and friction state (the contact end force's if it is set)."""
        c = self.contact
        if c is None:
            return {"g_td", "g_apex", "g_clear" if self.hole is not None else "g_edge"}
        on = {"g_sep", "g_tens", "g_low",
              "g_maxc" if c.phase == "compression" else "g_recomp"}
        if self.opt.contact_end_force > 0.0:
            on.add("g_fend")
        if c.friction == "slip":
            on |= {"g_stick", "g_rev"}
        else:
            on |= {"g_cone_p", "g_cone_m"}
        return on

    def on_surface_moving_down(self, x: np.ndarray) -> bool:
        """Whether the foot is on the surface under it, not moving up (a touchdown now)."""
        return x[StateIndex.Y_FT] + self.region[2] == 0.0 and x[StateIndex.Y_FT_DOT] <= 0.0

    # -- flight
    def cross_crater_edge(self, x: np.ndarray) -> None:
        """The foot passed a crater's edge in flight: take the region beyond it, or the hole
        of the crater it left while below y = 0."""
        v = x[StateIndex.X_FT_DOT]
        # the located state lies past the edge by at most |ẋ_ft| event_tol: look back
        # (and ahead) by more than that
        nudge = (2.0 * abs(float(v)) * self.opt.event_tol + 1e-12) * np.sign(v)
        left = self.memory.crater_at(float(x[StateIndex.X_FT] - nudge))
        if x[StateIndex.Y_FT] < 0.0 and left is not None:
            self.enter_hole(left)      # below y = 0: still in that crater's hole
        else:
            self.region = self.memory.region(float(x[StateIndex.X_FT] + nudge))

    def clear_hole(self, x: np.ndarray) -> None:
        """The foot rose above y = 0 out of a crater's hole."""
        self.hole = None
        self.region = self.memory.region(float(x[StateIndex.X_FT]))

    def enter_hole(self, point: TerrainPoint) -> None:
        """The foot is in flight below y = 0 in the hole of crater `point`: until it rises
        above y = 0 (g_clear) it can land only on that crater's surface, wherever it moves
        sideways (no crater edges; monopod.terrain, "Crater holes")."""
        self.hole = point
        self.region = (-math.inf, math.inf, point.y_e)

    # -- contact
    def touch_down(self, x: np.ndarray) -> Contact:
        """Start a contact on the crater under the foot (or the one whose hole it is in):
        in slip if |ẋ_ft| >= SimOptions.stick_speed, else in stick (ẋ_ft below 1e-300 m/s
        set to 0; the caller checks the friction cone)."""
        self.sync_terrain()
        point = (self.hole if self.hole is not None
                 else self.memory.point_at(float(x[StateIndex.X_FT])))
        self.hole = None
        inst = self.memory.start_instance(point)
        v = float(x[StateIndex.X_FT_DOT])
        if abs(v) >= self.opt.stick_speed:
            self.contact = Contact(point, inst, friction="slip", s=float(np.sign(v)))
        else:
            self.contact = Contact(point, inst, friction="stick")
            x[StateIndex.X_FT_DOT] = 0.0 if abs(v) < 1e-300 else x[StateIndex.X_FT_DOT]
        return self.contact

    def max_compression(self, x: np.ndarray) -> dict:
        """Maximum compression at the penetration −y_ft (m): λ_r^i by Eq. (20), y_e^i by
        Eq. (22); the contact turns to restitution. Returns the event's info."""
        return self.contact.max_compression(self.memory, float(-x[StateIndex.Y_FT]))

    def recompression(self) -> dict:
        """Instance i+1 with λ_c = λ_r^i (Table 1, step 6), in compression. Returns the
        event's info."""
        return self.contact.recompression(self.memory)

    def start_slip(self, direction: float) -> None:
        """Stick → slip with slip direction s = `direction` (±1)."""
        self.contact.friction, self.contact.s = "slip", direction

    def try_stick(self) -> None:
        """Put the contact in stick, for the caller to check the friction cone there
        (`keep_stick`)."""
        self.contact.friction = "stick"

    def keep_stick(self, y: np.ndarray, out: dict[str, int]) -> bool:
        """Whether the cone holds in stick at outputs y (indices `out`); if not, slip in the
        direction the tangential force pushes."""
        if y[out["g_cone_p"]] < 0.0 or y[out["g_cone_m"]] < 0.0:
            self.contact.friction = "slip"
            self.contact.s = -float(np.sign(y[out["F_t"]]) or 1.0)
            return False
        return True

    def stop_slip(self, x: np.ndarray, Q: np.ndarray, p: np.ndarray,
                  kinetic_before: float) -> tuple[float, float]:
        """A plastic tangential impulse zeroes ẋ_ft (x changed in place); its work goes to
        the ground_tangential book of Q.

        Parameters
        ----------
        x, Q : numpy.ndarray
            The run's state and books, changed in place.
        p : numpy.ndarray
            The DAE parameters now.
        kinetic_before : float
            The kinetic energy (J) before the impulse.

        Returns
        -------
        tuple of float
            The impulse (Ns) and its work (J).
        """
        mass = self.structures.mass_matrix(x, p)[0]
        response = np.linalg.solve(mass, np.eye(len(Coordinate))[Coordinate.X_FT])  # H⁻¹ e_3
        impulse = -x[StateIndex.X_FT_DOT] / response[Coordinate.X_FT]
        x[RATES] = x[RATES] + response * impulse
        x[StateIndex.X_FT_DOT] = 0.0
        kinetic_after = float(self.structures.kinetic_energy(x, p)[0].item())
        Q[BOOKS.index("ground_tangential")] += kinetic_after - kinetic_before
        return float(impulse), kinetic_after - kinetic_before

    def foot_off(self, x: np.ndarray) -> Contact:
        """The contact ends: the region under the foot (the crater's hole if it left below
        y = 0); the terrain takes up a change during the contact. Returns the contact."""
        c = self.contact
        self.contact = None
        self.sync_terrain()                # a change during the contact
        self.region = self.memory.region(float(x[StateIndex.X_FT]))
        if x[StateIndex.Y_FT] < 0.0:
            self.enter_hole(c.point)       # left its crater below y = 0
        return c
