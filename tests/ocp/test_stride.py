"""The periodic-stride OCP: transcription vs simulator, a solve and its open-loop
re-simulation, failures reported as failures, bad input."""
import copy
import math

import numpy as np
import pytest

from monopod import ocp
from monopod.controllers.base import Targets
from monopod.controllers.pd import OpenLoopController
from monopod.params import RIGID, SOFT, TABLE4_ROBOT
from monopod.sim import DMState, SimOptions, simulate

ROBOT = TABLE4_ROBOT
FLIGHT_T = 0.06  # s, stays in flight from the initial state below


@pytest.fixture(scope="module")
def soft_reference():
    """x-MP-II's steady stride on soft ground at (0.33 m, 0.8 m/s): the warm start."""
    return ocp.xmp2_stride(ROBOT, SOFT, 0.33, 0.8)


def _flight_defects(n_elements: int, ocp_robot=ROBOT) -> tuple[float, float]:
    """Max scaled (dynamics, kinematics) collocation defects of the flight_down phase on a
    trajectory integrated by the simulator under a piecewise-constant torque whose
    steps coincide with the mesh's elements."""
    q0 = (0.295, 0.1, 0.295 * math.sin(0.1), 0.36 - 0.295 * math.cos(0.1))
    initial = DMState(q0, (0.3, -1.0, 0.8, 0.2))  # leg oscillating and swinging
    knots = np.arange(n_elements) * FLIGHT_T / n_elements
    torque = 2.0 * np.sin(0.7 * np.arange(n_elements))
    sim = simulate(ROBOT, SOFT, OpenLoopController(knots, torque), initial, FLIGHT_T,
                   Targets(0.33, 0.8), options=SimOptions(dt_flight=1e-5))
    assert [e.kind for e in sim.events].count("touchdown") == 0
    # the other phases are irrelevant here: hold the last state for them
    t = np.append(sim.t, FLIGHT_T + 0.14)
    guess = ocp.StrideGuess(durations=np.array([FLIGHT_T, 0.02, 0.02, 0.1]), t=t,
                            q=np.vstack([sim.q, sim.q[-1]]),
                            qdot=np.vstack([sim.qdot, sim.qdot[-1]]), tau=np.append(sim.tau, 0.0),
                            F_t=np.append(sim.F_t, 0.0), y_e=0.0, source="simulated")
    nlp = ocp.DirectCollocation(ocp.StrideProblem(ocp_robot, SOFT, 0.33, 0.8, objective="effort",
                                                  settings=ocp.OcpSettings(elements=(n_elements, 2,
                                                                                     2, 2))))
    dynamics, kinematics = nlp.defects_at_guess(guess)["flight_down"]
    return float(np.max(np.abs(dynamics))), float(np.max(np.abs(kinematics)))


def test_transcription_defects_vanish_on_a_simulated_trajectory():
    coarse, mid, fine = (_flight_defects(n) for n in (10, 20, 40))
    # the collocation defects of an exact trajectory converge to zero with the mesh ...
    assert mid[0] < coarse[0] / 4 and fine[0] < mid[0] / 4
    assert mid[1] < coarse[1] / 8 and fine[1] < mid[1] / 8
    assert fine[0] < 1e-2 and fine[1] < 1e-4
    # ... and a model that differs from the simulator's is visible far above that level
    assert _flight_defects(40, ROBOT.with_(k=11_000.0))[0] > 10 * fine[0]
    assert _flight_defects(40, ROBOT.with_(m_l=0.45))[0] > 10 * fine[0]


@pytest.fixture(scope="module")
def soft_effort(soft_reference):
    """The minimum-effort stride on soft ground from the x-MP-II warm start."""
    return ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess=soft_reference.guess)


def test_solve_on_soft_ground_and_resimulate(soft_reference, soft_effort):
    s = soft_effort
    assert s.status == "Solve_Succeeded"
    # re-simulating the optimal torque open-loop lands on the optimiser's end state
    assert s.resimulation_defect < 1e-3
    events = s.resimulation_detail["events"]
    assert events["touchdown"] == 1 and events["foot_off"] == 1
    # the constraints hold on the returned trajectory: torque limit, friction cone
    assert s.peak_torque <= ROBOT.tau_max + 1e-6
    stance = np.isfinite(s.F_t) & (s.F_g > 0)
    assert np.all(np.abs(s.F_t[stance]) <= SOFT.mu_s * s.F_g[stance] + 1e-6)
    # periodic: the end state is the start state shifted by the stride length
    keep = [0, 1, 3]
    assert np.allclose(s.q[-1, keep], s.q[0, keep], atol=1e-8)
    assert np.allclose(s.qdot[-1], s.qdot[0], atol=1e-8)
    assert s.stride_length > 0
    # effort of the piecewise-constant torque, by hand from the profile
    widths = np.diff(np.append(s.torque_t, s.period))
    assert s.effort == pytest.approx(float(np.sum(widths * s.torque ** 2)), rel=1e-9)
    # the optimum does better than x-MP-II under its own objective
    assert s.cost < soft_reference.effort


def test_model_mismatch_fails_the_resimulation_check(soft_effort):
    """The default tolerance (1e-2) passes the transcription's error (1.6e-4 on this mesh)
    but not a simulator whose leg spring is 10 % stiffer than the OCP's (defect ~4e-2)."""
    tol = ocp.OcpSettings().max_resimulation_defect
    ocp.check_resimulation(soft_effort, ROBOT, SOFT, tolerance=tol)   # the same model: passes
    assert soft_effort.resimulation_defect < tol / 10
    with pytest.raises(ocp.ResimulationFailed) as info:
        ocp.check_resimulation(copy.copy(soft_effort), ROBOT.with_(k=1.1 * ROBOT.k), SOFT,
                               tolerance=tol)
    err = info.value
    assert err.defect > 2 * tol and err.tolerance == tol
    assert err.events["touchdown"] == 1


def test_defect_above_tolerance_is_reported_as_failed(soft_reference):
    """IPOPT succeeds on the coarse mesh, whose replay misses by ~5e-3: with the tolerance
    at 1e-3 the solve raises (an OcpFailed), and returns nothing."""
    with pytest.raises(ocp.ResimulationFailed) as info:
        ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess=soft_reference.guess,
                         settings=ocp.OcpSettings(elements=(10, 6, 6, 10),
                                                  max_resimulation_defect=1e-3))
    err = info.value
    assert isinstance(err, ocp.OcpFailed) and err.status not in ocp.SUCCESS_STATUSES
    assert err.partial.status in ocp.SUCCESS_STATUSES            # IPOPT itself succeeded
    assert err.defect == err.partial.resimulation_defect > 1e-3
    assert err.iterations > 0 and err.solve_time_s > 0


def test_positive_work_slack_is_tight(soft_reference):
    nlp = ocp.DirectCollocation(ocp.StrideProblem(ROBOT, SOFT, 0.33, 0.8, objective="positive_work",
                                                  settings=ocp.OcpSettings(elements=(10, 6, 6,
                                                                                     10))))
    s = nlp.solve(soft_reference.guess)
    slack_integral = float(nlp.opti.value(nlp.slack_cost_expr))
    # the epigraph slack equals max(τγ̇, 0) at the optimum (no complementarity needed)
    assert slack_integral == pytest.approx(s.positive_work, rel=1e-4, abs=1e-6)


def test_tiny_torque_limit_is_reported_as_failed(soft_reference):
    weak = ROBOT.with_(tau_max=0.05)
    with pytest.raises(ocp.OcpFailed) as info:
        ocp.solve_stride(weak, SOFT, 0.33, 0.8, objective="effort", guess=soft_reference.guess,
                         settings=ocp.OcpSettings(elements=(10, 6, 6, 10), max_iter=300))
    err = info.value
    assert err.status not in ocp.SUCCESS_STATUSES
    assert err.iterations > 0 and err.solve_time_s > 0
    assert err.partial is not None  # the last iterate is kept for inspection


@pytest.mark.parametrize("kwargs, name", [
    ({"h_des": 0.2}, "h_des"),
    ({"h_des": float("nan")}, "h_des"),
    ({"xdot_des": -1.0}, "xdot_des"),
    ({"objective": "speed"}, "objective"),
    ({"terrain": RIGID}, "terrain"),
    ({"robot": "monopod"}, "robot"),
    ({"guess": "warm"}, "guess"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    args = {"robot": ROBOT, "terrain": SOFT, "h_des": 0.33, "xdot_des": 0.8,
            "objective": "effort", "guess": "crude"}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        ocp.solve_stride(**args, resimulate_check=False,
                         settings=ocp.OcpSettings(elements=(2, 2, 2, 2), max_iter=1))


def test_bad_settings_name_the_parameter():
    with pytest.raises(ValueError, match="elements"):
        ocp.OcpSettings(elements=(10, 0, 6, 10))
    with pytest.raises(ValueError, match="degree"):
        ocp.OcpSettings(degree=0)
    with pytest.raises(ValueError, match="max_resimulation_defect"):
        ocp.OcpSettings(max_resimulation_defect=0.0)
