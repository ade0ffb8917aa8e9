"""The Detailed Model as a hybrid automaton (Sections 3 and 5, Table 1): its modes, guards
and resets. The loop that drives it is monopod.sim.hybrid.

Modes and their events (all located to SimOptions.event_tol):
    flight            touchdown (y_ft reaches the crater surface −y_e of the point under
                      the foot), apex (body ẏ = 0), crossing a crater's edge, the foot
                      rising above y = 0 out of a crater's hole (monopod.terrain);
    compression_*     maximum compression (ẏ_g = 0: λ_r by (20), y_e by (22)), end of
                      contact;
    restitution_*     recompression (ẏ_g back to 0 with the force on: instance i+1 with
                      λ_c = λ_r^i, Table 1 step 6), end of contact (the foot leaves the
                      crater surface: F_g = 0);
    *_slip            slip→stick when |ẋ_ft| falls below SimOptions.stick_speed (a plastic
                      tangential impulse then zeroes ẋ_ft; its energy goes to the
                      ground_tangential book);
    *_stick           stick→slip when |F_t| reaches μ_s F_g.
    All modes: controller time events (end of slip compensation, open-loop torque steps),
    terrain changes, the fall, the end.
At every foot-off the controller's `on_foot_off` is called. A foot-off with the system CoM
moving up is a liftoff (the stance ends, Section 3); with the CoM moving down it is a
rebound inside the stance, and the foot lands back in its own crater (terrain memory).
Torque: the PD law (5) towards γ_td after an accepted foot-off; after touchdown the
program's slip_torque for slip_duration, then stance_torque; saturated at robot.tau_max.
A foot-off the controller rejects keeps the stance program (constant torque) in the short
flight that follows. A controller whose `commanded_torque(t)` is not None (an open-loop
replay) sets the torque in every mode instead, and each of its steps is a time event.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import Controller
from monopod.params import DetailedModelParams, Terrain
from monopod.results import BOOKS, MODE_CODE, Event, SimResult
from monopod.sim import events as ev
from monopod.sim.books import GaitBook, Mark
from monopod.sim.contact import ContactPhase
from monopod.sim.dm_dae import (
    DM_GUARDS,
    FLIGHT_GUARD_PARAMS,
    GUARDS,
    OUT,
    dm_structures,
    generated,
)
from monopod.sim.hybrid import HybridModel, RunLayout, UnmodelledPhysicsError
from monopod.sim.options import DMState, SimOptions, check_program, targets_schedule
from monopod.terrain import TerrainMemory, TerrainPoint, TerrainSchedule

FAR_M = 1.0e9  # m, stands for "no crater edge on this side"
SLIP_CHUNK_FLOOR_S = 1e-7  # s, the shortest chunk in slip (DetailedModel.slip_horizon)


@dataclass
class Contact(ContactPhase):
    """One contact: its terrain point and impact instance (ContactPhase) and the friction
    state, 'slip' (with slip direction s = ±1) or 'stick'. The slip→stick guard
    s ẋ_ft − v_stick fires only on a fall from > 0, so a slip that starts below the
    threshold (after stick→slip) must first speed up; a reversal of the slip direction is
    caught by s ẋ_ft + v_stick."""

    friction: str = "slip"
    s: float = 1.0


@dataclass
class Segment:
    """A stretch of one structure and phase within a contact (or the whole flight), for
    sizing the chunks: its key (structure, phase), start time (s), ordinal since the
    touchdown and the contact it belongs to."""

    key: tuple | None = None
    t_start: float = 0.0
    ordinal: int = 0
    contact: Contact | None = None


@dataclass
class PendingLiftoff:
    """A foot-off with the CoM moving up, not yet known to end the stance: the index of its
    foot_off event, its Mark and the gait's slip duration (s)."""

    event_index: int
    mark: Mark
    slip_duration: float


class DetailedModel(HybridModel):
    """One simulation of the Detailed Model (Eq. (26)) on compliant terrain.

    Parameters
    ----------
    robot : DetailedModelParams
        Table 4's robot or another.
    terrain : Terrain, TerrainSchedule or sequence of (float, Terrain)
        Hunt–Crossley or viscoplastic ground, possibly changing in time (t_start in s).
    controller : Controller
        Sees sensor data only.
    initial : DMState
        The initial state.
    duration : float
        Simulated time (s).
    targets : Targets, callable or sequence of (float, Targets)
        Set points (see options.targets_schedule).
    options : SimOptions
        Numerical settings.
    """

    # the foot leaving the ground settles a tie with anything else at that instant (at zero
    # force the friction cone's guards μ_s F_g ∓ F_t reach zero too): dm_dae.DM_GUARDS
    guards = DM_GUARDS

    def __init__(self, robot: DetailedModelParams, terrain, controller: Controller,
                 initial: DMState, duration: float, targets, options: SimOptions):
        x0 = np.array([*initial.q, *initial.qdot], float)
        self.robot, self.controller = robot, controller
        self.schedule = TerrainSchedule.of(terrain)
        for _, entry in self.schedule.entries:
            if entry.model == "rigid":
                raise ValueError("terrain.model = 'rigid' is for the Simple Model; the "
                                 "Detailed Model needs 'hunt_crossley' or 'viscoplastic'")
        self.targets = targets_schedule(targets)
        self.S = dm_structures(options)
        super().__init__(options, duration,
                         RunLayout(x0, len(BOOKS), 4, self.S.structures["free"].n_signals,
                                   min(options.dt_flight, options.dt_contact)))
        self.residual_depth = ev.FastCall(generated("residual_depth"), 1)   # Eq. (22)
        self.terrain_index = 0
        self.memory = self.new_memory(0)
        self.contact: Contact | None = None
        self.program = controller.initial_program(self.targets(0.0))
        check_program(self.program, controller, self.robot.tau_max)
        self.pd_active = True               # flight PD (after an accepted foot-off / at start)
        self.ctrl_td: float | None = None   # first touchdown after the accepted foot-off
        self.region = self.memory.region(x0[2])
        if x0[3] + self.region[2] < 0.0:
            raise ValueError(f"initial y_ft = {x0[3]} m is below the ground surface "
                             f"(valid range: y_ft >= 0 in flight)")
        # the crater whose hole the foot is in while below y = 0 in flight (monopod.terrain)
        self.hole: TerrainPoint | None = None
        self.books: GaitBook | None = None
        self.first_stick: float | None = None       # since the controller's touchdown
        self.first_stick_gait: float | None = None  # since the gait's touchdown
        # chunk lengths: the current segment and the durations (s) of the last contact's
        # segments by (key, ordinal)
        self.segment = Segment()
        self.segment_durations: dict[tuple, float] = {}
        fraction = options.fall_height_fraction
        self.y_fall = -FAR_M if fraction is None else fraction * robot.L
        self.fell = False
        self.pending_liftoff: PendingLiftoff | None = None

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

    # -- the protocol
    def structure(self) -> str:
        """'free', 'slip' or 'stick'."""
        return "free" if self.contact is None else self.contact.friction

    def dae(self) -> ev.ScaledDAE:
        """The DAE of the current structure: 'free' in flight, 'slip' or 'stick' in contact."""
        return self.S.structures[self.structure()]

    def mode_name(self) -> str:
        """'flight', or '<phase>_<friction>' in contact (e.g. 'compression_stick')."""
        if self.contact is None:
            return "flight"
        return f"{self.contact.phase}_{self.contact.friction}"

    def mode_code(self) -> int:
        """Code of mode_name() in results.MODE_CODE."""
        return MODE_CODE[self.mode_name()]

    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot): the generalized coordinates (m, rad) and their rates (m/s, rad/s)."""
        return self.x[:4].copy(), self.x[4:8].copy()

    def in_stance(self) -> bool:
        """Whether the robot is in contact or in a stance not yet closed by a liftoff."""
        return (self.books is not None and self.books.in_stance) or self.contact is not None

    def torque_args(self, t: float) -> tuple[float, float, float, float]:
        """(tau_c (Nm), kp (Nm/rad), kd (Nms/rad), gamma_td (rad)) of the torque law at t (s)."""
        commanded = self.controller.commanded_torque(t)
        if commanded is not None:
            return commanded, 0.0, 0.0, 0.0
        p = self.program
        if self.pd_active:
            return 0.0, p.kp, p.kd, p.gamma_td
        if self.ctrl_td is not None and t < self.ctrl_td + p.slip_duration:
            return p.slip_torque, 0.0, 0.0, 0.0
        return p.stance_torque, 0.0, 0.0, 0.0

    def params(self, t: float) -> np.ndarray:
        """The DAE parameters at t (s): robot, torque law, ground, contact memory, crater region."""
        r, terrain, c = self.robot, self.terrain, self.contact
        tau_c, kp, kd, gamma_td = self.torque_args(t)
        lam, y_e, s = (c.lam, c.y_e, c.s) if c is not None else (1.0, self.region[2], 1.0)
        return np.array([*r.vector(), tau_c, kp, kd, gamma_td, r.tau_max,
                         terrain.k_g, terrain.b_g, terrain.n, lam, y_e,
                         s, terrain.mu_c, terrain.mu_s, self.opt.stick_speed,
                         max(self.region[0], -FAR_M), min(self.region[1], FAR_M),
                         self.y_fall, self.opt.contact_end_force])

    def active_guards(self) -> np.ndarray:
        """The flight guards (touchdown, apex, crater edge or hole) or the contact guards
        of the current phase and friction state, and the fall guard in every mode."""
        c = self.contact
        if c is None:
            on = {"g_td", "g_apex", "g_clear" if self.hole is not None else "g_edge"}
        else:
            on = {"g_sep", "g_tens", "g_low",
                  "g_maxc" if c.phase == "compression" else "g_recomp"}
            if self.opt.contact_end_force > 0.0:
                on.add("g_fend")
            if c.friction == "slip":
                on |= {"g_stick", "g_rev"}
            else:
                on |= {"g_cone_p", "g_cone_m"}
        on.add("g_fall")
        return np.array([name in on for name in GUARDS])

    def continues_after(self, changed: np.ndarray) -> bool:
        """True in flight when only flight-guard parameters changed (a crater edge)."""
        return self.contact is None and set(changed) <= FLIGHT_GUARD_PARAMS

    def time_events(self) -> list[tuple[float, str]]:
        """Terrain changes, the controller's torque knots and the switch from the slip torque
        to the stance torque after the touchdown."""
        out = [(t, "terrain_change") for t in self.schedule.change_times() if t > self.t]
        step = self.controller.next_command_change(self.t)
        if step is not None:
            out.append((step, "torque_knot"))
        if not self.pd_active and self.ctrl_td is not None and self.program.slip_duration > 0:
            t_switch = self.ctrl_td + self.program.slip_duration
            if t_switch > self.t:
                out.append((t_switch, "program_switch"))
        return out

    def on_time_event(self, kind: str) -> None:
        """Take up a terrain change (at once in flight outside a hole) or log a program switch."""
        if kind == "terrain_change":
            self.terrain_index = self.schedule.index_at(self.t)
            self.add_event("terrain_change",
                           terrain=self.schedule.entries[self.terrain_index][1].name)
            if self.contact is None and self.hole is None:
                self.memory = self.new_memory(self.terrain_index)
                self.region = self.memory.region(self.x[2])
        elif kind == "program_switch":
            self.add_event("program_switch", torque=self.program.stance_torque)

    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        """Chunks sized to the phase. In flight: just past the predicted touchdown
        (flight_horizon). In contact: just past where the same segment (structure, phase,
        ordinal since touchdown) ended in the previous contact, since hopping is nearly
        periodic; n_grid samples where there is no such record. A chunk that ends short is
        followed by another; one that runs long costs the integration past the event, which
        is cheaper than a restart of IDAS (~40 steps while its order builds up). It also
        files the duration of a contact segment that has just ended."""
        kind = self.structure()
        dae = self.S.structures[kind]
        dt = self.opt.dt_flight if self.contact is None else self.opt.dt_contact
        key = None if self.contact is None else (kind, self.contact.phase)
        seg = self.segment
        if key != seg.key or self.contact is not seg.contact:
            if seg.key is not None:
                self.segment_durations[(*seg.key, seg.ordinal)] = self.t - seg.t_start
            ordinal = seg.ordinal + 1 if self.contact is seg.contact else 0
            self.segment = seg = Segment(key, self.t, ordinal, self.contact)
        if self.contact is None:
            length = self.flight_horizon(y0)
        else:
            last = self.segment_durations.get((*key, seg.ordinal))
            left = None if last is None else last - (self.t - seg.t_start)
            length = (dt * dae.n_grid if left is None or left <= 0.0
                      else 1.1 * left + 5.0 * dt)
            if kind == "slip":
                length = min(length, self.slip_horizon(seg.t_start, dt))
        return min(dt * dae.max_points, length), dt

    def slip_horizon(self, slip_start: float, dt: float) -> float:
        """Longest chunk (s) in slip. Where Coulomb friction under the robot's weight stops
        the foot within one grid interval dt (s), |ẋ_ft| / (μ_c g) < dt (huge friction,
        μ_c ≳ 1e3), twice that time plus twice the time slipped so far: integrating the
        slip's exploding dynamics past its end to the end of a 10 ms chunk cost ~10⁵ steps.
        Elsewhere (every ordinary ground, and a slip starting from rest) no bound."""
        speed = abs(float(self.x[6]))
        stop = speed / (max(self.terrain.mu_c, 1e-300) * self.robot.g)
        if stop >= dt or speed <= 10.0 * self.opt.stick_speed:   # (a slip from rest: none)
            return math.inf
        return max(2.0 * stop + 2.0 * (self.t - slip_start), SLIP_CHUNK_FLOOR_S)

    def flight_horizon(self, y: np.ndarray) -> float:
        """Chunk length (s) in flight: just past the touchdown predicted by the ballistic
        CoM with the foot at a fixed height below it, so that little is integrated beyond
        the touchdown (the leg's own motion shifts it by ~1 ms; a chunk that ends short is
        followed by a short one)."""
        h, v = max(float(y[OUT["g_td"]]), 0.0), float(y[OUT["yd_com"]])
        gravity = self.robot.g
        return (v + math.sqrt(v * v + 2.0 * gravity * h)) / gravity * 1.05 + 2e-3

    def track(self, X: np.ndarray, Y: np.ndarray) -> None:
        """The lowest body height (m) since the controller's touchdown, Eq. (29)."""
        if self.ctrl_td is not None and Y.shape[1]:
            self.books.y_body_min = min(self.books.y_body_min, float(np.min(Y[OUT["y_b"]])))

    def finished(self) -> bool:
        """Whether the robot fell or SimOptions.max_gaits gaits are complete."""
        gaits = len(self.books.gaits) + (self.pending_liftoff is not None)
        return self.fell or (self.opt.max_gaits is not None and gaits >= self.opt.max_gaits)

    def status(self) -> str:
        """'complete', or 'fell at t = ... s'."""
        return f"fell at t = {self.t:.6f} s" if self.fell else "complete"

    # -- marks
    def energy(self, y: np.ndarray) -> float:
        """Mechanical energy (J) from outputs y."""
        return float(y[OUT["KE"]] + y[OUT["PE"]])

    def mark(self) -> tuple[Mark, np.ndarray]:
        """(Mark, outputs y) now."""
        _, _, y = self.outputs_now()
        return Mark(self.t, self.x[:4].copy(), self.x[4:8].copy(), self.Q.copy(),
                    self.energy(y)), y

    def on_start(self, y: np.ndarray) -> None:
        """Open the gait books at the initial state (outputs y) and touch down at once when
        it starts on the surface moving down."""
        self.books = GaitBook(Mark(0.0, self.x[:4].copy(), self.x[4:8].copy(), self.Q.copy(),
                                   self.energy(y)))
        if self.x[3] + self.region[2] == 0.0 and self.x[7] <= 0.0:
            self.touchdown()   # starting on the surface and moving down

    # -- resets
    def reach_apex(self, y: np.ndarray) -> None:
        """g_apex: confirm a pending liftoff, log the body's apex (height m, speed m/s)."""
        self.resolve_liftoff(confirmed=True)
        height, speed = float(y[OUT["y_b"]]), float(y[OUT["xd_b"]])
        self.add_event("apex", height=height, speed=speed)
        self.books.on_apex(self.t, height, speed)

    def cross_crater_edge(self, y: np.ndarray) -> None:
        """g_edge: the foot passed a crater's edge in flight; the region beyond it (or the
        hole of the crater left, below y = 0) is the one it can land on (y unused)."""
        # the located state lies past the edge by at most |ẋ_ft| event_tol: look back
        # (and ahead) by more than that
        nudge = (2.0 * abs(float(self.x[6])) * self.opt.event_tol + 1e-12) * np.sign(self.x[6])
        left = self.memory.crater_at(float(self.x[2] - nudge))
        if self.x[3] < 0.0 and left is not None:
            self.enter_hole(left)      # below y = 0: still in that crater's hole
        else:
            self.region = self.memory.region(float(self.x[2] + nudge))
        self.add_event("crater_edge", y_e=self.region[2], in_hole=self.hole is not None)

    def clear_hole(self, y: np.ndarray) -> None:
        """g_clear: the foot rose above y = 0 out of a crater's hole (y unused)."""
        self.hole = None
        self.region = self.memory.region(float(self.x[2]))
        self.add_event("hole_cleared", y_e=self.region[2])

    def max_compression(self, y: np.ndarray) -> None:
        """g_maxc: λ_r^i by Eq. (20), y_e^i by Eq. (22); the contact turns to restitution."""
        info = self.contact.max_compression(self.memory, float(-self.x[3]))   # (20), (22)
        self.add_event("max_compression", **info, F_g=float(y[OUT["F_g"]]))

    def recompression(self, y: np.ndarray) -> None:
        """g_recomp: instance i+1 with λ_c = λ_r^i (Table 1, step 6), in compression."""
        info = self.contact.recompression(self.memory)
        self.books.recompressions += 1
        self.add_event("recompression", **info, F_g=float(y[OUT["F_g"]]))

    def slip_forward(self, y: np.ndarray) -> None:
        """g_cone_m: F_t reached −μ_s F_g; stick → slip in +x (s = +1)."""
        self.start_slip(1.0, y)

    def slip_backward(self, y: np.ndarray) -> None:
        """g_cone_p: F_t reached μ_s F_g; stick → slip in −x (s = −1)."""
        self.start_slip(-1.0, y)

    def start_slip(self, direction: float, y: np.ndarray) -> None:
        """Stick → slip with slip direction s = `direction` (±1)."""
        self.contact.friction, self.contact.s = "slip", direction
        self.add_event("stick_to_slip", F_t=float(y[OUT["F_t"]]), F_g=float(y[OUT["F_g"]]))

    def tensile_release(self, y: np.ndarray) -> None:
        """g_tens: the ground would pull the foot; raises UnmodelledPhysicsError."""
        raise UnmodelledPhysicsError(
            "tensile release: λ k_g + b_g ẏ_g reached 0 with the foot below the crater "
            "surface (ẏ_g < −λ k_g / b_g); not modelled")

    def lowest_body(self, y: np.ndarray) -> None:
        """g_low: log the body's lowest point (m)."""
        self.add_event("lowest_body", y_body=float(y[OUT["y_b"]]))

    def fall(self, y: np.ndarray) -> None:
        """g_fall: the body dropped below y_fall (m); the run stops."""
        self.add_event("fall", y_body=float(y[OUT["y_b"]]))
        self.fell = True

    def touchdown(self, y: np.ndarray | None = None) -> None:
        """g_td: touch down on the crater under the foot (or the one whose hole it is in;
        y unused).

        The contact starts in slip if |ẋ_ft| >= SimOptions.stick_speed, else in stick (if the
        friction cone holds). The first touchdown after an accepted foot-off is the
        controller's touchdown: the flight PD stops and the stance torque program starts."""
        self.resolve_liftoff(confirmed=False)
        self.sync_terrain()
        point = self.hole if self.hole is not None else self.memory.point_at(float(self.x[2]))
        self.hole = None
        inst = self.memory.start_instance(point)
        v = float(self.x[6])
        if abs(v) >= self.opt.stick_speed:
            self.contact = Contact(point, inst, friction="slip", s=float(np.sign(v)))
        else:
            self.contact = Contact(point, inst, friction="stick")
            self.x[6] = 0.0 if abs(v) < 1e-300 else self.x[6]
        if self.ctrl_td is None:
            self.ctrl_td = self.t
            self.books.touchdown, y = self.mark()
            self.books.y_body_min = float(y[OUT["y_b"]])
            self.first_stick = None
            self.pd_active = False
        if not self.books.in_stance:
            self.books.begin_stance(self.t, self.Q)
            self.run.begin_stance()
            self.first_stick_gait = None
        self.add_event("touchdown", i=inst.i, x=float(self.x[2]), y_e=inst.y_e_prev,
                       v_ft=float(self.x[6]))
        if self.contact.friction == "stick":
            self.enter_stick_checked()

    def enter_stick_checked(self) -> None:
        """Stick if the cone holds at this instant; else slip in the pushed direction."""
        c = self.contact
        c.friction = "stick"
        _, _, y = self.outputs_now()
        if y[OUT["g_cone_p"]] < 0.0 or y[OUT["g_cone_m"]] < 0.0:
            c.friction, c.s = "slip", -float(np.sign(y[OUT["F_t"]]) or 1.0)
        else:
            if self.first_stick is None:
                self.first_stick = self.t
            if self.first_stick_gait is None:
                self.first_stick_gait = self.t

    def slip_to_stick(self, y: np.ndarray) -> None:
        """g_stick, g_rev: slip → stick: a plastic tangential impulse zeroes ẋ_ft (its work
        goes to the ground_tangential book)."""
        p = self.params(self.t)
        response = np.linalg.solve(self.S.mass_matrix(self.x, p)[0], np.eye(4)[2])  # H⁻¹ e_3
        impulse = -self.x[6] / response[2]
        kinetic_before = float(y[OUT["KE"]])
        self.x[4:] = self.x[4:] + response * impulse
        self.x[6] = 0.0
        kinetic_after = float(self.S.kinetic_energy(self.x, p)[0].item())
        self.Q[BOOKS.index("ground_tangential")] += kinetic_after - kinetic_before
        self.add_event("slip_to_stick", impulse=float(impulse),
                       energy=kinetic_after - kinetic_before)
        self.enter_stick_checked()

    def enter_hole(self, point: TerrainPoint) -> None:
        """The foot is in flight below y = 0 in the hole of crater `point`: until it rises
        above y = 0 (g_clear) it can land only on that crater's surface, wherever it moves
        sideways (no crater edges; monopod.terrain, "Crater holes")."""
        self.hole = point
        self.region = (-math.inf, math.inf, point.y_e)

    def foot_off(self, y: np.ndarray) -> None:
        """The ground force reached zero: a liftoff if the CoM moves up, else a rebound."""
        c = self.contact
        self.contact = None
        self.sync_terrain()                # a change during the contact
        self.region = self.memory.region(float(self.x[2]))
        if self.x[3] < 0.0:
            self.enter_hole(c.point)       # left its crater below y = 0
        liftoff = float(y[OUT["yd_com"]]) > 0.0
        self.add_event("foot_off", i=c.inst.i, y_e=c.point.y_e, liftoff=liftoff)
        now, y_now = self.mark()
        first_stick = self.first_stick if self.first_stick is not None else self.t
        measurement = self.books.measurement(
            now, np.array([y_now[OUT["x_b"]], y_now[OUT["y_b"]]]),
            np.array([y_now[OUT["xd_b"]], y_now[OUT["yd_b"]]]), first_stick - self.ctrl_td)
        program = self.controller.on_foot_off(measurement, self.targets(self.t))
        if program is not None:
            check_program(program, self.controller, self.robot.tau_max)
            self.program = program
            self.pd_active = True
            self.ctrl_td = None
            self.books.last_liftoff = now
        if liftoff:
            # the stance ends if the robot as a whole leaves the ground (Section 3): decided
            # at the flight's apex; a touchdown before it makes this a rebound (a bounce of
            # the foot off stiff ground while the leg spring is still compressed)
            first = self.first_stick_gait
            self.pending_liftoff = PendingLiftoff(
                len(self.run.events) - 1, now, (first if first is not None else self.t)
                - self.books.gait.t_td)
        else:
            self.books.rebounds += 1
            self.add_event("rebound")

    def resolve_liftoff(self, confirmed: bool) -> None:
        """Settle a pending foot-off with the CoM moving up: the end of the stance (a
        'liftoff' event at its time, the gait closed) once the flight reached its apex or
        the run ended, else a rebound inside the stance."""
        pending, self.pending_liftoff = self.pending_liftoff, None
        if pending is None:
            return
        events = self.run.events
        foot_off = events[pending.event_index]
        kind = "liftoff" if confirmed else "rebound"
        foot_off.info["liftoff"] = confirmed
        events.insert(pending.event_index + 1,
                      Event(foot_off.t, kind, foot_off.q.copy(), foot_off.qdot.copy(), {}))
        if confirmed:
            self.books.finish_gait(pending.mark, pending.slip_duration)
        else:
            self.books.rebounds += 1

    def result(self, status: str) -> SimResult:
        """The SimResult: the recording, the events, the closed gaits and the run's statistics."""
        self.resolve_liftoff(confirmed=True)     # the run ended in that flight
        t, X, Z, Y, Q, mode = self.run.recorder.arrays()
        gaits = self.books.gaits if self.books is not None else []
        return SimResult(
            model="DM", t=t, q=X[:, :4], qdot=X[:, 4:], qddot=Z,
            body_pos=Y[:, [OUT["x_b"], OUT["y_b"]]], body_vel=Y[:, [OUT["xd_b"], OUT["yd_b"]]],
            tau=Y[:, OUT["tau"]], F_g=Y[:, OUT["F_g"]], F_t=Y[:, OUT["F_t"]],
            mode=mode.astype(int), energy=Q,
            mechanical_energy=Y[:, OUT["KE"]] + Y[:, OUT["PE"]], events=self.run.events,
            gaits=gaits, status=status,
            stats={**self.run.stats(),
                   "terrain_points": [vars(pt) for pt in self.memory.points]})

