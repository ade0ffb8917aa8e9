"""A failed solve says why (infeasible with the starts that showed it, iteration limit,
budget), which routes it tried (named as stride.ROUTES names them), and where a stride exists
nearby; the budget of route 'auto' is counted in IPOPT iterations, not seconds."""
import math

import pytest

from monopod import ocp
from monopod.ocp import stride
from monopod.ocp.feasibility import Envelope
from monopod.ocp.nearest import nearest_strides, scan_candidates
from monopod.ocp.solution import FAILURE_CAUSES, NOT_TRIED
from monopod.params import MODERATE, SOFT, TABLE4_ROBOT, make_terrain

SMALL = {"elements": (10, 6, 6, 10)}


def _failure(robot=TABLE4_ROBOT, **kwargs) -> ocp.OcpFailed:
    with pytest.raises(ocp.OcpFailed) as info:
        ocp.solve_stride(robot, SOFT, 0.33, 0.8, objective="effort", **kwargs)
    return info.value


def test_a_tiny_torque_limit_is_infeasible_with_the_starts_that_show_it():
    err = _failure(TABLE4_ROBOT.with_(tau_max=0.05), guess="crude",
                   settings=ocp.OcpSettings(max_iter=300, **SMALL))
    assert err.cause == "infeasible"
    assert [a.route for a in err.attempts] == ["slip", "continuation"]
    assert all(a.outcome == "Infeasible_Problem_Detected" for a in err.attempts)
    assert all(0 < a.iterations < 300 for a in err.attempts)
    text = err.explanation()
    assert text.startswith(FAILURE_CAUSES["infeasible"])
    assert "locally infeasible from the start of slip" in text


def test_an_iteration_limit_is_named_with_each_routes_iterations():
    err = _failure(guess="crude", settings=ocp.OcpSettings(max_iter=3, **SMALL))
    assert err.cause == "iteration_limit"
    # each route's first solve stops at the limit: 3 iterations each
    assert [(a.route, a.outcome, a.iterations) for a in err.attempts] == [
        ("slip", "Maximum_Iterations_Exceeded", 3),
        ("continuation", "Maximum_Iterations_Exceeded", 3)]
    assert "iteration limit reached by slip (3 iterations)" in err.explanation()


def test_a_spent_budget_leaves_the_later_routes_untried():
    err = _failure(guess="auto", settings=ocp.OcpSettings(max_iter=3, **SMALL),
                   max_iterations=5)
    assert err.cause == "budget"
    outcomes = [(a.route, a.outcome) for a in err.attempts]
    # 3 + 3 iterations spent after two routes: more than the budget of 5
    assert outcomes == [("slip", "Maximum_Iterations_Exceeded"),
                        ("xmp2", "Maximum_Iterations_Exceeded"),
                        ("held_gait", NOT_TRIED), ("continuation", NOT_TRIED)]
    assert "budget of 5 IPOPT iterations" in str(err)
    assert "not tried: held_gait, continuation" in err.explanation()


def test_every_route_a_failure_names_is_in_the_registry():
    err = _failure(guess="auto", settings=ocp.OcpSettings(max_iter=3, **SMALL),
                   max_iterations=5)
    assert {a.route for a in err.attempts} <= set(stride.ROUTES)
    assert set(stride.AUTO_ROUTES) <= set(stride.ROUTES)
    assert set(stride.CRUDE_ROUTES) <= set(stride.AUTO_ROUTES)


def test_the_auto_budget_is_in_iterations_and_never_in_seconds(monkeypatch):
    seen = {}

    def capture(routes, budget):
        seen["budget"], seen["routes"] = budget, [name for name, _ in routes]
        raise ocp.OcpFailed("captured", "captured", 0, 0.0)

    monkeypatch.setattr(stride, "_first_success", capture)
    with pytest.raises(ocp.OcpFailed):
        ocp.solve_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, objective="effort")
    assert seen["budget"].iterations == stride.AUTO_BUDGET_ITERATIONS == 600
    assert math.isinf(seen["budget"].seconds)
    assert seen["routes"] == ["slip", "xmp2", "held_gait", "continuation"]
    # each solve's limit is its iteration count; the wall time is only the default backstop
    assert stride.AUTO_ROUTE_SETTINGS.max_iter == 300
    assert stride.AUTO_ROUTE_SETTINGS.max_wall_time_s == ocp.OcpSettings().max_wall_time_s
    with pytest.raises(ocp.OcpFailed):
        ocp.solve_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, objective="effort", max_iterations=42)
    assert seen["budget"].iterations == 42


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_a_budget_below_one_iteration_is_refused(bad):
    with pytest.raises(ValueError, match="max_iterations"):
        ocp.solve_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, objective="effort", max_iterations=bad)


def _node(k_g, h_des, low, high):
    runs = [] if low is None else [[low, high]]
    return {"k_g": k_g, "max_lambda": 1.0, "h_des": h_des, "mu_s": MODERATE.mu_s,
            "mu_c": MODERATE.mu_c, "c_a": MODERATE.c_a, "n": MODERATE.n,
            "intervals_mps": runs, "intervals_no_slip_mps": runs, "speeds": []}


def test_the_envelope_names_the_nearest_speeds_with_a_stride_on_the_same_ground():
    table = Envelope([_node(5e4, 0.33, 0.2, 0.9), _node(5e4, 0.36, 0.5, 1.0),
                      _node(5e4, 0.31, None, None), _node(5e5, 0.33, 0.0, 2.0)])
    ground = make_terrain(None, kg=5e4)
    found = nearest_strides(TABLE4_ROBOT, ground, 0.33, 1.2, envelope=table)
    # at 0.33 m the fastest stride is 0.9 m/s (distance 3); at 0.36 m, 1.0 m/s (sqrt(13));
    # the node without strides and the other ground are not named
    assert [(s.h_des, s.xdot_des, s.source) for s in found] == [
        (0.33, 0.9, "envelope"), (0.36, 1.0, "envelope")]


def test_off_the_envelopes_grid_a_short_scan_solves_the_nearest_set_points():
    candidates = scan_candidates(TABLE4_ROBOT, 0.33, 0.8)
    assert candidates[:2] == [(0.33, 0.7), (0.33, 0.9)]
    assert (0.34, 0.8) in candidates and (0.32, 0.8) in candidates
    found = nearest_strides(TABLE4_ROBOT, SOFT, 0.33, 0.8, count=1,
                            envelope=Envelope([_node(5e4, 0.33, 0.2, 0.9)]))
    assert [(s.h_des, s.xdot_des, s.source) for s in found] == [(0.33, 0.7, "scan")]
    assert found[0].effort > 0


def test_the_scan_stops_when_its_budget_is_spent():
    # one iteration in all: the first candidate is solved, no later one is started
    found = nearest_strides(TABLE4_ROBOT, SOFT, 0.33, 0.8, count=3, budget_iterations=1)
    assert [(s.h_des, s.xdot_des) for s in found] == [(0.33, 0.7)]
