"""Initial guesses without a controller, the routes of solve_stride, failures, and the
verdict on x-MP-II's reference stride."""
import dataclasses
import math

import numpy as np
import pytest

from monopod import cli, ocp
from monopod.ocp.guesses import NEAR_SPEED_MPS, STEADY_APEX_M
from monopod.params import MODERATE, SOFT, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
SMALL = ocp.OcpSettings(elements=(10, 6, 6, 10))


def test_slip_guess_is_a_symmetric_spring_mass_stride():
    """The conservative spring-mass stride found by bisection is symmetric: both flights
    last the same, compression and restitution too, and the stance lasts a little longer
    than half the spring-mass period π√(m/k) (gravity pre-loads the spring)."""
    g = ocp.slip_guess(ROBOT, SOFT, 0.33, 0.8)
    t_down, t_comp, t_rest, t_up = g.durations
    assert t_up == pytest.approx(t_down, rel=2e-3)
    assert t_comp == pytest.approx(t_rest, rel=0.05)
    mass = ROBOT.M + ROBOT.m_l
    assert 1.0 < (t_comp + t_rest) / (math.pi * math.sqrt(mass / ROBOT.k)) < 1.25
    # apex at the set point, leg at rest length in flight, the foot stuck in stance
    assert g.q[0, 3] + ROBOT.L * math.cos(g.q[0, 1]) == pytest.approx(0.33, abs=1e-9)
    stance = (g.t > t_down + 1e-9) & (g.t < t_down + t_comp + t_rest - 1e-9)
    assert np.ptp(g.q[stance, 2]) == 0.0 and np.all(g.q[stance, 3] < 0)
    assert g.source == "slip"


@pytest.fixture(scope="module")
def crude_soft():
    """The crude-guess route on soft ground at (0.33 m, 0.8 m/s)."""
    return ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude")


def test_crude_guess_solves_on_soft_ground(crude_soft):
    s = crude_soft
    assert s.status == "Solve_Succeeded" and s.guess_source == "slip"
    assert s.resimulation_defect < 1e-3
    # the same optimum as from x-MP-II's stride (0.6630 N²m²s held to the mean speed)
    warm = ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="xmp2")
    assert s.cost == pytest.approx(warm.cost, rel=1e-6)


def test_warm_start_from_a_solution_and_from_a_file(crude_soft, tmp_path):
    path = tmp_path / "stride.npz"
    crude_soft.save(path)
    again = ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess=path)
    assert again.guess_source == f"file:{path}"
    assert again.cost == pytest.approx(crude_soft.cost, rel=1e-6)
    nearby = ocp.solve_stride(ROBOT, MODERATE, 0.33, 0.8, objective="effort", guess=crude_soft)
    assert nearby.guess_source == "solution" and nearby.status == "Solve_Succeeded"


def test_continuation_reaches_the_direct_optimum():
    """From the SLIP stride on stiff, frictional ground down to soft ground in two steps:
    the same optimum as the direct solve (on a small mesh)."""
    terrains = ocp.continuation_terrains(SOFT, steps=2)
    assert terrains[0].k_g == 400_000.0 and terrains[0].mu_s == 1.0 and terrains[-1] is SOFT
    direct = ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude",
                              settings=SMALL)
    stepped = ocp.solve_by_continuation(ocp.StrideProblem(ROBOT, SOFT, 0.33, 0.8, settings=SMALL),
                                        steps=2)
    assert stepped.guess_source == "slip+continuation"
    assert stepped.cost == pytest.approx(direct.cost, rel=1e-6)


def test_a_failed_solve_raises_with_ipopt_status_and_every_route():
    with pytest.raises(ocp.OcpFailed) as info:
        ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude",
                         settings=ocp.OcpSettings(elements=(10, 6, 6, 10), max_iter=3))
    err = info.value
    assert err.status == "Maximum_Iterations_Exceeded"
    assert "slip: Maximum_Iterations_Exceeded" in str(err)
    assert "continuation: Maximum_Iterations_Exceeded" in str(err)


@pytest.mark.parametrize("guess", ["warm", "missing.npz", 3])
def test_bad_guess_names_the_parameter(guess):
    with pytest.raises(ValueError, match="guess"):
        ocp.solve_stride(ROBOT, SOFT, 0.33, 0.8, objective="effort", guess=guess,
                         resimulate_check=False)


@pytest.fixture(scope="module")
def soft_reference():
    return ocp.xmp2_stride(ROBOT, SOFT, 0.33, 0.8)


def test_xmp2_verdicts(soft_reference):
    ref = soft_reference
    assert ref.verdict(0.33, 0.8) == "comparable"
    # the same steady stride judged against a set point it does not reach
    assert ref.verdict(0.33, ref.mean_speed + 2 * NEAR_SPEED_MPS) == "beyond"
    assert ref.verdict(0.33, ref.apex_speed + 2 * NEAR_SPEED_MPS, "apex") == "beyond"


def test_the_reference_is_judged_by_the_speed_the_optimum_holds(soft_reference):
    """By default by its mean speed (the body's apex-to-apex distance over the period, as
    the default optimum is held); with speed 'apex' by its apex speed: a set point just
    within NEAR_SPEED_MPS of the one and beyond it of the other tells them apart."""
    ref = soft_reference
    r = ref.body_pos
    assert ref.mean_speed == pytest.approx((r[-1, 0] - r[0, 0]) / (ref.t[-1] - ref.t[0]),
                                           rel=1e-12)
    gap = ref.apex_speed - ref.mean_speed
    assert abs(gap) > 1e-3          # the leg swings through the apex
    xdot = 0.5 * (ref.apex_speed + ref.mean_speed) - math.copysign(NEAR_SPEED_MPS, gap)
    assert ref.verdict(0.33, xdot) == "comparable"
    assert ref.verdict(0.33, xdot, "apex") == "beyond"
    assert "mean speed" in ref.describe(0.33, xdot) and "apex speed" in ref.describe(0.33, xdot)
    drifting = ref.apexes.copy()
    drifting[-2, 1] += 3 * STEADY_APEX_M
    assert dataclasses.replace(ref, apexes=drifting).verdict(0.33, 0.8) == "not_settled"
    # x-MP-II at (0.35 m, 0.3 m/s) on soft ground falls after about a second
    fallen = ocp.xmp2_stride(ROBOT, SOFT, 0.35, 0.3)
    assert fallen.verdict(0.35, 0.3) == "fell"
    assert "no comparison" in fallen.describe(0.35, 0.3)


def test_optimize_command_exits_4_on_failure_and_prints_status(monkeypatch, capsys):
    def no_reference(*args, **kwargs):
        raise ocp.WarmStartError("x-MP-II fell")

    def failing(*args, **kwargs):
        raise ocp.OcpFailed("every route failed", "Infeasible_Problem_Detected", 12, 0.5)

    monkeypatch.setattr(ocp, "xmp2_stride", no_reference)
    monkeypatch.setattr(ocp, "solve_stride", failing)
    assert cli.main(["optimize", "--guess", "crude"]) == 4
    assert "Infeasible_Problem_Detected" in capsys.readouterr().out
    assert cli.main(["optimize", "--guess", "xmp2"]) == 4
    with pytest.raises(SystemExit) as exc:
        cli.main(["optimize", "--guess", "nowhere.npz"])
    assert exc.value.code == 2
