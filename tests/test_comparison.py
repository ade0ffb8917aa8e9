"""monopod.compare: the effort-optimal stride beside closed-loop controllers at one set point.
The optimum's effort is solve_stride's, a controller's is the mean ∫τ² dt of its last
strides, and the ratio is given only where the controller holds the set point."""
import json
from pathlib import Path

import numpy as np
import pytest

from monopod import CONTROLLERS, TABLE4_ROBOT, compare, ocp
from monopod.comparison import OPTIMUM, dm_controllers
from monopod.params import SOFT
from monopod.studies import APEX_TOLERANCE_M, SPEED_TOLERANCE_MPS, TAIL_GAITS

ROOT_SUMMARY = Path(__file__).parents[1] / "reproduction" / "summary.json"


@pytest.fixture(scope="module")
def soft():
    """Soft ground at the paper's mid set point: xmp2_robust holds it, pd falls."""
    return compare(TABLE4_ROBOT, SOFT, 0.33, 0.8, controllers=("xmp2_robust", "pd"),
                   duration=3.0)


def test_the_optimum_is_the_committed_effort_optimal_stride(soft):
    committed = json.loads(ROOT_SUMMARY.read_text())
    optimal = soft.row(OPTIMUM)
    # Table 3's soft ground at (0.33 m, 0.8 m/s): reproduction/summary.json's ocp entry
    assert optimal.effort == pytest.approx(committed["ocp"]["soft"]["effort"]["optimal_cost"],
                                           rel=1e-4)
    assert optimal.peak_torque <= TABLE4_ROBOT.tau_max + 1e-9
    assert (optimal.apex_height, optimal.ratio) == (0.33, 1.0)
    # held to the mean forward speed; its apex speed is the stride's own
    assert optimal.mean_speed == pytest.approx(0.8, abs=1e-6)
    assert optimal.apex_speed == soft.solution.apex_speed
    assert optimal.held and not optimal.fell and optimal.accepted is None
    assert soft.failure is None and soft.solution.cost == optimal.effort


def test_a_controllers_effort_is_the_mean_over_its_last_strides(soft):
    run = soft.runs["xmp2_robust"]
    r = run.result
    apexes = [g.t_apex for g in r.gaits if np.isfinite(g.apex_height)][-(TAIL_GAITS + 1):]
    # the running integral of τ² read at the apexes: the strides' efforts are its steps
    running = np.concatenate([[0.0], np.cumsum(np.diff(r.t) * 0.5 * (r.tau[1:] ** 2
                                                                      + r.tau[:-1] ** 2))])
    at = [running[np.flatnonzero(r.t == t)[-1]] - running[np.flatnonzero(r.t == t)[0]]
          for t in apexes]
    assert at == pytest.approx([0.0] * len(apexes), abs=1e-12)   # no torque jump at an apex
    steps = np.diff([running[np.flatnonzero(r.t == t)[0]] for t in apexes])
    row = soft.row("xmp2_robust")
    assert row.effort == pytest.approx(float(np.mean(steps)), rel=1e-12)
    assert row.held and row.accepted and not row.fell
    assert abs(row.apex_height - 0.33) < APEX_TOLERANCE_M
    assert abs(row.mean_speed - 0.8) < SPEED_TOLERANCE_MPS   # the speed judged
    assert row.ratio == pytest.approx(row.effort / soft.row(OPTIMUM).effort, rel=1e-12)
    assert row.ratio > 1.0      # no controller beats the optimum
    assert 0 < row.peak_torque <= TABLE4_ROBOT.tau_max + 1e-9


def test_a_fallen_controller_has_no_effort_and_no_ratio(soft):
    row = soft.row("pd")
    assert row.fell and row.fell_at is not None and row.fell_at < 3.0
    assert row.effort is None and row.ratio is None and not row.held
    assert not row.accepted
    assert f"fell at {row.fell_at:.2f} s" in row.note


def test_the_table_and_the_json_carry_every_row(soft):
    lines = soft.table().splitlines()
    assert [line.split()[0] for line in lines[2:]] == [OPTIMUM, "xmp2_robust", "pd"]
    data = json.loads(json.dumps(soft.to_dict()))
    assert [r["name"] for r in data["rows"]] == [OPTIMUM, "xmp2_robust", "pd"]
    assert set(data["rows"][0]) == {"name", "effort_N2m2s", "ratio", "peak_torque_Nm",
                                    "apex_height_m", "mean_speed_mps", "apex_speed_mps",
                                    "held", "fell",
                                    "fell_at_s", "accepted", "note"}
    assert data["ocp_failed"] is False and data["ocp_status"] == "Solve_Succeeded"
    assert data["rows"][1]["ratio"] == soft.row("xmp2_robust").ratio


def test_by_default_every_controller_that_runs_on_the_detailed_model():
    assert dm_controllers(TABLE4_ROBOT, 0.33, 0.8, SOFT) == tuple(CONTROLLERS)
    # without the terrain, tracking (which must be told it) cannot be built
    assert dm_controllers(TABLE4_ROBOT, 0.33, 0.8) == tuple(n for n in CONTROLLERS
                                                             if n != "tracking")


def test_an_unknown_controller_is_refused_before_any_solve(monkeypatch):
    monkeypatch.setattr("monopod.comparison.solve_stride", None)   # never reached
    with pytest.raises(ValueError, match="controllers"):
        compare(TABLE4_ROBOT, SOFT, 0.33, 0.8, controllers=("xmp3",))


def test_a_failed_optimum_keeps_the_controllers_rows(monkeypatch):
    def failing(*args, **kwargs):
        raise ocp.OcpFailed("every route failed", "Infeasible_Problem_Detected", 12, 0.5)

    monkeypatch.setattr("monopod.comparison.solve_stride", failing)
    result = compare(TABLE4_ROBOT, SOFT, 0.33, 0.8, controllers=("xmp2_robust",),
                     duration=2.0)
    assert result.failure is not None and result.solution is None
    optimal, robust = result.rows
    assert optimal.effort is None and "Infeasible_Problem_Detected" in optimal.note
    assert robust.effort is not None and robust.ratio is None
