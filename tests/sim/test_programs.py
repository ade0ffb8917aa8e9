"""Programs that vary in time on the Detailed Model: a flight leg-angle reference with its
rate, feed-forward torques of the flight and of the stance, a stance PD. The neutral
program is the paper's, bit for bit; the leg follows its reference; the applied torque is
the profile's at the recorded times; each breakpoint is a time event; the books close."""
from itertools import pairwise

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from monopod import functions
from monopod import sim as S
from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.controllers.profiles import PiecewisePolynomial as PP
from monopod.params import FIG2_ROBOT, MODERATE, RIGID, SOFT, TABLE4_ROBOT
from monopod.results import MODE_CODE
from monopod.sim.dm_dae import OUT, PARAM_NAMES, dm_structures

TARGETS = Targets(0.33, 0.8)
BOOKS_TOL = 1e-6          # of the stride energy, as tests/sim/test_energy_books.py


class ProgramController(Controller):
    """The same program at every accepted foot-off (the body moving up), else a rebound."""

    name = "program"

    def __init__(self, program: TorqueProgram):
        self.program = program

    def initial_program(self, targets):
        return self.program

    def on_foot_off(self, m, targets):
        return self.program if m.body_vel_lo[1] > 0.0 else None


def _run(program, robot=TABLE4_ROBOT, terrain=MODERATE, duration=0.8, h0=0.34, xdot0=0.6,
         **opt):
    return S.simulate(robot, terrain, ProgramController(program),
                      S.flight_state(robot, h0, xdot0), duration, TARGETS,
                      options=S.SimOptions(**opt))


PAPER = {"gamma_td": 0.06, "stance_torque": -0.8, "slip_torque": -3.0, "slip_duration": 0.01}
PLAIN = TorqueProgram(**PAPER)


@pytest.mark.parametrize("neutral", [
    {"gamma_ref": PP.constant(0.06), "flight_torque_ff": PP.constant(0.0),
     "stance_torque_ff": PP.constant(0.0)},
    # pieces that are all the same constant are the constant: no breakpoint events
    {"gamma_ref": PP.linear([0.0, 0.05, 0.3], [0.06, 0.06, 0.06]),
     "stance_torque_ff": PP(breakpoints=(0.0, 0.02, 0.04), coefficients=((0.0,), (0.0,)))},
], ids=["constants", "constant_pieces"])
def test_the_neutral_program_is_the_plain_program_bit_for_bit(neutral):
    plain = _run(PLAIN, max_gaits=2)
    varying = _run(TorqueProgram(**PAPER, **neutral), max_gaits=2)
    assert len(plain.gaits) == 2
    for field in ("t", "q", "qdot", "qddot", "tau", "F_g", "F_t", "energy"):
        assert np.array_equal(getattr(plain, field), getattr(varying, field)), field
    assert [(e.t, e.kind) for e in plain.events] == [(e.t, e.kind) for e in varying.events]


def _flight(r):
    """Samples before the first touchdown."""
    return r.t < r.event_times("touchdown")[0]


def test_the_leg_tracks_a_retraction_reference():
    """A smooth swing forward then a retraction, γ_ref(t) with its rate, at high gains (and
    a torque limit that does not bind): the error stays small, and once the reference holds
    it dies out."""
    robot = TABLE4_ROBOT.with_(tau_max=100.0)
    ref = PP.hermite([0.0, 0.06, 0.12], [0.0, 0.25, 0.12], [0.0, 0.0, 0.0])
    program = TorqueProgram(gamma_td=0.12, gamma_ref=ref, kp=2000.0, kd=40.0)
    r = _run(program, robot=robot, h0=0.45, xdot0=0.3, max_gaits=1)
    fl = _flight(r)
    t, err = r.t[fl], np.abs(r.q[fl, 1] - ref(r.t[fl]))
    assert t[-1] > 0.17                                # the reference holds from 0.12 s
    assert err.max() < 2e-3                            # rad; the swing is 0.25 rad
    assert err[t > 0.15].max() < 0.1 * err.max()
    windows = [err[(t >= a) & (t < a + 0.01)].max() for a in (0.13, 0.14, 0.15, 0.16)]
    assert all(b < a for a, b in pairwise(windows))
    knots = [(e.t, e.info["profile"], e.info["piece"]) for e in r.events_of("program_knot")]
    assert knots == [(0.06, "gamma_ref", 1), (0.12, "gamma_ref", 2)]


def test_a_flight_feed_forward_torque_moves_the_leg_as_the_flight_equations_say():
    """kp = kd = 0 and τ_ff(t) a cubic profile: the leg angle and length in flight are those of
    an independent integration of H q̈ + V = [0, τ_ff(t), 0, 0] (26) (scipy, piece by piece
    on the generated dm_terms)."""
    ff = PP.hermite([0.0, 0.04, 0.1, 0.14], [0.5, -1.0, 0.8, 0.0], [0.0, 20.0, 0.0, -5.0])
    program = TorqueProgram(gamma_td=0.0, kp=0.0, kd=0.0, flight_torque_ff=ff)
    ini = S.flight_state(TABLE4_ROBOT, 0.42, 0.4)
    r = _run(program, h0=0.42, xdot0=0.4, max_gaits=1, rtol=1e-10, atol=1e-12)
    fl = _flight(r)
    t = r.t[fl]
    assert t[-1] > 0.15 and np.abs(r.tau[fl] - ff(t)).max() < 1e-12
    terms, p = functions.load("dm_terms"), TABLE4_ROBOT.vector()

    def rate(time, x):
        H, V = (np.array(a) for a in terms(x[:4], x[4:], p))
        tau = ff(time)
        return np.concatenate([x[4:], np.linalg.solve(H, np.array([0, tau, 0, 0]) - V.ravel())])

    x0, states = np.r_[ini.q, ini.qdot], []
    edges = [0.0, *ff.breakpoints[1:], t[-1]]
    for a, b in pairwise(edges):
        inside = t[(t >= a) & (t < b)] if b < t[-1] else t[t >= a]
        sol = solve_ivp(rate, (a, b), x0, method="DOP853", rtol=1e-12, atol=1e-13,
                        t_eval=inside, dense_output=True)
        states.append(sol.y)
        x0 = sol.sol(b)
    ref = np.concatenate(states, axis=1)
    assert ref.shape[1] == t.size
    # measured: 1.1e-12 rad, 2.3e-13 m, 1.7e-11 rad/s over a 0.07 rad swing
    assert np.abs(r.q[fl, 1] - ref[1]).max() < 1e-10       # γ (rad)
    assert np.abs(r.q[fl, 0] - ref[0]).max() < 1e-11       # l (m)
    assert np.abs(r.qdot[fl, 1] - ref[5]).max() < 1e-9     # γ̇ (rad/s)


def _stance_run():
    ff = PP.linear([0.0, 0.03, 0.06, 0.08], [0.0, 1.5, -1.0, 0.5])
    program = TorqueProgram(**PAPER, stance_torque_ff=ff)
    return _run(program, terrain=SOFT, max_gaits=1, rtol=1e-8, atol=1e-10), ff


def test_the_stance_torque_is_the_profile_since_touchdown_and_its_breakpoints_are_events():
    r, ff = _stance_run()
    t_td, t_lo = r.event_times("touchdown")[0], r.event_times("liftoff")[0]
    assert t_lo - t_td > 0.085                         # every breakpoint inside the stance
    stance = (r.t > t_td) & (r.t < t_lo)
    t = r.t[stance]
    # the sample at a time event ends the chunk before it: it has the torque that ends there
    base = np.where(t <= t_td + PLAIN.slip_duration + 1e-12, PLAIN.slip_torque,
                    PLAIN.stance_torque)
    expected = np.clip(base + ff(t - t_td), -TABLE4_ROBOT.tau_max, TABLE4_ROBOT.tau_max)
    assert np.abs(r.tau[stance] - expected).max() < 1e-12
    assert np.abs(r.tau[_flight(r)] - np.clip(
        PLAIN.kp * (PLAIN.gamma_td - r.q[_flight(r), 1]) - PLAIN.kd * r.qdot[_flight(r), 1],
        -4.0, 4.0)).max() < 1e-12                      # the flight is (5)
    knots = r.events_of("program_knot")
    assert [e.info["profile"] for e in knots] == ["stance_torque_ff"] * 3
    assert [e.info["piece"] for e in knots] == [1, 2, 3]
    assert np.abs(np.array([e.t for e in knots]) - (t_td + np.array([0.03, 0.06, 0.08]))
                  ).max() <= 1e-9
    assert r.event_times("program_switch")[0] == pytest.approx(t_td + 0.01, abs=1e-12)
    # no integrator call straddles a breakpoint: the recording has a sample at each
    for e in knots:
        assert np.abs(r.t - e.t).min() < 1e-12


def test_a_breakpoint_on_the_slip_switch_logs_both():
    """A stance breakpoint at slip_duration: one time event, both entries in the table. The
    next, 0.04 s after the switch, is where a chunk of whole contact chunks (10 ms) ends by
    rounding rather than at its event: it is logged too."""
    ff = PP.linear([0.0, PAPER["slip_duration"], 0.05], [0.0, 1.0, 0.0])
    r = _run(TorqueProgram(**PAPER, stance_torque_ff=ff), terrain=SOFT, max_gaits=1)
    t_switch = r.event_times("program_switch")
    t_knot = [e.t for e in r.events_of("program_knot")]
    assert len(t_switch) == 1 and t_knot[0] == t_switch[0]
    assert t_knot[1] == pytest.approx(r.event_times("touchdown")[0] + 0.05, abs=1e-9)


def test_a_stance_pd_follows_its_reference():
    """stance_kp, stance_kd towards stance_gamma_ref (of the time since touchdown): the
    applied torque is the law at the recorded states."""
    ref = PP.linear([0.0, 0.1], [0.05, -0.3])
    program = TorqueProgram(**PAPER, stance_gamma_ref=ref, stance_kp=20.0,
                            stance_kd=0.3)
    r = _run(program, terrain=SOFT, max_gaits=1)
    t_td, t_lo = r.event_times("touchdown")[0], r.event_times("liftoff")[0]
    # the samples between events: one at an event has the torque before it (a breakpoint's
    # left piece) and may have the state after its reset (a slip → stick impulse)
    at_event = np.isclose(r.t[:, None], [e.t for e in r.events], rtol=0.0, atol=1e-12)
    stance = (r.t > t_td) & (r.t < t_lo) & ~at_event.any(axis=1)
    s = r.t[stance] - t_td
    base = np.where(r.t[stance] <= t_td + PLAIN.slip_duration, PLAIN.slip_torque,
                    PLAIN.stance_torque)
    law = (base + 20.0 * (ref(s) - r.q[stance, 1]) + 0.3 * (ref.rate(s) - r.qdot[stance, 1]))
    assert np.abs(r.tau[stance] - np.clip(law, -4.0, 4.0)).max() < 1e-11
    assert r.events_of("program_knot")[0].t == pytest.approx(t_td + 0.1, abs=1e-9)


def test_the_books_close_with_programs_that_vary_in_time():
    """Energy balance per gait, as for the paper's programs: the actuator's work
    ∫ τ γ̇ dt of the profiles is booked like any other torque's."""
    ref = PP.hermite([0.0, 0.08, 0.16], [0.0, 0.2, 0.08], [0.0, 0.0, -0.5])
    ff = PP.linear([0.0, 0.04, 0.09], [0.0, 1.0, -0.5])
    program = TorqueProgram(gamma_td=0.08, stance_torque=-0.8, gamma_ref=ref,
                            flight_torque_ff=PP.linear([0.0, 0.1], [0.2, -0.2]),
                            stance_torque_ff=ff)
    r = _run(program, duration=1.0, max_gaits=2, rtol=1e-8, atol=1e-10)
    assert len(r.gaits) == 2 and len(r.events_of("program_knot")) >= 6
    for g in r.gaits:
        assert abs(g.balance_residual) <= BOOKS_TOL * g.stride_energy
        assert abs(g.actuator_work_flight) > 1e-3     # J: the profiles did work
    assert abs(r.balance_residual()).max() <= BOOKS_TOL * sum(g.stride_energy for g in r.gaits)


def test_guard_rates_include_the_explicit_time_derivative():
    """In stick the tangential force, and so the cone guards, depend on τ(t): their rates
    (the Newton steps of the event location) carry ∂/∂t, as finite differences along a
    shot show for a steep feed-forward piece (whose share of the rate is large)."""
    dae = dm_structures(S.SimOptions()).structures["stick"]
    values = dict.fromkeys(PARAM_NAMES, 0.0)
    values.update(zip(PARAM_NAMES[:8], TABLE4_ROBOT.vector(), strict=True))
    values.update(tau_c=-0.5, t_ff=0.1, tau_max=100.0, k_g=SOFT.k_g, b_g=SOFT.b_g, n=SOFT.n,
                  lam=1.0, mu_c=0.6, mu_s=0.7, v_stick=1e-4, x_a=-1.0, x_b=1.0, y_fall=-1.0)
    x, t, h = np.array([0.29, 0.05, 0.0, -2e-3, -0.5, -1.0, 0.0, -0.2]), 0.1, 1e-6
    rates = {}
    for slope in (0.0, 400.0):                     # Nm/s
        p = np.array([values[n] if n != "ff_1" else slope for n in PARAM_NAMES])
        z = dae.consistent_z(x, p, t)
        y = dae.outputs(x, z, p, t)
        one, two = (dae.shot(x, z, p, k * h, t)[3] for k in (1, 2))
        for guard in ("g_cone_p", "g_cone_m"):
            g = OUT[guard]
            rates[guard, slope] = y[dae.rates[g]]
            # forward differences over h and 2 h, extrapolated (error ~h²)
            derivative = (4.0 * one[g] - two[g] - 3.0 * y[g]) / (2.0 * h)
            assert y[dae.rates[g]] == pytest.approx(derivative, rel=1e-5)
    for guard in ("g_cone_p", "g_cone_m"):
        assert abs(rates[guard, 400.0] - rates[guard, 0.0]) > 1e-2 * abs(rates[guard, 0.0])


def test_the_simple_model_refuses_programs_that_vary_in_time():
    program = TorqueProgram(gamma_td=0.1, stance_torque_ff=PP.constant(0.2))
    with pytest.raises(ValueError, match=r"stance_torque_ff .* Detailed Model"):
        S.simulate(FIG2_ROBOT, RIGID, ProgramController(program),
                   S.flight_state(FIG2_ROBOT, 0.33, 0.8), 0.5, TARGETS)


def test_an_open_loop_torque_overrides_the_profiles():
    """The commanded torque sets τ in every mode: the samples are its values."""
    from monopod.controllers.pd import OpenLoopController

    class Replay(OpenLoopController):
        def initial_program(self, targets):
            return TorqueProgram(gamma_td=0.0, kp=0.0, kd=0.0,
                                 flight_torque_ff=PP.linear([0.0, 0.05], [3.0, -3.0]))

    r = S.simulate(TABLE4_ROBOT, SOFT, Replay([0.0, 0.02], [1.0, -0.5]),
                   S.flight_state(TABLE4_ROBOT, 0.40, 0.2), 0.04, TARGETS)
    assert np.all(r.mode == MODE_CODE["flight"])
    assert set(np.round(r.tau, 12)) <= {1.0, -0.5}
