"""The controller maps judged by the OCP feasibility envelope: the verdict of sweep rows,
the hatched cells without a stride, the counts by verdict and their report row."""
import pandas as pd
import pytest

from monopod.ocp.feasibility import Envelope
from monopod.reproduce import map_falls, map_xmp2, runner
from monopod.sweep import plots

TERRAIN = {"mu_s": 0.6, "mu_c": 0.5, "c_a": 0.2, "n": 1.5}
NODES = [  # two nodes of a grid: one with strides between 0.2 and 0.9 m/s (no slip: from
    # 0.4), IPOPT infeasible from two starts at 1.0 m/s; one with none found
    {"k_g": 5e4, "max_lambda": 1.0, "h_des": 0.31, **TERRAIN, "allow_slip": True,
     "intervals_mps": [[0.2, 0.9]], "intervals_no_slip_mps": [[0.4, 0.9]],
     "speeds": [{"xdot_mps": 1.0, "verdict": "infeasible", "verdict_no_slip": "infeasible"},
                {"xdot_mps": 0.1, "verdict": "none_found", "verdict_no_slip": "none_found"}]},
    {"k_g": 5e5, "max_lambda": 3.0, "h_des": 0.31, **TERRAIN, "allow_slip": True,
     "intervals_mps": [], "intervals_no_slip_mps": [], "speeds": []},
]


def _rows(points):
    """Sweep-like rows (kg, max_lambda, h_des, xdot_des, terrain, status, accepted)."""
    return pd.DataFrame([{"kg": kg, "max_lambda": lam, "h_des": h, "xdot_des": v, **TERRAIN,
                          "status": status, "accepted": accepted, "controller": "c"}
                         for kg, lam, h, v, status, accepted in points])


def test_rows_get_the_envelopes_verdict():
    table = _rows([(5e4, 1.0, 0.31, 0.5, "ok", True),     # inside the node's speed range
                   (5e4, 1.0, 0.31, 0.2, "ok", True),     # its slowest stride
                   (5e4, 1.0, 0.31, 1.0, "ok", False),    # infeasible from two starts
                   (5e4, 1.0, 0.31, 0.0, "fell", False),  # slower: never solved there
                   (5e5, 3.0, 0.31, 0.5, "ok", False),    # a node without strides
                   (5e4, 2.0, 0.31, 0.5, "ok", True)])    # not a node of the grid
    verdicts = plots.envelope_verdicts(table, Envelope(NODES))
    assert verdicts == ["stride", "stride", "infeasible", "none_found", "none_found", None]


def test_the_no_slip_envelope_is_its_own_verdict():
    env = Envelope(NODES)
    assert env.verdict(5e4, 1.0, 0.31, 0.3) == "stride"
    assert env.verdict(5e4, 1.0, 0.31, 0.3, allow_slip=False) == "none_found"
    assert env.verdict(5e4, 1.0, 0.31, 1.0, allow_slip=False) == "infeasible"


def test_rows_without_the_terrain_columns_are_refused():
    table = _rows([(5e4, 1.0, 0.31, 0.5, "ok", True)]).drop(columns=["c_a"])
    with pytest.raises(ValueError, match="c_a"):
        plots.envelope_verdicts(table, Envelope(NODES))


def test_only_cells_wholly_without_a_stride_are_hatched():
    table = pd.DataFrame({"xdot_des": [0.0, 0.0, 0.5, 0.5, 1.0, 1.5, 1.5],
                          "kg": [5e4] * 7,
                          "envelope_verdict": ["none_found", "infeasible", "none_found",
                                               "stride", None, "infeasible", "infeasible"]})
    xs, ys = [0.0, 0.5, 1.0, 1.5], [5e4]
    assert plots._strideless_cells(table, "xdot_des", "kg", xs, ys) == {
        (0, 0): "none_found", (0, 3): "infeasible"}
    assert plots._strideless_cells(table.drop(columns="envelope_verdict"), "xdot_des", "kg",
                                   xs, ys) == {}


def test_a_map_with_verdicts_is_drawn(tmp_path):
    table = _rows([(5e4, 1.0, 0.31, 0.5, "ok", True), (5e4, 1.0, 0.31, 0.0, "fell", False)])
    table["speed_error_mps"] = [0.01, float("nan")]
    table["envelope_verdict"] = plots.envelope_verdicts(table, Envelope(NODES))
    out = tmp_path / "map.png"
    plots.plot_map(table, x="xdot_des", y="kg", metric="speed_error_mps", out=out)
    assert out.stat().st_size > 0


def test_the_controllers_are_counted_by_verdict():
    table = _rows([(5e4, 1.0, 0.31, v, "ok", v != 0.9) for v in (0.2, 0.4, 0.6, 0.8, 0.9)]
                  + [(5e4, 1.0, 0.31, 0.0, "ok", False), (5e4, 1.0, 0.31, 1.0, "fell", False),
                     (5e4, 2.0, 0.31, 0.5, "ok", True)])
    table["envelope_verdict"] = plots.envelope_verdicts(table, Envelope(NODES))
    counts = map_xmp2._envelope_counts(table)
    assert counts["stride"] == {"points": 5, "fell": 0, "accepted": 4, "accepted_fraction": 0.8}
    assert counts["none_found"] == {"points": 1, "fell": 0, "accepted": 0,
                                    "accepted_fraction": 0.0}
    assert counts["infeasible"]["points"] == 1 and counts["infeasible"]["fell"] == 1
    assert counts["unjudged"]["points"] == 1
    row = map_xmp2._envelope_row("c", counts)
    assert "stride 5 points: accepted 4 (80.0 %), missed 1, fell 0" in row.ours
    assert "infeasible 1 points: accepted 0 (0.0 %), missed 0, fell 1" in row.ours


def test_the_maps_run_after_the_envelope_they_read():
    order = list(runner.FIGURES)
    assert order.index("envelope") < order.index("map_xmp2") < order.index("map_xmp2_quick")


def test_without_an_envelope_table_no_row_is_judged(tmp_path, capsys):
    table = _rows([(5e4, 1.0, 0.31, 0.5, "ok", True)])
    assert map_xmp2.envelope_verdicts(table, tmp_path) == [None]
    assert "FIGS=envelope" in capsys.readouterr().out


def test_the_misses_inside_the_envelope_are_counted_by_cause():
    # inside the node's range (0.2-0.9 m/s) except the last row; errors as the map's tail means
    points = [  # (ẋ_des, status, accepted, apex error m, speed error m/s, unreachable gaits)
        (0.2, "ok", True, 0.001, 0.01, 0),      # accepted: not a miss
        (0.2, "fell", False, None, None, 2),    # fell (its flags are not counted)
        (0.3, "ok", False, 0.001, 0.08, 0),     # speed, at low ẋ_des (≤ 0.3 m/s)
        (0.5, "ok", False, 0.002, 0.06, 5),     # speed, above it; flagged
        (0.6, "ok", False, 0.012, 0.01, 5),     # height; flagged
        (0.7, "ok", False, 0.009, 0.07, None),  # both; a controller without the flag
        (0.8, "ok", False, 0.004, 0.04, 1),     # mean errors within tolerance: late; flagged
        (1.0, "ok", False, 0.02, 0.2, 5),       # outside the envelope: not counted
    ]
    table = _rows([(5e4, 1.0, 0.31, v, status, acc) for v, status, acc, *_ in points])
    table["apex_error_m"] = [p[3] for p in points]
    table["speed_error_mps"] = [p[4] for p in points]
    table["unreachable_gaits"] = pd.array([p[5] for p in points], dtype="Int64")
    table["envelope_verdict"] = plots.envelope_verdicts(table, Envelope(NODES))
    assert map_xmp2._misses(table) == {
        "points": 6, "fell": 1, "speed_low_xdot": 1, "speed_high_xdot": 1, "height": 1,
        "height_and_speed": 1, "late_or_not_every_gait": 1, "flagged_unreachable": 3,
        "flagged_unreachable_height": 1, "other": 0}


def _fall(verdict: str, saturated: bool, reached: float) -> dict:
    program = {"apex_m_mps": [0.2995, 0.23], "gamma_td_deg": 8.8,
               "gamma_at_touchdown_deg": reached, "E_m_s_J": 1.46, "torque_work_J": 0.51,
               "tau_s_Nm": -4.0, "saturated": saturated, "unreachable": False}
    return {"kg": 5e4, "max_lambda": 3.0, "h_des": 0.31, "xdot_des": 0.4,
            "envelope_verdict": verdict, "fell_at_s": 0.707, "programs": [program]}


def test_the_falls_row_counts_its_causes():
    row = map_falls.falls_row([_fall("none_found", True, -3.7), _fall("stride", False, 8.5)])
    assert row.ours.startswith("fell at 2 points")
    assert "NOT met. At 1 of the 2 points the stance torque was at its bound" in row.comment
    assert "at 1 the envelope has no stride" in row.comment
    assert "at 1 the leg touched down more than 2 deg" in row.comment
    assert "reached -3.7" in row.ours and "(saturated)" in row.ours


def test_without_a_fall_the_falls_row_is_met():
    row = map_falls.falls_row([])
    assert (row.ours, row.comment) == ("fell at 0 points", "met")


def test_the_nearest_held_stride_is_at_or_below_the_height_and_nearest_in_speed():
    higher = {**NODES[0], "h_des": 0.36, "intervals_mps": [], "intervals_no_slip_mps": []}
    envelope = Envelope([NODES[0], higher])
    row = _rows([(5e4, 1.0, 0.36, 0.0, "fell", False)]).iloc[0]
    assert map_falls._nearest_held(envelope, row) == (0.31, 0.2)     # the slowest stride
    row = _rows([(5e4, 1.0, 0.36, 1.1, "fell", False)]).iloc[0]
    assert map_falls._nearest_held(envelope, row) == (0.31, 0.9)     # the fastest
    row = _rows([(5e5, 3.0, 0.31, 0.5, "fell", False)]).iloc[0]
    assert map_falls._nearest_held(Envelope(NODES), row) is None     # no stride there


def test_the_falls_row_says_where_a_start_exists():
    found = {**_fall("none_found", True, -3.7), "start": {
        "found": True, "end_h_m": 0.31, "end_xdot_mps": 0.7, "strides": 4,
        "lowest_apex_m": 0.3004, "touchdown_leg_rate_deg_s": [-81.8, -124.1]}}
    missing = {**_fall("none_found", True, -3.7), "xdot_des": 0.0, "start": {
        "found": False, "end_h_m": 0.31, "end_xdot_mps": 0.7, "strides": None,
        "end_status": "Solve_Succeeded",
        "statuses": {"4": "Infeasible_Problem_Detected", "5": "Maximum_Iterations_Exceeded"}}}
    comment = map_falls.falls_row([found, missing]).comment
    assert "at 1 of the 2 points tried" in comment
    assert "max λ 3, 0.31 m, 0.4 m/s to 0.31 m at 0.7 m/s in 4 strides" in comment
    assert "-82 to -124 deg/s" in comment
    assert ("Not found at max λ 3, 0.31 m, 0 m/s (4 strides: Infeasible_Problem_Detected, "
            "5 strides: Maximum_Iterations_Exceeded)") in comment
