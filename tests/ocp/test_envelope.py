"""The feasibility envelope: the search's verdicts and their evidence, its starts (seeds
and held gaits), its independence of the order of its seeds, the table's queries."""
import json

import pytest

from monopod import ocp
from monopod.ocp.envelope import (
    ENVELOPE_RESOLUTION_MPS,
    ENVELOPE_SPEEDS_MPS,
    EnvelopePoint,
    HeldGait,
    _SpeedRecord,
    cost_of_transport,
    format_held_gaits,
    intervals,
    parse_held_gaits,
    speed_range,
)
from monopod.params import MODERATE, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
SETTINGS = ocp.OcpSettings(max_iter=60, max_wall_time_s=10.0)   # fail fast
STIFF_NODE = EnvelopePoint(5e5, 1.0, 0.36)
"""A node of the map's grid where xmp2_robust holds 0.6 m/s."""


def test_cost_of_transport_by_hand():
    s = ocp.solve_stride(ROBOT, MODERATE, 0.33, 0.8, objective="effort", guess="crude",
                         settings=SETTINGS)
    weight = (ROBOT.M + ROBOT.m_l) * ROBOT.g
    assert cost_of_transport(s, ROBOT) == pytest.approx(
        s.positive_work / (weight * (s.q[-1, 2] - s.q[0, 2])), rel=1e-12)


def test_envelope_point_terrain():
    assert EnvelopePoint(MODERATE.k_g, 1.0, 0.33).terrain().lambda_r(1) == 1.0
    clay = EnvelopePoint(MODERATE.k_g, 2.0, 0.33).terrain()
    assert clay.lambda_r(1) > 1.0 and clay.k_g == MODERATE.k_g


def test_runs_of_solved_speeds_are_the_intervals():
    verdicts = {0.3: "stride", 0.1: "stride", 0.2: "stride", 0.4: "none_found",
                0.5: "stride", 0.55: "stride", 0.6: "infeasible", 1.0: "stride"}
    rows = [{"xdot_mps": v, "verdict": k} for v, k in verdicts.items()]
    assert intervals(rows) == [[0.1, 0.3], [0.5, 0.55], [1.0, 1.0]]
    assert intervals([]) == []


def test_the_grid_holds_the_maps_speeds():
    assert all(round(0.1 * i, 6) in ENVELOPE_SPEEDS_MPS for i in range(16))
    assert ENVELOPE_SPEEDS_MPS[0] == 0.0 and ENVELOPE_SPEEDS_MPS[-1] == 3.0
    assert list(ENVELOPE_SPEEDS_MPS) == sorted(set(ENVELOPE_SPEEDS_MPS))


def test_infeasible_takes_two_starts():
    record = _SpeedRecord()
    infeasible, both = "Infeasible_Problem_Detected", ("no_slip", "slip")
    record.failures.append(("no_slip", "chain from seed 1.1", infeasible))
    assert record.verdict(both) == "none_found"                 # one start only
    record.failures.append(("slip", "chain from seed 1.1", infeasible))
    assert record.verdict(both) == "none_found"                 # the same start, slipping
    record.failures.append(("slip", "held xmp2", "Maximum_Iterations_Exceeded"))
    assert record.verdict(both) == "none_found"                 # not a proof
    record.failures.append(("no_slip", "seed 1.1 spring_mass", infeasible))
    assert record.verdict(both) == "infeasible"
    assert record.verdict(("slip",)) == "none_found"            # slip: one start only
    record.strides["slip"] = {"effort": 1.0}
    assert record.verdict(both) == "stride"                     # a stride wins
    assert record.verdict(("no_slip",)) == "infeasible"         # not without slip
    record.strides["no_slip"] = {"effort": 2.0}
    assert record.best(both) == {"effort": 1.0, "transcription": "slip"}


def test_held_gaits_as_text_and_back():
    gaits = (HeldGait("xmp2_robust", 0.6), HeldGait("xmp2", 0.3))
    text = format_held_gaits(gaits)
    assert text == "xmp2:0.3,xmp2_robust:0.6"
    assert set(parse_held_gaits(text)) == set(gaits) and parse_held_gaits("") == ()
    with pytest.raises(ValueError, match="controller = 'nobody'"):
        parse_held_gaits("nobody:0.5")
    with pytest.raises(ValueError, match="'controller:speed'"):
        parse_held_gaits("xmp2_robust")
    with pytest.raises(ValueError, match=r"xdot_des = 4\.0"):
        parse_held_gaits("xmp2:4")


def _table():
    node = {"mu_s": 0.6, "mu_c": 0.5, "c_a": 0.2, "n": 1.5}
    return [{"k_g": 158113.88830084377, "max_lambda": 2.0, "h_des": 0.335, **node,
             "allow_slip": True, "intervals_mps": "[[0.3, 1.0], [1.2, 1.9]]",
             "intervals_no_slip_mps": "[[0.5, 1.0]]",
             "speeds": json.dumps([{"xdot_mps": 1.1, "verdict": "infeasible",
                                    "verdict_no_slip": "infeasible"}])},
            {"k_g": 5e5, "max_lambda": 3.0, "h_des": 0.31, "allow_slip": False,
             "intervals_mps": "[]", "intervals_no_slip_mps": "[]", "speeds": "[]", **node}]


def test_verdicts_on_the_grid_only():
    env = ocp.Envelope(_table())
    k_g = 158113.88300841895       # the map's grid value, as it computes it
    assert env.verdict(k_g, 2.0, 0.335, 0.8) == "stride"
    assert env.verdict(k_g, 2.0, 0.335, 0.3) == "stride"     # both ends are inside
    assert env.verdict(k_g, 2.0, 0.335, 1.9) == "stride"
    assert env.verdict(k_g, 2.0, 0.335, 1.1) == "infeasible"
    assert env.verdict(k_g, 2.0, 0.335, 0.2) == "none_found"
    assert env.verdict(k_g, 2.0, 0.335, 0.4, allow_slip=False) == "none_found"
    assert env.verdict(k_g, 2.0, 0.335, 0.6, allow_slip=False) == "stride"
    assert env.verdict(5e5, 3.0, 0.31, 0.8, allow_slip=False) == "none_found"  # not proven
    assert env.verdict(5e5, 3.0, 0.31, 0.8) is None   # searched without slip only
    assert env.verdict(k_g, 2.0, 0.34, 0.8) is None           # not a node: h_des
    assert env.verdict(2e5, 2.0, 0.335, 0.8) is None          # not a node: k_g
    assert env.verdict(k_g, 2.0, 0.335, 0.8, mu_s=0.7) is None    # other friction


def test_envelope_table_round_trip_and_bad_file(tmp_path):
    pd = pytest.importorskip("pandas")
    rows = [{("kg" if k == "k_g" else k): v for k, v in r.items()} for r in _table()]
    path = tmp_path / "envelope.parquet"
    pd.DataFrame(rows).to_parquet(path)
    env = ocp.Envelope.load(path)
    assert env.verdict(rows[0]["kg"], 2.0, 0.335, 1.0) == "stride"
    assert env.verdict(5e5, 3.0, 0.31, 0.0, allow_slip=False) == "none_found"
    with pytest.raises(ValueError, match="envelope"):
        ocp.Envelope.load(tmp_path / "missing.parquet")
    with pytest.raises(ValueError, match="lacks"):
        ocp.Envelope([{"k_g": 1.0}])


def test_a_bad_search_end_is_refused():
    with pytest.raises(ValueError, match="max_speed = 4"):
        speed_range(ROBOT, STIFF_NODE, max_speed=4)
    with pytest.raises(ValueError, match="not on ENVELOPE_SPEEDS_MPS"):
        speed_range(ROBOT, STIFF_NODE, seeds=(1.55,))


@pytest.mark.slow
def test_the_search_does_not_depend_on_the_order_of_its_seeds():
    """Two orders of the seeds, and another seed speed, give the same speeds with a stride
    at one node (within the grid's resolution), every stride re-simulated."""
    runs = [speed_range(ROBOT, STIFF_NODE, seeds=seeds, max_speed=1.3)
            for seeds in ((1.1, 0.5), (0.5, 1.1), (0.8,))]
    ends = [(r["xdot_min_mps"], r["xdot_max_mps"]) for r in runs]
    assert all(r["intervals_mps"] and len(r["intervals_mps"]) == 1 for r in runs)
    for low, high in ends[1:]:
        assert low == pytest.approx(ends[0][0], abs=ENVELOPE_RESOLUTION_MPS)
        assert high == pytest.approx(ends[0][1], abs=ENVELOPE_RESOLUTION_MPS)
    for r in runs:   # the map's speeds in range are solved there, effort stored
        solved = {row["xdot_mps"]: row for row in r["speeds"] if row["verdict"] == "stride"}
        assert all(v in solved and solved[v]["effort"] > 0
                   for v in (0.6, 0.7, 0.8, 0.9, 1.0))


@pytest.mark.slow
def test_a_held_gait_starts_the_search_where_no_seed_is():
    """Without seeds, xmp2_robust's held gait at 0.6 m/s is the only start: the search
    solves there and continues from it."""
    r = speed_range(ROBOT, STIFF_NODE, seeds=(), held_gaits=(HeldGait("xmp2_robust", 0.6),),
                    max_speed=0.8)
    assert r["held_gaits_tried"] == 1 and r["held_gaits_solved"] == 1
    assert any(low <= 0.6 <= high for low, high in r["intervals_mps"])
    assert r["xdot_max_mps"] == pytest.approx(0.8)
    nothing = speed_range(ROBOT, STIFF_NODE, seeds=(), max_speed=0.8)
    assert nothing["intervals_mps"] == [] and nothing["solves"] == 0


def test_envelope_point_terrain_is_the_sweeps():
    from monopod.sweep.point import point_terrain
    where = EnvelopePoint(158113.88, 3.0, 0.335)
    swept = point_terrain({"terrain": "custom", "kg": 158113.88, "mu_s": 0.6, "mu_c": 0.5,
                           "c_a": 0.2, "n": 1.5, "max_lambda": 3.0})
    mine = where.terrain()
    assert mine == swept
    assert [mine.lambda_r(i) for i in (1, 2, 5)] == [swept.lambda_r(i) for i in (1, 2, 5)]


@pytest.mark.slow
def test_stride_exists_and_a_set_point_without_one():
    yes = ocp.stride_exists(ROBOT, MODERATE, 0.33, 0.8)
    assert yes and yes.status == "Solve_Succeeded" and yes.solution.peak_torque <= ROBOT.tau_max
    # 0.7 m is inside h_des' range, but no stride has |τ| ≤ 4 Nm there: the auto route ends
    # on its budget with IPOPT's status, never a stride
    no = ocp.stride_exists(ROBOT, MODERATE, 0.7, 0.8)
    assert not no and no.solution is None and no.status != "Solve_Succeeded"


@pytest.mark.slow
def test_stiff_deforming_ground_needs_its_recompressions():
    """On k_g 5e5 with max λ 2 the leg mass rings on the ground: the stance with one impact
    instance (monotone branches of (18)) has no solution, the stride with every
    recompression of its replay modelled has one, and the simulator reproduces it with as
    many recompressions as the stance models."""
    terrain = EnvelopePoint(5e5, 2.0, 0.335).terrain()
    single = ocp.OcpSettings(max_iter=300, max_wall_time_s=600.0)
    with pytest.raises(ocp.OcpFailed):
        ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort",
                         guess=ocp.slip_guess(ROBOT, terrain, 0.335, 0.8), settings=single)
    limits = ocp.OcpSettings(max_iter=150, max_wall_time_s=600.0)   # iterations bound it
    stride = ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort", guess="crude",
                              settings=limits)
    modelled = sum(p.startswith("recompression") for p in stride.phases)
    assert modelled > 2                              # the ringing is more than one rebound
    assert stride.guess_source.endswith("replay")
    assert stride.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    events = stride.resimulation_detail["events"]
    assert events["touchdown"] == 1 and events["recompression"] == modelled


@pytest.mark.slow
def test_a_held_gait_seeds_the_stride_where_the_controller_holds_it():
    """xmp2_robust's gait on stiff deforming ground, cut at its own events, is a start
    from which the OCP finds the periodic stride (with the gait's recompressions)."""
    terrain = EnvelopePoint(5e5, 2.0, 0.335).terrain()
    guess = ocp.held_gait_guess(ROBOT, terrain, 0.335, 0.8)
    assert guess.source == "xmp2_robust"
    assert sum(p.startswith("recompression") for p in guess.phases) >= 1
    stride = ocp.solve_stride(ROBOT, terrain, 0.335, 0.8, objective="effort", guess=guess,
                              settings=ocp.OcpSettings(max_iter=150, max_wall_time_s=600.0))
    assert stride.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    assert stride.peak_torque <= ROBOT.tau_max * (1 + 1e-6)
    # a set point the controller does not hold gives no guess, never a wrong one
    with pytest.raises(ocp.WarmStartError, match="no held gait"):
        ocp.held_gait_guess(ROBOT, terrain, 0.7, 0.8)
