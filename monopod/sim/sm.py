"""The Simple Model (rigid ground, Section 2) as a hybrid automaton; the loop that drives
it is monopod.sim.hybrid.

Body state [x, y, ẋ, ẏ] (m, m/s); stance with the foot a revolute joint at x_ft
(sm_stance, Eqs. (1)-(2)), ballistic flight (sm_flight, (3)-(4)). Modelling choice for the
massless leg in flight (docs/OPEN_POINTS.md, point 4): the PD (5) acts on zero inertia, so
the leg angle follows its target instantly: γ = γ_td and l = L in flight; touchdown when
the foot reaches the ground, y = L cos γ_td; liftoff when the leg is back at its free
length, l = L. The SM uses τ = the stance program in stance and does no actuator work in
flight (massless leg).
"""
from __future__ import annotations

import math
from enum import IntEnum

import casadi as ca
import numpy as np

from monopod import functions
from monopod.controllers.base import Controller
from monopod.params import SimpleModelParams
from monopod.results import BOOKS, MODE_CODE, SimResult
from monopod.sim import events as ev
from monopod.sim.books import GaitBook, Mark
from monopod.sim.hybrid import Guard, HybridModel, RunLayout, guard_names
from monopod.sim.options import SimOptions, SMState, check_program, targets_schedule
from monopod.terrain import TerrainSchedule


class BodyIndex(IntEnum):
    """Positions in the SM's state x = [x, y, ẋ, ẏ] (m, m, m/s, m/s) of the body."""

    X = 0
    Y = 1
    X_DOT = 2
    Y_DOT = 3


POSITION = slice(BodyIndex.X, BodyIndex.X_DOT)      # (x, y) in the state
VELOCITY = slice(BodyIndex.X_DOT, len(BodyIndex))   # (ẋ, ẏ) in the state

PARAM_NAMES = ("m_b", "L", "k", "b", "g", "tau_c", "x_ft", "gamma_td")
# the SM's guards, in output order; `reset` names the SimpleModel method applied
SM_GUARDS = (
    Guard("g_td", "y − L cos γ_td falls through 0: the foot reaches the ground", "touchdown",
          "flight → stance on a revolute foot", priority=1),
    Guard("g_apex", "ẏ falls through 0: the body's apex", "reach_apex", "the apex logged",
          crossing_only=True),
    Guard("g_lo", "L − l falls through 0: the leg back at its free length", "liftoff",
          "stance → flight; the gait closed", priority=0),
    Guard("g_low", "−ẏ falls through 0: the body's lowest point", "lowest_body",
          "the lowest body height logged", crossing_only=True),
)
GUARDS = guard_names(SM_GUARDS)
# the run statistics an SM result reports (of HybridRun.stats)
STATS = ("wall_time_s", "record_every")
# the guards each phase watches: touchdown and apex in flight, liftoff and the lowest body
# in stance
ACTIVE = {False: np.array([name in ("g_td", "g_apex") for name in GUARDS]),
          True: np.array([name in ("g_lo", "g_low") for name in GUARDS])}


def sm_structures(opt: SimOptions) -> dict[str, ev.ScaledDAE]:
    """Flight (sm_flight, (3)-(4)) and stance (sm_stance, (1)-(2)) as DAEs with the body
    accelerations algebraic; leg geometry from q = [l, γ, x_ft, 0] and Eqs. (24)-(25)."""
    key = ("sm", opt.rtol, opt.atol, opt.n_grid, opt.max_num_steps, opt.solver)
    return ev.cached_structures(key, lambda: _build(opt))


def _build(opt: SimOptions) -> dict[str, ev.ScaledDAE]:
    stance_fn, flight_fn = functions.load("sm_stance"), functions.load("sm_flight")
    energy_fn = functions.load("sm_energy")
    x, z = ca.MX.sym("x", len(BodyIndex)), ca.MX.sym("z", 2)
    p = ca.MX.sym("p", len(PARAM_NAMES))
    P = {n: p[k] for k, n in enumerate(PARAM_NAMES)}
    par = p[:5]
    bx, by = x[BodyIndex.X], x[BodyIndex.Y]
    vy = x[BodyIndex.Y_DOT]
    out = {}
    for kind in ("flight", "stance"):
        if kind == "stance":
            tau = P["tau_c"]
            f = stance_fn(x, P["x_ft"], tau, par)
            dx, dy = P["x_ft"] - bx, by
            l = ca.sqrt(dx ** 2 + dy ** 2)
            gam = ca.atan2(dx, dy)          # x = x_ft − l sin γ, y = l cos γ (24)-(25)
            KE, PE = energy_fn(x, P["x_ft"], par)
        else:
            tau = ca.MX(0)
            f = flight_fn(x, par)
            l, gam = P["L"] * ca.MX(1), P["gamma_td"] * ca.MX(1)
            KE = energy_fn(x, bx, par)[0]
            PE = P["m_b"] * P["g"] * by     # massless leg at rest length: gravity only
        ode = ca.vertcat(x[BodyIndex.X_DOT], vy, z)
        alg = z - f[2:4]
        ld, gd = ca.jtimes(l, x, ode), ca.jtimes(gam, x, ode)
        quad = ca.vertcat(tau * gd, 0, 0, P["b"] * ld ** 2, 0)
        guards = {"g_td": by - P["L"] * ca.cos(P["gamma_td"]), "g_apex": vy,
                  "g_lo": P["L"] - l, "g_low": -vy}
        outs = {"tau": tau, "F_g": P["m_b"] * (z[1] + P["g"]), "F_t": P["m_b"] * z[0],
                "l": l, "gamma": gam, "ldot": ld, "gammadot": gd, "KE": KE, "PE": PE,
                "x_ft": P["x_ft"] * ca.MX(1), **{name: guards[name] for name in GUARDS}}
        out[kind] = ev.ScaledDAE(f"sm_{kind}", x, z, p, ode, alg, quad, outs, opt.n_grid,
                                 opt.rtol, opt.atol, rates=guards,
                                 extra_options={"max_num_steps": opt.max_num_steps},
                                 solver=opt.solver)
    return out


class SimpleModel(HybridModel):
    """One Simple Model run: ballistic flight with the massless leg at (L, γ_td), stance on
    a revolute foot at x_ft (rigid ground, no slip).

    Parameters
    ----------
    robot : SimpleModelParams
        Fig. 2's robot or another.
    terrain : Terrain, TerrainSchedule or sequence of (float, Terrain)
        Rigid ground only.
    controller : Controller
        Its programs set γ_td and the stance torques.
    initial : SMState
        Body state in flight.
    duration : float
        Simulated time (s).
    targets : Targets, callable or sequence of (float, Targets)
        Set points.
    options : SimOptions
        Numerical settings.
    """

    guards = SM_GUARDS

    def __init__(self, robot: SimpleModelParams, terrain, controller: Controller,
                 initial: SMState, duration: float, targets, options: SimOptions):
        x0 = np.array(initial.state, float)
        if x0.shape != (len(BodyIndex),) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial state {x0} must be 4 finite numbers [x, y, ẋ, ẏ]")
        for _, entry in TerrainSchedule.of(terrain).entries:
            if entry.model != "rigid":
                raise ValueError("the Simple Model runs on terrain.model = 'rigid' only")
        if controller.commanded_torque(0.0) is not None:
            raise ValueError(f"controller = {type(controller).__name__} commands the torque "
                             "directly, which is for the Detailed Model (the Simple Model's "
                             "massless leg has no torque input in flight)")
        self.robot, self.controller = robot, controller
        self.targets = targets_schedule(targets)
        self.S = sm_structures(options)
        flight = self.S["flight"]
        super().__init__(options, duration,
                         RunLayout(x0, len(BOOKS), 2, flight.n_signals,
                                   min(options.dt_flight, 10 * options.dt_contact)))
        self.out = {name: k for k, name in enumerate(flight.output_names)}
        self.stance = False
        self.x_ft = 0.0
        self.program = controller.initial_program(self.targets(0.0))
        # the SM has no torque limit, and no leg dynamics to follow a reference
        check_program(self.program, controller, math.inf, constant_only=True)
        self.ctrl_td: float | None = None
        self.books: GaitBook | None = None
        self.sensor = options.sensor_noise.model() if options.sensor_noise else None
        foot_height = robot.L * math.cos(self.program.gamma_td)
        if x0[BodyIndex.Y] < foot_height:
            raise ValueError(f"initial y = {x0[BodyIndex.Y]} m puts the foot below the ground "
                             f"(valid: y >= L cos(gamma_td) = {foot_height:.4f} m)")

    # -- the protocol
    def dae(self) -> ev.ScaledDAE:
        """The stance DAE (sm_stance, Eqs. (1)-(2)) or the flight DAE (sm_flight, (3)-(4))."""
        return self.S["stance" if self.stance else "flight"]

    def params(self, t: float) -> np.ndarray:
        """[robot parameters, τ (Nm), x_ft (m), γ_td (rad)] at t (s); τ is the slip torque
        until slip_duration after the controller's touchdown, then the stance torque, and 0 in
        flight."""
        p = self.program
        tau = 0.0
        if self.stance:
            in_slip = self.ctrl_td is not None and t < self.ctrl_td + p.slip_duration
            tau = p.slip_torque if in_slip else p.stance_torque
        return np.array([*self.robot.vector(), tau, self.x_ft, p.gamma_td])

    def active_guards(self) -> np.ndarray:
        """Touchdown and apex in flight; liftoff and the lowest body in stance."""
        return ACTIVE[self.stance]

    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        """Fixed chunks of n_grid samples: dt_flight (s) in flight, 10 dt_contact (s) in stance."""
        dt = self.opt.dt_contact * 10 if self.stance else self.opt.dt_flight
        return dt * self.dae().n_grid, dt

    def mode_name(self) -> str:
        """'sm_stance' or 'flight'."""
        return "sm_stance" if self.stance else "flight"

    def mode_code(self) -> int:
        """Code of mode_name() in results.MODE_CODE."""
        return MODE_CODE[self.mode_name()]

    def in_stance(self) -> bool:
        """Whether the foot is on the ground."""
        return self.stance

    def finished(self) -> bool:
        """Whether SimOptions.max_gaits gaits are complete."""
        return self.opt.max_gaits is not None and len(self.books.gaits) >= self.opt.max_gaits

    def time_events(self) -> list[tuple[float, str]]:
        """The switch from the slip torque to the stance torque, while in stance."""
        if self.stance and self.ctrl_td is not None and self.program.slip_duration > 0:
            t_switch = self.ctrl_td + self.program.slip_duration
            if t_switch > self.t:
                return [(t_switch, "program_switch")]
        return []

    def on_time_event(self, kind: str) -> None:
        """Log the program switch (params() already reads the new torque)."""
        if kind == "program_switch":
            self.add_event("program_switch", torque=self.program.stance_torque)

    def track(self, X: np.ndarray, Y: np.ndarray) -> None:
        """The lowest body height (m) in stance, Eq. (29)."""
        if self.stance and X.shape[1]:
            self.books.y_body_min = min(self.books.y_body_min, float(np.min(X[BodyIndex.Y])))

    # -- geometry
    def q_qdot(self, y: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Q = [l, γ, x_ft, y_ft] and q̇ now (flight: leg at (L, γ_td), foot moving with
        the body), from outputs y (default: evaluated now)."""
        if y is None:
            _, _, y = self.outputs_now()
        x, O = self.x, self.out
        l, gam = float(y[O["l"]]), float(y[O["gamma"]])
        if self.stance:
            return (np.array([l, gam, self.x_ft, 0.0]),
                    np.array([y[O["ldot"]], y[O["gammadot"]], 0.0, 0.0], float))
        B = BodyIndex
        return (np.array([l, gam, x[B.X] + l * math.sin(gam), x[B.Y] - l * math.cos(gam)]),
                np.array([0.0, 0.0, x[B.X_DOT], x[B.Y_DOT]]))

    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot) from q_qdot(): leg length (m), leg angle (rad), foot position (m)."""
        return self.q_qdot()

    def mark(self, y: np.ndarray) -> Mark:
        """A Mark (time, q, q̇, energy books, mechanical energy in J) from outputs y."""
        q, qdot = self.q_qdot(y)
        return Mark(self.t, q, qdot, self.Q.copy(),
                    float(y[self.out["KE"]] + y[self.out["PE"]]))

    def on_start(self, y: np.ndarray) -> None:
        """Open the gait books at the initial state (outputs y)."""
        self.books = GaitBook(self.mark(y), self.sensor)

    # -- resets
    def reach_apex(self, y: np.ndarray) -> None:
        """g_apex: log the apex (height m, speed m/s), the gait's own if its first (y unused)."""
        height, speed = float(self.x[BodyIndex.Y]), float(self.x[BodyIndex.X_DOT])
        self.add_event("apex", height=height, speed=speed)
        if math.isnan(self.books.gait.t_apex):
            gait = self.books.gait
            gait.t_apex, gait.apex_height, gait.apex_speed = self.t, height, speed

    def lowest_body(self, y: np.ndarray) -> None:
        """g_low: the body's lowest point (m) in stance (y unused)."""
        height = float(self.x[BodyIndex.Y])
        self.books.y_body_min = min(self.books.y_body_min, height)
        self.add_event("lowest_body", y_body=height)

    def touchdown(self, y: np.ndarray) -> None:
        """g_td: pin the foot at x_ft = x + L sin γ_td (m) and switch to stance; the first
        touchdown after an accepted liftoff is the controller's touchdown."""
        self.x_ft = float(self.x[BodyIndex.X] + self.robot.L * math.sin(self.program.gamma_td))
        self.stance = True
        if self.ctrl_td is None:
            self.ctrl_td = self.t
            _, _, y = self.outputs_now()
            self.books.touchdown = self.mark(y)
            self.books.y_body_min = float(self.x[BodyIndex.Y])
        self.books.begin_stance(self.t, self.Q)
        self.run.begin_stance()
        self.add_event("touchdown", x=self.x_ft)

    def liftoff(self, y: np.ndarray) -> None:
        """g_lo: switch to flight at l = L, hand the controller its measurement, close the
        gait."""
        now = self.mark(y)
        self.add_event("foot_off", liftoff=True)
        self.add_event("liftoff")
        measurement = self.books.measurement(now, self.x[POSITION].copy(),
                                             self.x[VELOCITY].copy(), 0.0)
        self.stance = False
        program = self.controller.on_foot_off(measurement, self.targets(self.t))
        if program is not None:
            check_program(program, self.controller, math.inf, constant_only=True)
            self.program, self.ctrl_td = program, None
            self.books.last_liftoff = now
        self.books.finish_gait(now, 0.0)

    def result(self, status: str) -> SimResult:
        """The SimResult: q and q̇ rebuilt for both phases, the events and the closed gaits."""
        O, B = self.out, BodyIndex
        t, X, _, Y, Q, mode = self.run.recorder.arrays()
        n = len(t)
        stance = mode == MODE_CODE["sm_stance"]
        l, gam = Y[:, O["l"]], Y[:, O["gamma"]]
        foot_x = np.where(stance, Y[:, O["x_ft"]], X[:, B.X] + l * np.sin(gam))
        foot_y = np.where(stance, 0.0, X[:, B.Y] - l * np.cos(gam))
        q = np.column_stack([l, gam, foot_x, foot_y])
        qdot = np.column_stack([np.where(stance, Y[:, O["ldot"]], 0.0),
                                np.where(stance, Y[:, O["gammadot"]], 0.0),
                                np.where(stance, 0.0, X[:, B.X_DOT]),
                                np.where(stance, 0.0, X[:, B.Y_DOT])])
        gaits = self.books.gaits if self.books is not None else []
        stats = self.run.stats()
        return SimResult(
            model="SM", t=t, q=q, qdot=qdot, qddot=np.zeros((n, 4)),
            body_pos=X[:, POSITION], body_vel=X[:, VELOCITY], tau=Y[:, O["tau"]],
            F_g=Y[:, O["F_g"]], F_t=Y[:, O["F_t"]], mode=mode.astype(int), energy=Q,
            mechanical_energy=Y[:, O["KE"]] + Y[:, O["PE"]], events=self.run.events,
            gaits=gaits, status=status, stats={key: stats[key] for key in STATS})
