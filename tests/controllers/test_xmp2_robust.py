"""The robust x-MP-II: its pieces against independent references (the Newton root of (41)
against an integration of (34) by scipy, the flight prediction against the simulator's apex),
and short closed-loop runs (acceptance on a Table-3 terrain, hopping in place, the Simple
Model, the unreachable flag in the gait rows, |τ| ≤ τ_max)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from monopod import cli, studies
from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Targets, TorqueProgram
from monopod.controllers.xmp2_robust import (
    RobustParts,
    XMP2RobustController,
    newton_touchdown_angle,
)
from monopod.params import MODERATE, RIGID, SOFT, TABLE4_ROBOT, permanent_deformation
from monopod.studies import Segment, Study
from tests.helpers.measurements import measurement

ROBOT = TABLE4_ROBOT


def numeric_root(M, k, b, L, g, xdot, h_des, dt, y_apex, y_ft_lo, tau):
    """(41) by integrating (34) plus the stance torque's vertical force −τ s_γ / l of (2)
    (l = y / cos γ, γ of (10)) with scipy, from (35)-(36), against (39)-(40)."""
    def miss(gamma):
        y0 = L * math.cos(gamma)
        v0 = -math.sqrt(2 * g * (y_apex - y0))

        def rhs(t, s):
            phi = gamma - xdot * t / L
            force = -tau * math.sin(phi) * math.cos(phi) / s[0]
            return [s[1], (k * L * math.cos(phi) - M * g - b * s[1] - k * s[0] + force) / M]
        sol = solve_ivp(rhs, (0, dt), [y0, v0], rtol=1e-11, atol=1e-12)
        y_lo = y_ft_lo + L * math.cos(gamma - xdot * dt / L)
        return sol.y[1, -1] - math.sqrt(2 * g * (h_des - y_lo))
    return brentq(miss, 0.0, 0.6)


@pytest.mark.parametrize("tau, h_des, y_apex", [(0.0, 0.34, 0.33), (-2.5, 0.34, 0.33),
                                                (-3.5, 0.36, 0.35)])
def test_newton_root_of_41_matches_an_integration_of_34(tau, h_des, y_apex):
    """Without torque the root solves (34)-(41) exactly; with it, the prediction adds the
    torque's vertical work to first order, which must agree with integrating the force
    within a small fraction of the angle."""
    M, k, b, L, g, xdot = 4.0, 7000.0, 10.0, 0.3, 9.81, 0.8
    dt = math.pi * math.sqrt(M / k)
    root, _ = newton_touchdown_angle(0.1, M_eq=M, k_eq=k, b_eq=b, L=L, g=g, xdot_des=xdot,
                                     y_apex_est=y_apex, dt_stance=dt, h_des=h_des, y_ft_lo=0.0,
                                     tau_s=tau, slip_torque=0.0, slip_duration=0.0)
    exact = numeric_root(M, k, b, L, g, xdot, h_des, dt, y_apex, 0.0, tau)
    assert root == pytest.approx(exact, abs=1e-8 if tau == 0.0 else math.radians(0.1))


def test_newton_reports_no_root_instead_of_a_number():
    """An apex target below what the leg can reach: (40) has no real liftoff speed."""
    root, _ = newton_touchdown_angle(0.1, M_eq=4.0, k_eq=7000.0, b_eq=10.0, L=0.3, g=9.81,
                                     xdot_des=0.8, y_apex_est=0.33, dt_stance=0.07,
                                     h_des=0.25, y_ft_lo=0.0, tau_s=0.0, slip_torque=0.0,
                                     slip_duration=0.0)
    assert math.isnan(root)


def test_registry_entry_and_bad_options():
    assert CONTROLLERS["xmp2_robust"].cls is XMP2RobustController
    ctrl = make_controller("xmp2_robust", ROBOT, Targets(0.33, 0.8),
                           parts=RobustParts.without("exact_root"))
    assert ctrl.parts.exact_root is False and ctrl.parts.guards is True
    with pytest.raises(ValueError, match="retraction"):
        RobustParts.without("retraction")
    with pytest.raises(ValueError, match="full_energies"):   # dropped: it bought nothing
        RobustParts.without("full_energies")
    with pytest.raises(ValueError, match="guards"):
        RobustParts(guards=1)
    with pytest.raises(ValueError, match="parts"):
        XMP2RobustController(ROBOT, parts={"guards": False})
    with pytest.raises(ValueError, match="h_des"):
        XMP2RobustController(ROBOT).initial_program(Targets(0.2, 0.8))


def test_flight_prediction_matches_the_simulated_apex():
    """The apex the controller predicts at each liftoff (its correction's error signal) is
    the apex the simulator then records, to the RK4 step's accuracy."""
    run = studies.closed_loop("xmp2_robust", MODERATE, h_des=0.33, xdot_des=0.8, duration=1.2)
    ctrl = run.controller
    apexes = {round(g.t_start, 9): g for g in run.result.gaits if math.isfinite(g.apex_height)}
    checked = 0
    for lo in run.result.events_of("foot_off"):
        if not lo.info.get("liftoff"):
            continue
        gait = apexes.get(round(lo.t, 9))
        step = next((s for s in ctrl.gait_log if abs(s.t_lo - lo.t) < 1e-9), None)
        if gait is None or step is None:
            continue
        # Re-predict from the recorded liftoff state with the program handed out there.
        i = int(np.argmin(np.abs(run.result.t - lo.t)))
        m = measurement(q_lo=run.result.q[i], qdot_lo=run.result.qdot[i],
                        body_pos_lo=run.result.body_pos[i], body_vel_lo=run.result.body_vel[i])
        h, v = ctrl.predicted_apex(m, TorqueProgram(gamma_td=step.gamma_td))
        assert h == pytest.approx(gait.apex_height, abs=2e-5)
        assert v == pytest.approx(gait.apex_speed, abs=2e-4)
        checked += 1
    assert checked >= 2


def test_meets_the_tight_acceptance_on_soft_ground_after_a_step_up():
    """Fig. 10's last change, (0.33 m, 0.8 m/s) to (0.34 m, 0.8 m/s) on soft ground: apex
    < 2 mm, speed < 0.02 m/s within 8 gaits; |τ| ≤ τ_max."""
    study = Study(0.33, 0.8, (Segment("before", SOFT, 2.5, 0.33, 0.8),
                              Segment("after", SOFT, 2.5, 0.34, 0.8)))
    run = studies.run_study("xmp2_robust", study)
    e = studies.segment_errors(run)["after"]
    assert not run.fell and e["accepted"] and e["settle_gaits"] <= 8
    assert e["apex_error_m"] < 0.002 and e["speed_error_mps"] < 0.02
    assert np.max(np.abs(run.result.tau)) <= ROBOT.tau_max + 1e-12
    assert all(r["unreachable"] is False for r in run.gait_rows()
               if r["segment"] == "after")


def test_hops_in_place_without_falling():
    """ẋ_des = 0: (50)'s sweep vanishes; the guarded controller keeps hopping and never
    divides by a vanishing sweep. It drifts (it puts energy in over a sweep, which needs
    speed): the strict xfail test_hops_in_place_with_no_drift in test_robust_map.py."""
    run = studies.closed_loop("xmp2_robust", MODERATE, h_des=0.33, xdot_des=0.0, duration=3.0)
    assert not run.fell and run.error is None
    assert len(run.gait_rows()) >= 10
    assert all(abs(s.sweep) >= 0.05 - 1e-12 for s in run.controller.gait_log)
    assert all(math.isfinite(s.tau_s) for s in run.controller.gait_log)


def test_on_the_simple_model():
    """Rigid ground, the Simple Model of Fig. 2: same controller, m_l = I_l = 0."""
    run = studies.closed_loop("xmp2_robust", RIGID, h_des=0.33, xdot_des=0.8, h0=0.32,
                              xdot0=1.0, duration=3.0)
    e = studies.segment_errors(run)[RIGID.name]
    assert not run.fell and e["accepted"]
    assert e["apex_error_m"] < 0.002 and e["speed_error_mps"] < 0.02


@pytest.mark.slow
def test_shapes_an_unreachable_set_point_flags_it_and_does_not_fall():
    """Max λ = 3 moderate ground at 0.34 m, 1.0 m/s from a cold start: (47) asks for more
    than τ_max gait after gait; the controller lowers its targets, flags the gaits and keeps
    hopping; the flag reaches the gait rows. (From this cold start the speed still sags
    before it recovers: reproduction/REPORT.md, fig12 robust rows.)"""
    terrain = permanent_deformation(MODERATE, 3.0)
    study = Study(0.33, 1.0, (Segment("clay", terrain, 4.0, 0.34, 1.0),))
    run = studies.run_study("xmp2_robust", study)
    assert not run.fell and run.error is None
    flags = [r["unreachable"] for r in run.gait_rows()]
    assert any(flags)
    assert any(s.saturated for s in run.controller.gait_log)
    assert np.max(np.abs(run.result.tau)) <= ROBOT.tau_max + 1e-12


def test_it_is_the_default_of_simulate_and_demo(tmp_path, capsys):
    """`monopod simulate` without --controller runs xmp2_robust; its --json rows carry the
    unreachable flag; `make demo` runs it first."""
    args = cli.build_parser().parse_args(["simulate"])
    assert args.controller == "xmp2_robust"
    assert studies.DEMO_CONTROLLERS[0] == "xmp2_robust"
    out = tmp_path / "gaits.json"
    assert cli.main(["simulate", "--terrain", "stiff", "--duration", "0.8",
                     "--json", str(out)]) == 0
    assert "unreachable" in capsys.readouterr().out
    rows = json.loads(out.read_text())["gaits"]
    assert rows and all(set(studies.GAIT_ROW_FIELDS) == set(r) for r in rows)
    assert all(r["unreachable"] in (True, False) for r in rows)
