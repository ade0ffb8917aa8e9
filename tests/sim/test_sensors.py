"""The sensor model (monopod.sim.sensors): noise on what the controller is told, never on
the physics. Zero noise is the truth bit for bit; a controller that ignores its measurements
runs the same trajectory with noise; replaying a noisy run's programs without noise gives
the same trajectory; the books close; errors are seeded and scale with σ."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from monopod import sim as S
from monopod.controllers import make_controller
from monopod.controllers.base import Controller, StanceMeasurement, Targets
from monopod.params import SOFT, TABLE4_ROBOT
from monopod.sim.sensors import ENERGY_FIELDS, SensorModel, SensorNoise

TARGETS = Targets(0.34, 0.8)
NOISE = SensorNoise.from_degrees(length_m=1e-3, speed_mps=0.01, angle_deg=0.2, seed=7)
BOOKS_TOL = 1e-6          # of the stride energy, as tests/sim/test_energy_books.py
SERIES = ("t", "q", "qdot", "tau", "mode")


def _run(controller, noise, duration=1.5, **options):
    initial = S.flight_state(TABLE4_ROBOT, TARGETS.h_des, TARGETS.xdot_des)
    return S.simulate(TABLE4_ROBOT, SOFT, controller, initial, duration, TARGETS,
                      options=S.SimOptions(sensor_noise=noise, **options))


def _same(a, b) -> None:
    for name in SERIES:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert [dataclasses.astuple(g) for g in a.gaits] == [dataclasses.astuple(g) for g in b.gaits]


class Spy(Controller):
    """Wraps a controller; keeps every measurement it is told and every program it returns."""

    def __init__(self, inner: Controller):
        self.inner, self.seen, self.programs = inner, [], []
        self.name = getattr(inner, "name", "spy")

    def initial_program(self, targets):
        return self.inner.initial_program(targets)

    def on_foot_off(self, m, targets):
        self.seen.append(m)
        program = self.inner.on_foot_off(m, targets)
        self.programs.append(program)
        return program


class Replay(Controller):
    """Returns a recorded run's programs in order, whatever it is told."""

    name = "replay"

    def __init__(self, first, programs):
        self.first, self.programs = first, list(programs)

    def initial_program(self, targets):
        return self.first

    def on_foot_off(self, m, targets):
        return self.programs.pop(0)


def _robust():
    return make_controller("xmp2_robust", TABLE4_ROBOT, TARGETS)


def test_zero_noise_is_bit_identical_to_no_noise():
    truth = _run(_robust(), None)
    _same(_run(_robust(), SensorNoise(seed=123)), truth)
    assert len(truth.gaits) >= 4


def test_noise_reaches_the_controller_and_a_seed_repeats_it():
    a, b, c = (Spy(_robust()) for _ in range(3))
    run_a = _run(a, NOISE)
    _same(_run(b, NOISE), run_a)
    _run(c, dataclasses.replace(NOISE, seed=8))
    assert any(not np.array_equal(x.q_lo, y.q_lo) for x, y in zip(a.seen, c.seen, strict=False))
    assert not np.array_equal(run_a.q, _run(_robust(), None).q)   # the controller reacted


def test_noise_leaves_the_physics_of_a_controller_that_ignores_it():
    """pd's programs do not depend on what it measures: the noisy run is the true one, and
    what it was told differs from the truth only where a σ applies."""
    pd = dict(gamma_td=0.1, stance_torque=0.5)
    honest = Spy(make_controller("pd", TABLE4_ROBOT, TARGETS, **pd))
    noisy = Spy(make_controller("pd", TABLE4_ROBOT, TARGETS, **pd))
    _same(_run(noisy, NOISE), _run(honest, None))
    assert len(honest.seen) == len(noisy.seen) >= 3
    for true, told in zip(honest.seen, noisy.seen, strict=True):
        for name in ("t_prev_lo", "t_td", "t_lo", "slip_duration", *ENERGY_FIELDS):
            assert getattr(told, name) == getattr(true, name), name   # σ 0: exact
        for name in ("q_td", "qdot_td", "q_lo", "qdot_lo", "body_pos_lo", "body_vel_lo"):
            assert not np.array_equal(getattr(told, name), getattr(true, name)), name
        assert told.qdot_lo[1] == true.qdot_lo[1]            # the leg's rate: σ 0
        sigma = np.array([1e-3, math.radians(0.2), 1e-3, 1e-3])
        assert np.all(np.abs(told.q_lo - true.q_lo) < 6 * sigma)
        assert np.all(np.abs(told.body_vel_lo - true.body_vel_lo) < 6 * 0.01)


def test_replaying_a_noisy_runs_programs_without_noise_gives_the_same_run():
    spy = Spy(_robust())
    noisy = _run(spy, NOISE)
    replay = Replay(_robust().initial_program(TARGETS), spy.programs)
    _same(_run(replay, None), noisy)


def test_the_books_still_close_under_noise():
    run = _run(_robust(), NOISE, duration=1.2, rtol=1e-8, atol=1e-10)
    assert len(run.gaits) >= 3
    for g in run.gaits:
        assert abs(g.balance_residual) <= BOOKS_TOL * g.stride_energy


def _measurement(t_td: float = 0.1, t_lo: float = 0.2) -> StanceMeasurement:
    return StanceMeasurement(
        t_prev_lo=0.0, t_td=t_td, t_lo=t_lo, q_td=np.array([0.3, 0.1, 0.05, 0.0]),
        qdot_td=np.array([-0.5, -1.0, 0.0, 0.0]), q_lo=np.array([0.29, -0.1, 0.05, -0.01]),
        qdot_lo=np.array([0.4, -2.0, 0.0, 0.1]), body_pos_lo=np.array([0.1, 0.28]),
        body_vel_lo=np.array([0.8, 0.6]), y_body_min=0.25,
        **dict.fromkeys(ENERGY_FIELDS, 0.5), slip_duration=0.0)


def test_one_touchdown_is_read_once():
    """A rejected foot-off and the liftoff after it see the same touchdown errors."""
    model = SensorModel(NOISE)
    first, again = model.measure(_measurement()), model.measure(_measurement(t_lo=0.25))
    np.testing.assert_array_equal(first.q_td, again.q_td)
    assert not np.array_equal(first.q_lo, again.q_lo)
    later = model.measure(_measurement(t_td=0.5, t_lo=0.6))
    assert not np.array_equal(later.q_td, first.q_td)


SIGMA = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(sigmas=st.tuples(*[SIGMA] * 5), seed=st.integers(0, 2**63 - 1),
       scale=st.floats(0.5, 4.0))
def test_errors_are_sigma_times_one_seeded_stream(sigmas, seed, scale):
    """Per quantity the error is σ z with z from the seed's stream (the same z whatever the
    σ's); a σ of 0 leaves its quantities bit for bit."""
    noise = SensorNoise(**dict(zip(SensorNoise.SIGMAS, sigmas, strict=True)), seed=seed)
    scaled = SensorNoise(**{k: scale * v for k, v in zip(SensorNoise.SIGMAS, sigmas, strict=True)},
                         seed=seed)
    truth = _measurement()
    a, b = SensorModel(noise).measure(truth), SensorModel(scaled).measure(truth)
    length, speed, angle, rate, energy = sigmas
    q_sigma = np.array([length, angle, length, length])
    qdot_sigma = np.array([speed, rate, speed, speed])
    for name, sigma in (("q_td", q_sigma), ("q_lo", q_sigma), ("qdot_td", qdot_sigma),
                        ("qdot_lo", qdot_sigma), ("body_pos_lo", np.full(2, length)),
                        ("body_vel_lo", np.full(2, speed))):
        true, told, told_scaled = getattr(truth, name), getattr(a, name), getattr(b, name)
        np.testing.assert_array_equal(told[sigma == 0], true[sigma == 0])
        np.testing.assert_allclose(told_scaled - true, scale * (told - true), rtol=1e-6,
                                   atol=1e-12)
    for name in ENERGY_FIELDS:
        if energy == 0.0:
            assert getattr(a, name) == getattr(truth, name)
    assert SensorModel(noise).measure(truth).q_lo.tolist() == a.q_lo.tolist()   # seeded


@pytest.mark.parametrize("field, value", [("length_m", -1e-3), ("speed_mps", math.nan),
                                          ("angle_rad", "0.1"), ("seed", -1), ("seed", 1.5)])
def test_bad_sensor_noise_is_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"SensorNoise.{field}"):
        SensorNoise(**{field: value})


def test_sim_options_take_a_sensor_noise_only():
    with pytest.raises(ValueError, match=r"SimOptions\.sensor_noise"):
        S.SimOptions(sensor_noise={"length_m": 1e-3})
    assert SensorNoise.from_degrees(angle_deg=180.0).angle_rad == pytest.approx(math.pi)
    assert SensorNoise().model() is None and NOISE.model() is not None
