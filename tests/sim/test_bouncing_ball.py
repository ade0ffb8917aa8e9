"""The hybrid loop is general: a model written here, only against the mode protocol
(monopod.sim.hybrid.HybridModel, Guard, RunLayout, HybridRun) and the ScaledDAE machinery
(monopod.sim.events), runs through `hybrid.run` like the Detailed Model does.

A point mass m bounces on a linear spring ground of stiffness k_g (no damping):
    flight:  m ÿ = −m g;
    contact: m ÿ = −m g + k_g (−y) while y < 0.
Touchdown is y falling through 0, liftoff −y falling through 0, the apex ẏ falling
through 0 (a passive, crossing-only guard). Everything is conservative, so every bounce
repeats the first, and the event times have a closed form (derived below).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from monopod.results import Event
from monopod.sim import events as ev
from monopod.sim import hybrid
from monopod.sim.hybrid import Guard, HybridModel, RunLayout, guard_names
from monopod.sim.options import SimOptions

MASS = 1.0          # kg
GRAVITY = 9.81      # m/s²
K_GROUND = 1.0e4    # N/m: ω = 100 rad/s, a contact of ~32 ms
DROP_HEIGHT = 0.2   # m, released at rest
DURATION = 1.5      # s: three bounces (touchdowns near 0.20, 0.64, 1.07 s)

# state x = [y, ẏ]
Y, Y_DOT = 0, 1

BALL_GUARDS = (
    Guard("g_td", "y falls through 0: the ball reaches the ground", "touchdown",
          "flight → contact", priority=1),
    Guard("g_lo", "−y falls through 0: the ball leaves the ground", "liftoff",
          "contact → flight", priority=0),
    Guard("g_apex", "ẏ falls through 0: the top of the flight", "reach_apex",
          "the apex logged", passive=True, crossing_only=True),
)
GUARDS = guard_names(BALL_GUARDS)
SIGNALS = ("energy", "F_g")


def ball_structures(opt: SimOptions) -> dict[str, ev.ScaledDAE]:
    """Flight and contact as DAEs with the acceleration algebraic, p = [m, g, k_g]; one
    quadrature, the work of the ground force on the ball (J)."""
    x, z, p = ca.MX.sym("x", 2), ca.MX.sym("z", 1), ca.MX.sym("p", 3)
    m, g, k = p[0], p[1], p[2]
    y, ydot = x[Y], x[Y_DOT]
    out = {}
    for kind in ("flight", "contact"):
        force = -k * y if kind == "contact" else ca.MX(0)
        spring_energy = 0.5 * k * y ** 2 if kind == "contact" else ca.MX(0)
        guards = {"g_td": y, "g_lo": -y, "g_apex": ydot}
        outputs = {"energy": 0.5 * m * ydot ** 2 + m * g * y + spring_energy, "F_g": force,
                   **{name: guards[name] for name in GUARDS}}
        out[kind] = ev.ScaledDAE(f"ball_{kind}", x, z, p, ca.vertcat(ydot, z),
                                 m * z + m * g - force, ca.vertcat(force * ydot), outputs,
                                 opt.n_grid, opt.rtol, opt.atol, rates=guards,
                                 solver=opt.solver)
    return out


@dataclass
class BallResult:
    """Samples t (s), x = [y (m), ẏ (m/s)], the energy books Q (J), the outputs (signals
    then guards) and the events table."""

    t: np.ndarray
    x: np.ndarray
    Q: np.ndarray
    outputs: np.ndarray
    events: list[Event]
    stats: dict

    def times(self, kind: str) -> np.ndarray:
        """Times (s) of the events of this kind."""
        return np.array([e.t for e in self.events if e.kind == kind])


class BouncingBall(HybridModel):
    """The bouncing ball as a hybrid automaton: physics only, the loop runs it."""

    guards = BALL_GUARDS

    def __init__(self, options: SimOptions, duration: float, height: float):
        self.structures = ball_structures(options)
        super().__init__(options, duration,
                         RunLayout(np.array([height, 0.0]), 1, 1,
                                   self.structures["flight"].n_signals,
                                   min(options.dt_flight, options.dt_contact)))
        self.contact = False

    def dae(self) -> ev.ScaledDAE:
        return self.structures["contact" if self.contact else "flight"]

    def params(self, t: float) -> np.ndarray:
        return np.array([MASS, GRAVITY, K_GROUND])

    def active_guards(self) -> np.ndarray:
        on = {"g_lo"} if self.contact else {"g_td", "g_apex"}
        return np.array([name in on for name in GUARDS])

    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        dt = self.opt.dt_contact if self.contact else self.opt.dt_flight
        return dt * self.dae().n_grid, dt

    def mode_code(self) -> int:
        return int(self.contact)

    def mode_name(self) -> str:
        return "contact" if self.contact else "flight"

    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.x[[Y]].copy(), self.x[[Y_DOT]].copy()

    def in_stance(self) -> bool:
        return self.contact

    def result(self, status: str) -> BallResult:
        t, X, _, outputs, Q, _ = self.run.recorder.arrays()
        return BallResult(t, X, Q, outputs, self.run.events, self.run.stats())

    # -- resets, named by BALL_GUARDS
    def touchdown(self, y: np.ndarray) -> None:
        self.contact = True
        self.run.begin_stance()
        self.add_event("touchdown", v=float(self.x[Y_DOT]))

    def liftoff(self, y: np.ndarray) -> None:
        self.contact = False
        self.add_event("liftoff", v=float(self.x[Y_DOT]))

    def reach_apex(self, y: np.ndarray) -> None:
        self.add_event("apex", height=float(self.x[Y]))


def closed_form_times(height: float, duration: float) -> dict[str, np.ndarray]:
    """Touchdown, liftoff and apex times (s) up to `duration`.

    Flight from rest at `height`: y = h − g t²/2, so the first touchdown is at
    sqrt(2 h / g) with speed v = sqrt(2 g h) downwards, and every later flight leaves with
    +v and lands after 2 v / g (the ballistic parabola), its apex at v / g.

    Contact: ÿ = −ω² y − g with ω² = k_g / m, i.e. a harmonic oscillator about the
    static deflection y* = −g / ω²:  y(τ) = y* + A cos(ω τ + φ). From y(0) = 0 and
    ẏ(0) = −v:  A cos φ = g / ω²,  A sin φ = v / ω,  so φ = atan2(v ω, g) in (0, π/2).
    y is back at 0 when cos(ω τ + φ) = cos φ again, the first time at ω τ + φ = 2π − φ:
    the contact lasts τ_c = 2 (π − φ) / ω, longer than the half period π / ω by
    (π − 2 φ) / ω (gravity shifts the oscillation's centre below the surface), and it
    ends with ẏ = +v by symmetry.
    """
    v = math.sqrt(2.0 * GRAVITY * height)
    omega = math.sqrt(K_GROUND / MASS)
    phi = math.atan2(v * omega, GRAVITY)
    contact = 2.0 * (math.pi - phi) / omega
    times = {"touchdown": [], "liftoff": [], "apex": []}
    t_td = math.sqrt(2.0 * height / GRAVITY)
    while t_td < duration:
        times["touchdown"].append(t_td)
        t_lo = t_td + contact
        times["liftoff"].append(t_lo)
        times["apex"].append(t_lo + v / GRAVITY)
        t_td = t_lo + 2.0 * v / GRAVITY
    return {kind: np.array([t for t in ts if t < duration]) for kind, ts in times.items()}


OPTIONS = SimOptions(rtol=1e-11, atol=1e-12, event_tol=1e-10, dt_flight=1e-3,
                     dt_contact=1e-4)


@pytest.fixture(scope="module")
def bounce() -> BallResult:
    return hybrid.run(BouncingBall(OPTIONS, DURATION, DROP_HEIGHT))


def test_contact_time_is_not_the_half_period():
    """The closed form's gravity offset is far above the test's tolerance: a test that
    took the half period π sqrt(m / k_g) for the contact would fail."""
    times = closed_form_times(DROP_HEIGHT, DURATION)
    contact = times["liftoff"][0] - times["touchdown"][0]
    assert contact - math.pi * math.sqrt(MASS / K_GROUND) > 1e4 * OPTIONS.event_tol


def test_events_in_order(bounce):
    kinds = [e.kind for e in bounce.events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert kinds[1:-1] == ["touchdown", "liftoff", "apex"] * 3


@pytest.mark.parametrize("kind", ["touchdown", "liftoff", "apex"])
def test_event_times_match_the_closed_form(bounce, kind):
    """Each event located within event_tol past its root (events.locate), on a trajectory
    integrated to rtol 1e-11: within 2 event_tol of the closed form, bounce after bounce."""
    expected = closed_form_times(DROP_HEIGHT, DURATION)[kind]
    found = bounce.times(kind)
    assert len(found) == len(expected) == 3
    assert np.max(np.abs(found - expected)) < 2.0 * OPTIONS.event_tol   # measured < 0.7


def test_flight_and_contact_durations(bounce):
    """Flight 2 v / g between liftoff and the next touchdown, the apex at half of it."""
    v = math.sqrt(2.0 * GRAVITY * DROP_HEIGHT)
    td, lo, apex = (bounce.times(k) for k in ("touchdown", "liftoff", "apex"))
    assert np.allclose(td[1:] - lo[:-1], 2.0 * v / GRAVITY, rtol=0, atol=4 * OPTIONS.event_tol)
    assert np.allclose(apex - lo, v / GRAVITY, rtol=0, atol=4 * OPTIONS.event_tol)
    heights = [e.info["height"] for e in bounce.events if e.kind == "apex"]
    assert heights == pytest.approx([DROP_HEIGHT] * 3, abs=1e-9)


def test_mechanical_energy_is_conserved(bounce):
    """m ẏ²/2 + m g y (+ k_g y²/2 in contact) stays m g h at every sample and event."""
    energy = bounce.outputs[:, SIGNALS.index("energy")]
    E0 = MASS * GRAVITY * DROP_HEIGHT
    assert len(energy) > 1000
    assert np.max(np.abs(energy - E0)) < 2e-9 * E0     # measured 3.7e-10


def test_the_loop_accumulates_the_ground_work(bounce):
    """The ball's own energy m ẏ²/2 + m g y changes by the work of the ground force, the
    quadrature the loop carries across chunks and events."""
    y, ydot = bounce.x[:, Y], bounce.x[:, Y_DOT]
    own = 0.5 * MASS * ydot ** 2 + MASS * GRAVITY * y
    E0 = MASS * GRAVITY * DROP_HEIGHT
    work = bounce.Q[:, 0]
    assert np.max(np.abs(work)) > 0.1 * E0           # the spring's work in contact is large
    assert np.max(np.abs(own - E0 - work)) < 2e-9 * E0  # measured 2.1e-10
    assert bounce.stats["integrator_calls"] > 0
