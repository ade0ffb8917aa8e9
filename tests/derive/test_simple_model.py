"""Simple Model physics: stance power balance, flight is ballistic, the pinned foot is a
revolute joint (the leg force is along the leg apart from the torque term)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from monopod import functions
from monopod.params import FIG2_ROBOT as FIG2


def _stance_point(rng):
    x_ft = rng.uniform(-0.1, 0.1)
    l, gamma = rng.uniform(0.22, 0.3), rng.uniform(-0.4, 0.4)
    state = np.array([x_ft - l * np.sin(gamma), l * np.cos(gamma), *rng.normal(size=2)])
    return state, x_ft, l, gamma


def test_stance_power_balance():
    """dE/dt = −b l̇² + τ γ̇ along the stance dynamics."""
    stance, energy = functions.load("sm_stance"), functions.load("sm_energy")
    p = ca.DM(FIG2.vector())
    s, x_ft, tau = ca.MX.sym("s", 4), ca.MX.sym("x_ft"), ca.MX.sym("tau")
    k, u = energy(s, x_ft, p)
    f = stance(s, x_ft, tau, p)
    power = ca.Function("power", [s, x_ft, tau], [ca.jtimes(k + u, s, f)])
    rng = np.random.default_rng(4)
    for _ in range(10):
        state, foot, l, _gamma = _stance_point(rng)
        torque = rng.uniform(-4, 4)
        dx, dy = state[0] - foot, state[1]
        l_dot = (dx * state[2] + dy * state[3]) / l
        gamma_dot = (-dy * state[2] + dx * state[3]) / l**2  # γ = atan2(x_ft − x, y)
        expected = -FIG2.b * l_dot**2 + torque * gamma_dot
        assert float(power(state, foot, torque)) == pytest.approx(expected, rel=1e-10, abs=1e-10)


def test_flight_is_ballistic():
    flight = functions.load("sm_flight")
    sd = flight([0.1, 0.35, 0.8, -0.2], FIG2.vector()).full().ravel()
    assert np.array_equal(sd, [0.8, -0.2, 0.0, -FIG2.g])


def test_no_torque_force_is_along_the_leg():
    """With τ = 0 the body acceleration is parallel to the leg (a revolute foot joint)."""
    stance = functions.load("sm_stance")
    rng = np.random.default_rng(5)
    for _ in range(10):
        state, foot, l, _gamma = _stance_point(rng)
        # the body's acceleration plus gravity: the force of the leg alone, per unit mass
        acc = stance(state, foot, 0.0, FIG2.vector()).full().ravel()[2:] + np.array([0.0, FIG2.g])
        leg = np.array([state[0] - foot, state[1]]) / l
        assert abs(acc[0] * leg[1] - acc[1] * leg[0]) < 1e-9 * (1 + np.abs(acc).max())
