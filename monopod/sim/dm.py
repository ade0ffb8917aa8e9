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
Torque (dm_torque): the PD law (5) towards γ_td after an accepted foot-off; after
touchdown the program's slip_torque for slip_duration, then stance_torque; saturated at
robot.tau_max. A program that varies in time follows its leg-angle reference and adds its
feed-forward torques, piece by piece, each breakpoint a time event ('program_knot'). A
foot-off the controller rejects keeps the stance program in the short flight that
follows. A controller whose `commanded_torque(t)` is not None (an open-loop replay) sets
the torque in every mode instead, and each of its steps is a time event.

The model coordinates collaborators by concern: the ground under the foot and the contact
(dm_contact.TerrainContact), the torque schedule (dm_torque.TorqueSchedule) and the chunk
lengths (dm_chunks.ChunkPlanner); it keeps the gait books and the controller's calls.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import Controller
from monopod.params import DetailedModelParams
from monopod.results import BOOKS, MODE_CODE, Event, SimResult
from monopod.sim import events as ev
from monopod.sim.books import GaitBook, Mark
from monopod.sim.dm_chunks import ChunkPlanner
from monopod.sim.dm_contact import FAR_M, TerrainContact
from monopod.sim.dm_dae import (
    DM_GUARDS,
    FLIGHT_GUARD_PARAMS,
    GUARDS,
    OUT,
    POSITIONS,
    RATES,
    StateIndex,
    dm_structures,
)
from monopod.sim.dm_torque import TorqueSchedule
from monopod.sim.hybrid import HybridModel, RunLayout, UnmodelledPhysicsError
from monopod.sim.options import DMState, SimOptions, targets_schedule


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
        self.S = dm_structures(options)
        self.ground = TerrainContact(terrain, self.S, options, x0)
        self.targets = targets_schedule(targets)
        super().__init__(options, duration,
                         RunLayout(x0, len(BOOKS), 4, self.S.structures["free"].n_signals,
                                   min(options.dt_flight, options.dt_contact)))
        self.torque = TorqueSchedule(controller, controller.initial_program(self.targets(0.0)),
                                     robot.tau_max)
        if x0[StateIndex.Y_FT] + self.ground.region[2] < 0.0:
            raise ValueError(f"initial y_ft = {x0[StateIndex.Y_FT]} m is below the ground "
                             "surface (valid range: y_ft >= 0 in flight)")
        self.chunks = ChunkPlanner(self.S, options, robot.g)
        self.books: GaitBook | None = None
        self.sensor = options.sensor_noise.model() if options.sensor_noise else None
        self.first_stick: float | None = None       # since the controller's touchdown
        self.first_stick_gait: float | None = None  # since the gait's touchdown
        fraction = options.fall_height_fraction
        self.y_fall = -FAR_M if fraction is None else fraction * robot.L
        self.fell = False
        self.pending_liftoff: PendingLiftoff | None = None

    # -- the protocol
    def dae(self) -> ev.ScaledDAE:
        """The DAE of the current structure: 'free' in flight, 'slip' or 'stick' in contact."""
        return self.S.structures[self.ground.structure()]

    def mode_name(self) -> str:
        """'flight', or '<phase>_<friction>' in contact (e.g. 'compression_stick')."""
        return self.ground.mode_name()

    def mode_code(self) -> int:
        """Code of mode_name() in results.MODE_CODE."""
        return MODE_CODE[self.mode_name()]

    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot): the generalized coordinates (m, rad) and their rates (m/s, rad/s)."""
        return self.x[POSITIONS].copy(), self.x[RATES].copy()

    def in_stance(self) -> bool:
        """Whether the robot is in contact or in a stance not yet closed by a liftoff."""
        return ((self.books is not None and self.books.in_stance)
                or self.ground.contact is not None)

    def params(self, t: float) -> np.ndarray:
        """The DAE parameters at t (s): robot, torque law, ground, contact memory, crater region."""
        r, ground = self.robot, self.ground
        terrain = ground.terrain
        lam, y_e, s = ground.contact_coefficients()
        x_a, x_b = ground.region_bounds()
        return np.array([*r.vector(), *self.torque.torque_args(t), r.tau_max,
                         terrain.k_g, terrain.b_g, terrain.n, lam, y_e,
                         s, terrain.mu_c, terrain.mu_s, self.opt.stick_speed,
                         x_a, x_b, self.y_fall, self.opt.contact_end_force])

    def active_guards(self) -> np.ndarray:
        """The guards of the flight or of the contact's phase and friction state
        (TerrainContact.watched_guards), and the fall guard in every mode."""
        on = self.ground.watched_guards() | {"g_fall"}
        return np.array([name in on for name in GUARDS])

    def continues_after(self, changed: np.ndarray) -> bool:
        """True in flight when only flight-guard parameters changed (a crater edge)."""
        return self.ground.contact is None and set(changed) <= FLIGHT_GUARD_PARAMS

    def time_events(self) -> list[tuple[float, str]]:
        """Terrain changes, the controller's torque knots, the switch from the slip torque
        to the stance torque after the touchdown and the breakpoints of the program's
        profiles."""
        changes = [(t, "terrain_change") for t in self.ground.change_times(self.t)]
        return changes + self.torque.time_events(self.t)

    def on_time_event(self, kind: str) -> None:
        """Take up a terrain change (at once in flight outside a hole), or log a program
        switch or the profiles whose next piece starts (params() reads the new pieces)."""
        if kind == "terrain_change":
            name = self.ground.schedule_change(self.t)
            self.add_event("terrain_change", terrain=name)
            self.ground.take_up_change(self.x)
        elif kind in ("program_switch", "program_knot"):
            # both, when a breakpoint falls on the switch (the next time events come after)
            if self.torque.switches_at(self.t):
                self.add_event("program_switch", torque=self.torque.program.stance_torque)
            for profile, piece in self.torque.knots_due(self.t):
                self.add_event("program_knot", profile=profile, piece=piece)

    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        """Chunks sized to the phase (ChunkPlanner.plan)."""
        ground = self.ground
        return self.chunks.plan(self.t, ground.structure(), ground.contact, y0,
                                self.x[StateIndex.X_FT_DOT], ground.terrain.mu_c)

    def track(self, X: np.ndarray, Y: np.ndarray) -> None:
        """The lowest body height (m) since the controller's touchdown, Eq. (29)."""
        if self.torque.t_touchdown is not None and Y.shape[1]:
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
        return Mark(self.t, self.x[POSITIONS].copy(), self.x[RATES].copy(), self.Q.copy(),
                    self.energy(y)), y

    def on_start(self, y: np.ndarray) -> None:
        """Open the gait books at the initial state (outputs y) and touch down at once when
        it starts on the surface moving down."""
        self.books = GaitBook(Mark(0.0, self.x[POSITIONS].copy(), self.x[RATES].copy(),
                                   self.Q.copy(), self.energy(y)), self.sensor)
        if self.ground.on_surface_moving_down(self.x):
            self.touchdown()

    # -- resets (dm_dae.DM_GUARDS names them)
    def touchdown(self, y: np.ndarray | None = None) -> None:
        """g_td: touch down on the crater under the foot (or the one whose hole it is in;
        y unused).

        The contact starts in slip if |ẋ_ft| >= SimOptions.stick_speed, else in stick (if the
        friction cone holds). The first touchdown after an accepted foot-off is the
        controller's touchdown: the flight PD stops and the stance torque program starts."""
        self.resolve_liftoff(confirmed=False)
        contact = self.ground.touch_down(self.x)
        inst = contact.inst
        if self.torque.t_touchdown is None:
            self.books.touchdown, y = self.mark()
            self.books.y_body_min = float(y[OUT["y_b"]])
            self.first_stick = None
            self.torque.start_stance_program(self.t)
        if not self.books.in_stance:
            self.books.begin_stance(self.t, self.Q)
            self.run.begin_stance()
            self.first_stick_gait = None
        self.add_event("touchdown", i=inst.i, x=float(self.x[StateIndex.X_FT]),
                       y_e=inst.y_e_prev, v_ft=float(self.x[StateIndex.X_FT_DOT]))
        if contact.friction == "stick":
            self.enter_stick_checked()

    def reach_apex(self, y: np.ndarray) -> None:
        """g_apex: confirm a pending liftoff, log the body's apex (height m, speed m/s)."""
        self.resolve_liftoff(confirmed=True)
        height, speed = float(y[OUT["y_b"]]), float(y[OUT["xd_b"]])
        self.add_event("apex", height=height, speed=speed)
        self.books.on_apex(self.t, height, speed)

    def cross_crater_edge(self, y: np.ndarray) -> None:
        """g_edge: the foot passed a crater's edge in flight; the region beyond it (or the
        hole of the crater left, below y = 0) is the one it can land on (y unused)."""
        self.ground.cross_crater_edge(self.x)
        self.add_event("crater_edge", y_e=self.ground.region[2],
                       in_hole=self.ground.hole is not None)

    def clear_hole(self, y: np.ndarray) -> None:
        """g_clear: the foot rose above y = 0 out of a crater's hole (y unused)."""
        self.ground.clear_hole(self.x)
        self.add_event("hole_cleared", y_e=self.ground.region[2])

    def max_compression(self, y: np.ndarray) -> None:
        """g_maxc: λ_r^i by Eq. (20), y_e^i by Eq. (22); the contact turns to restitution."""
        info = self.ground.max_compression(self.x)
        self.add_event("max_compression", **info, F_g=float(y[OUT["F_g"]]))

    def recompression(self, y: np.ndarray) -> None:
        """g_recomp: instance i+1 with λ_c = λ_r^i (Table 1, step 6), in compression."""
        info = self.ground.recompression()
        self.books.recompressions += 1
        self.add_event("recompression", **info, F_g=float(y[OUT["F_g"]]))

    def slip_to_stick(self, y: np.ndarray) -> None:
        """g_stick, g_rev: slip → stick: a plastic tangential impulse zeroes ẋ_ft (its work
        goes to the ground_tangential book)."""
        impulse, work = self.ground.stop_slip(self.x, self.Q, self.params(self.t),
                                              float(y[OUT["KE"]]))
        self.add_event("slip_to_stick", impulse=impulse, energy=work)
        self.enter_stick_checked()

    def slip_forward(self, y: np.ndarray) -> None:
        """g_cone_m: F_t reached −μ_s F_g; stick → slip in +x (s = +1)."""
        self.ground.start_slip(1.0)
        self.add_event("stick_to_slip", F_t=float(y[OUT["F_t"]]), F_g=float(y[OUT["F_g"]]))

    def slip_backward(self, y: np.ndarray) -> None:
        """g_cone_p: F_t reached μ_s F_g; stick → slip in −x (s = −1)."""
        self.ground.start_slip(-1.0)
        self.add_event("stick_to_slip", F_t=float(y[OUT["F_t"]]), F_g=float(y[OUT["F_g"]]))

    def foot_off(self, y: np.ndarray) -> None:
        """g_sep, g_fend: the ground force reached zero (or the contact end force): a liftoff
        if the CoM moves up, else a rebound. The controller gets its measurement."""
        c = self.ground.foot_off(self.x)
        liftoff = float(y[OUT["yd_com"]]) > 0.0
        self.add_event("foot_off", i=c.inst.i, y_e=c.point.y_e, liftoff=liftoff)
        now, y_now = self.mark()
        first_stick = self.first_stick if self.first_stick is not None else self.t
        measurement = self.books.measurement(
            now, np.array([y_now[OUT["x_b"]], y_now[OUT["y_b"]]]),
            np.array([y_now[OUT["xd_b"]], y_now[OUT["yd_b"]]]),
            first_stick - self.torque.t_touchdown)
        program = self.controller.on_foot_off(measurement, self.targets(self.t))
        if program is not None:
            self.torque.accept(program, self.t)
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

    # -- the stance's bookkeeping
    def enter_stick_checked(self) -> None:
        """Stick if the cone holds at this instant; else slip in the pushed direction."""
        self.ground.try_stick()
        _, _, y = self.outputs_now()
        if self.ground.keep_stick(y, OUT):
            if self.first_stick is None:
                self.first_stick = self.t
            if self.first_stick_gait is None:
                self.first_stick_gait = self.t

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
            model="DM", t=t, q=X[:, POSITIONS], qdot=X[:, RATES], qddot=Z,
            body_pos=Y[:, [OUT["x_b"], OUT["y_b"]]], body_vel=Y[:, [OUT["xd_b"], OUT["yd_b"]]],
            tau=Y[:, OUT["tau"]], F_g=Y[:, OUT["F_g"]], F_t=Y[:, OUT["F_t"]],
            mode=mode.astype(int), energy=Q,
            mechanical_energy=Y[:, OUT["KE"]] + Y[:, OUT["PE"]], events=self.run.events,
            gaits=gaits, status=status,
            stats={**self.run.stats(),
                   "terrain_points": [vars(pt) for pt in self.ground.memory.points]})
