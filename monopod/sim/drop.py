"""Vertical drops on compliant ground: a point mass (Fig. 4) or the two-body system of
Fig. 5 (Figs. 6, 7), as a hybrid automaton driven by monopod.sim.hybrid.

State x = [y, (y_u,) ẏ, (ẏ_u)] (m, m/s): the height of the lower (contact) mass, −y being
the penetration y_g, and of the upper body; z = their accelerations. Modes: free flight
and contact, with the impact instances of Table 1 (touchdown, maximum compression with λ_r
by (20) and y_e by (22), recompression, foot-off: a liftoff when the CoM moves up, else a
rebound), the apex of the CoM.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from monopod import functions
from monopod.params import Terrain
from monopod.results import Event
from monopod.sim import events as ev
from monopod.sim.contact import ContactPhase
from monopod.sim.hybrid import (
    Guard,
    HybridModel,
    RunLayout,
    UnmodelledPhysicsError,
    guard_names,
)
from monopod.sim.options import SimOptions
from monopod.terrain import TerrainMemory, TerrainPoint

PARAM_NAMES = ("m", "g", "k_g", "b_g", "n", "lam", "y_e", "m_u", "k", "b", "L")
# the drop's guards, in output order after F_g and ydot_com; `reset` names the Drop method
DROP_GUARDS = (
    Guard("g_td", "y + y_e falls through 0: the lower mass reaches the crater surface",
          "touchdown", "flight → contact", priority=2),
    Guard("g_apex", "the CoM's vertical speed falls through 0", "reach_apex",
          "the apex logged", crossing_only=True),
    Guard("g_sep", "−y − y_e falls through 0: the mass leaves the crater surface", "foot_off",
          "contact → flight: a liftoff or a rebound", priority=0),
    Guard("g_tens", "λ k_g − b_g ẏ falls through 0 inside the crater", "tensile_release",
          "UnmodelledPhysicsError (the ground would pull)", priority=1),
    Guard("g_maxc", "−ẏ falls through 0: maximum compression", "max_compression",
          "λ_r by (20), y_e by (22): compression → restitution", priority=3),
    Guard("g_recomp", "ẏ falls through 0 with the force on: recompression", "recompression",
          "instance i+1 (Table 1, step 6): restitution → compression", priority=4),
)
GUARDS = guard_names(DROP_GUARDS)
OUTPUTS = ("F_g", "ydot_com", *GUARDS)
OUT = {n: k for k, n in enumerate(OUTPUTS)}


@dataclass(frozen=True)
class DropIndex:
    """Positions in the drop's state x = [y, (y_u,) ẏ, (ẏ_u)] for `n_bodies` (1 or 2)
    bodies: heights (m) first, then the velocities (m/s) in the same order."""

    n_bodies: int

    #: the lower (contact) mass's height
    y = 0
    #: the upper body's height (two bodies only)
    y_upper = 1

    @property
    def ydot(self) -> int:
        """The lower mass's velocity."""
        return self.n_bodies

    @property
    def ydot_upper(self) -> int:
        """The upper body's velocity (two bodies only)."""
        return self.n_bodies + 1

    @property
    def heights(self) -> slice:
        """The heights in x."""
        return slice(0, self.n_bodies)

    @property
    def velocities(self) -> slice:
        """The velocities in x."""
        return slice(self.n_bodies, 2 * self.n_bodies)


@dataclass(frozen=True)
class UpperBody:
    """The upper body of the two-body system of Fig. 5: mass (kg) on a spring k (N/m) with
    damping b (Ns/m) of free length L (m) above the lower (contact) mass."""

    mass: float
    k: float
    b: float
    L: float

    def __post_init__(self) -> None:
        for name in ("mass", "k", "L"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"UpperBody.{name} = {v!r} must be in (0, inf)")
        if not (math.isfinite(self.b) and self.b >= 0):
            raise ValueError(f"UpperBody.b = {self.b!r} must be in [0, inf)")


@dataclass
class DropResult:
    """A vertical drop onto compliant ground (Section 3).

    t (N,) s; y (N,) height of the lower mass's contact point (m; −y is the penetration
    y_g); ydot (N,) m/s; F_g (N,) ground force; y_upper, ydot_upper (N,) the upper body
    (NaN for a single mass); ydot_com (N,) the system CoM velocity; events (touchdown,
    max_compression with i, y_cmax, y_e, λ; recompression; foot_off with liftoff True when
    the CoM moves up, else rebound; apex of the CoM; end); point: the crater's memory.
    """

    t: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    F_g: np.ndarray
    y_upper: np.ndarray
    ydot_upper: np.ndarray
    ydot_com: np.ndarray
    events: list[Event]
    point: TerrainPoint

    def event_times(self, kind: str) -> np.ndarray:
        """Times (s) of the events of this kind."""
        return np.array([e.t for e in self.events if e.kind == kind])

    def events_of(self, kind: str) -> list[Event]:
        """The events of this kind, in time order."""
        return [e for e in self.events if e.kind == kind]


def drop_structures(opt: SimOptions, two_body: bool) -> dict[str, ev.ScaledDAE]:
    """Free and contact DAEs of the drop; x = [y, (y_u,) ẏ, (ẏ_u)], z = accelerations."""
    key = ("drop", two_body, opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver)
    return ev.cached_structures(key, lambda: _build(opt, two_body))


def _build(opt: SimOptions, two_body: bool) -> dict[str, ev.ScaledDAE]:
    force_fn = functions.load("viscoplastic_force")
    nb = 2 if two_body else 1
    ix = DropIndex(nb)
    x, z, p = ca.MX.sym("x", 2 * nb), ca.MX.sym("z", nb), ca.MX.sym("p", len(PARAM_NAMES))
    P = {n: p[k] for k, n in enumerate(PARAM_NAMES)}
    y, yd = x[ix.y], x[ix.ydot]
    F_contact = force_fn(-y, -yd, P["y_e"], P["lam"],
                         ca.vertcat(P["k_g"], P["b_g"], P["n"]))          # Eq. (18)
    out = {}
    for kind, F in (("free", ca.MX(0)), ("contact", F_contact)):
        # Newton's law for each point mass; the spring-damper pushes the bodies apart
        if two_body:
            y_u, yd_u = x[ix.y_upper], x[ix.ydot_upper]
            F_s = P["k"] * (P["L"] - (y_u - y)) - P["b"] * (yd_u - yd)
            alg = ca.vertcat(P["m"] * z[0] + P["m"] * P["g"] + F_s - F,
                             P["m_u"] * z[1] + P["m_u"] * P["g"] - F_s)
            yd_com = (P["m"] * yd + P["m_u"] * yd_u) / (P["m"] + P["m_u"])
            quad = ca.vertcat(F * yd, P["b"] * (yd_u - yd) ** 2)
        else:
            alg = P["m"] * z[0] + P["m"] * P["g"] - F
            yd_com = yd
            quad = ca.vertcat(F * yd, 0)
        guards = {"g_td": y + P["y_e"], "g_apex": yd_com, "g_sep": -y - P["y_e"],
                  "g_tens": P["lam"] * P["k_g"] - P["b_g"] * yd, "g_maxc": -yd,
                  "g_recomp": yd}
        outs = {"F_g": F, "ydot_com": yd_com, **{name: guards[name] for name in GUARDS}}
        out[kind] = ev.ScaledDAE(f"drop{nb}_{kind}", x, z, p, ca.vertcat(x[ix.velocities], z),
                                 alg, quad, outs, opt.n_grid, opt.rtol, opt.atol, rates=guards,
                                 extra_options={"max_num_steps": opt.max_num_steps},
                                 solver=opt.solver)
    return out


class Drop(HybridModel):
    """One drop (see `simulate_drop` for the parameters)."""

    guards = DROP_GUARDS

    def __init__(self, mass: float, height: float, terrain: Terrain, duration: float,
                 options: SimOptions, velocity: float, max_liftoffs: int | None, g: float,
                 upper: UpperBody | None):
        self.n_bodies = 2 if upper is not None else 1
        self.index = DropIndex(self.n_bodies)
        self.upper = upper or UpperBody(1.0, 1.0, 0.0, 1.0)    # unused for a single mass
        x0 = (np.array([height, height + self.upper.L, velocity, velocity])
              if upper is not None else np.array([float(height), float(velocity)]))
        self.S = drop_structures(options, upper is not None)
        super().__init__(options, duration,
                         RunLayout(x0, 2, self.n_bodies, self.S["free"].n_signals,
                                   min(options.dt_flight, options.dt_contact)))
        self.mass, self.terrain, self.gravity = mass, terrain, g
        self.max_liftoffs = max_liftoffs
        residual_depth = functions.load("residual_depth")
        self.memory = TerrainMemory(terrain, options.contact_radius,
                                    lambda *a: float(residual_depth(*a)))
        self.point = self.memory.point_at(0.0)
        self.contact: ContactPhase | None = None
        self.liftoffs = 0

    def dae(self) -> ev.ScaledDAE:
        """The contact DAE (ground force by Eq. (18)) or the free-flight DAE."""
        return self.S["free" if self.contact is None else "contact"]

    def params(self, t: float) -> np.ndarray:
        """The DAE parameters: masses (kg), g (m/s²), ground, λ and y_e (m) of the current
        contact (or of the crater before touchdown) and the upper body's spring-damper."""
        lam, y_e = 1.0, self.point.y_e
        if self.contact is not None:
            lam, y_e = self.contact.lam, self.contact.y_e
        terrain, up = self.terrain, self.upper
        return np.array([self.mass, self.gravity, terrain.k_g, terrain.b_g, terrain.n, lam,
                         y_e, up.mass, up.k, up.b, up.L])

    def active_guards(self) -> np.ndarray:
        """Touchdown and apex in flight; foot-off, tensile release and the phase's impact
        instance (maximum compression or recompression) in contact."""
        if self.contact is not None:
            phase_guard = "g_maxc" if self.contact.phase == "compression" else "g_recomp"
            on = {"g_sep", "g_tens", phase_guard}
        else:
            on = {"g_td", "g_apex"}
        return np.array([name in on for name in GUARDS])

    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        """Fixed chunks of n_grid samples: dt_contact (s) in contact, dt_flight (s) in flight."""
        dt = self.opt.dt_contact if self.contact is not None else self.opt.dt_flight
        return dt * self.dae().n_grid, dt

    def mode_name(self) -> str:
        """'flight' or 'contact'."""
        return "flight" if self.contact is None else "contact"

    def mode_code(self) -> int:
        """0 in flight, 1 in contact."""
        return 0 if self.contact is None else 1

    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(heights (m), velocities (m/s)) of the lower mass (and the upper body)."""
        return self.x[self.index.heights].copy(), self.x[self.index.velocities].copy()

    def in_stance(self) -> bool:
        """Whether the lower mass is in contact with the ground."""
        return self.contact is not None

    def finished(self) -> bool:
        """Whether max_liftoffs liftoffs happened."""
        return self.max_liftoffs is not None and self.liftoffs >= self.max_liftoffs

    def touchdown(self, y: np.ndarray) -> None:
        """g_td: a contact starts on the crater's next impact instance (Table 1)."""
        self.contact = ContactPhase(self.point, self.memory.start_instance(self.point))
        self.run.begin_stance()
        self.add_event("touchdown", i=self.contact.inst.i, y_e=self.contact.inst.y_e_prev,
                       v=float(self.x[self.index.ydot]))

    def reach_apex(self, y: np.ndarray) -> None:
        """g_apex: log the CoM's apex (the lower mass's height, m)."""
        self.add_event("apex", height=float(self.x[self.index.y]))

    def max_compression(self, y: np.ndarray) -> None:
        """g_maxc: λ_r by (20), y_e by (22); the contact turns to restitution."""
        info = self.contact.max_compression(self.memory, float(-self.x[self.index.y]))  # (20), (22)
        self.add_event("max_compression", **info, F_g=float(y[OUT["F_g"]]))

    def recompression(self, y: np.ndarray) -> None:
        """g_recomp: instance i+1 (Table 1, step 6), in compression."""
        info = self.contact.recompression(self.memory)
        self.add_event("recompression", **info, F_g=float(y[OUT["F_g"]]))

    def foot_off(self, y: np.ndarray) -> None:
        """g_sep: the contact ends: a liftoff if the CoM moves up, else a rebound."""
        inst = self.contact.inst
        self.contact = None
        com_up = float(y[OUT["ydot_com"]]) > 0.0
        self.liftoffs += com_up
        self.add_event("foot_off", i=inst.i, y_e=self.point.y_e, v=float(self.x[self.index.ydot]),
                       liftoff=com_up)
        self.add_event("liftoff" if com_up else "rebound")

    def tensile_release(self, y: np.ndarray) -> None:
        """g_tens: the ground would pull the mass; raises UnmodelledPhysicsError."""
        raise UnmodelledPhysicsError("tensile release (λ k_g + b_g ẏ_g reached 0 inside "
                                     "the crater): not modelled")

    def result(self, status: str) -> DropResult:
        """The DropResult: heights (m), velocities (m/s), ground force (N), the events and the
        crater."""
        t, X, _, Y, _, _ = self.run.recorder.arrays()
        ix = self.index
        nan = np.full(len(t), np.nan)
        two = self.n_bodies == 2
        return DropResult(t, X[:, ix.y], X[:, ix.ydot], Y[:, OUT["F_g"]],
                          X[:, ix.y_upper] if two else nan, X[:, ix.ydot_upper] if two else nan,
                          Y[:, OUT["ydot_com"]], self.run.events, self.point)
