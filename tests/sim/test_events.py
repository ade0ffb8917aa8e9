"""Own event location (monopod.sim.events) against closed forms."""
import math

import casadi as ca
import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import SOFT, TABLE4_ROBOT, Terrain
from monopod.sim import events as ev


def _oscillator(omega, solver="idas"):
    """ẍ = −ω² x as a DAE with the acceleration algebraic; guard x (root at π/(2ω))."""
    x, z, p = ca.MX.sym("x", 2), ca.MX.sym("z", 1), ca.MX.sym("p", 1)
    alg = z[0] + p[0] ** 2 * x[0]
    outs = {"g": x[0], "v": x[1]}
    return ev.ScaledDAE("osc", x, z, p, ca.vertcat(x[1], z[0]), alg, ca.vertcat(x[1] ** 2),
                        outs, 20, 1e-11, 1e-11, rates={"g": x[0]}, solver=solver)


@pytest.mark.parametrize("solver", ev.SOLVERS)
@pytest.mark.parametrize("use_rate", [True, False])
def test_locate_matches_harmonic_root(use_rate, solver):
    omega = 7.0
    dae = _oscillator(omega, solver)
    x0, z0, p = np.array([1.0, 0.0]), np.array([-omega ** 2]), np.array([omega])
    t, X, Z, _Q, Y = dae.chunk(x0, z0, p, 0.5)
    g = Y[[0]]
    k = ev.first_crossing(g, np.array([1.0]), np.array([True]))
    assert k is not None and t[k] >= math.pi / (2 * omega) > (t[k - 1] if k else 0.0)
    ta = t[k - 1]
    ya, yb = (dae.outputs(X[:, j], Z[:, j], p) for j in (k - 1, k))   # with the rates
    found = ev.locate(lambda s: dae.shot(X[:, k - 1], Z[:, k - 1], p, s), [0], t[k] - ta,
                      ya, yb, 1e-9, rates=dae.rates if use_rate else None)
    assert abs(ta + found.t - math.pi / (2 * omega)) < 1e-9
    assert found.y[0] <= 0.0                       # the state lies past the root
    assert found.x[1] == pytest.approx(-omega, rel=1e-7)  # ẋ = −ω at the root
    assert found.shots <= 12


def test_first_crossing_only_falls():
    vals = np.array([[1.0, -1.0, 1.0], [-1.0, 1.0, -1.0]])
    assert ev.first_crossing(vals, np.array([2.0, -2.0]), np.array([True, True])) == 1
    assert ev.first_crossing(vals, np.array([2.0, -2.0]), np.array([False, True])) == 2
    assert ev.first_crossing(vals, np.array([-2.0, -2.0]), np.array([False, False])) is None


def test_dm_ballistic_touchdown_and_apex_times():
    """Leg at rest length, vertical, no torque: the DM flies as one rigid body, so the foot
    lands at t = (v0 + sqrt(v0² + 2 g y0)) / g and the body peaks at v0 / g."""
    h0, v0 = 0.36, 0.4
    ini = S.flight_state(TABLE4_ROBOT, h0, 0.3, vertical_speed=v0)
    ctrl = FixedPDController(gamma_td=0.0, kp=0.0, kd=0.0)
    r = S.simulate(TABLE4_ROBOT, SOFT, ctrl, ini, 0.5, Targets(0.35, 0.3),
                   options=S.SimOptions(max_gaits=1, rtol=1e-10, atol=1e-10))
    g = TABLE4_ROBOT.g
    y0 = h0 - TABLE4_ROBOT.L
    assert r.event_times("apex")[0] == pytest.approx(v0 / g, abs=1e-8)
    assert r.event_times("touchdown")[0] == pytest.approx(
        (v0 + math.sqrt(v0 ** 2 + 2 * g * y0)) / g, abs=1e-8)


def test_linear_spring_contact_closed_form():
    """Point mass on a linear spring ground (n = 1, no damping): touchdown, maximum
    compression and contact end against u(t) = A (1 − cos ωt) + B sin ωt."""
    m, k, h, g = 1.0, 1.0e4, 0.1, 9.81
    ground = Terrain("linear", k_g=k, c_a=0.0, n=1.0, mu_s=1.0, mu_c=1.0)
    r = S.simulate_drop(m, h, ground, 1.0, options=S.SimOptions(rtol=1e-10, atol=1e-10,
                                                        dt_contact=2e-5), g=g)
    v0, w = math.sqrt(2 * g * h), math.sqrt(k / m)
    A, B = m * g / k, v0 / w
    t_c = 2 * (math.pi - math.atan(B / A)) / w
    t_td = math.sqrt(2 * h / g)
    td, mc = r.events_of("touchdown")[0], r.events_of("max_compression")[0]
    assert td.t == pytest.approx(t_td, abs=1e-9)
    assert mc.t - td.t == pytest.approx(t_c / 2, abs=1e-9)
    assert r.event_times("foot_off")[0] - td.t == pytest.approx(t_c, abs=1e-9)
    assert mc.info["y_cmax"] == pytest.approx(A + math.hypot(A, B), rel=1e-9)
