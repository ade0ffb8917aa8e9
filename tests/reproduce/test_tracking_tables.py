"""The stride-tracking controller's acceptance, read off the committed tables and recomputed
from them here (the envelope's intervals, the map's rows, summary.json's segment errors),
not by the code under test: `make reproduce FIGS='map_xmp2 fig10 fig12 stability ocp'`
writes them.

Targets: at every map point where the envelope has a stride, tracking never falls and meets
the map's acceptance at >= 95 % of them; its steady gait's largest |Floquet multiplier| < 0.8
on the three Table-3 terrains; on Fig. 10's run and Fig. 12's schedules apex error < 2 mm,
mean-speed error < 0.02 m/s after settling, never fallen (where a stride exists); its
effort per stride within 10 % of the optimum's at the Table-3 points."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2] / "reproduction"
SUMMARY = json.loads((ROOT / "summary.json").read_text())
MAP_GRID = {"kg": (5e4, 158113.883008, 5e5), "max_lambda": (1.0, 2.0, 3.0),
            "h_des": (0.31, 0.335, 0.36), "xdot_des": tuple(round(0.1 * i, 1) for i in range(13))}
APEX_M, SPEED_MPS = 0.002, 0.02
TABLE3 = ("stiff", "moderate", "soft")


def key(kg, lam, h, v) -> tuple:
    return (round(float(kg), 0), float(lam), float(h), round(float(v), 6))


def envelope_stride_points() -> set[tuple]:
    """The map's grid points inside a [low, high] interval of their node (slip allowed)."""
    env = pd.read_parquet(ROOT / "envelope.parquet")
    points = set()
    for node in env.itertuples():
        if not bool(node.allow_slip):
            continue
        for low, high in json.loads(node.intervals_mps):
            points |= {key(node.kg, node.max_lambda, node.h_des, v)
                       for v in MAP_GRID["xdot_des"] if low - 1e-9 <= v <= high + 1e-9}
    return points


@pytest.fixture(scope="module")
def tracking_rows():
    table = pd.read_parquet(ROOT / "map_xmp2.parquet")
    return table[table["controller"] == "tracking"]


def test_tracking_runs_at_every_stride_point_of_the_envelope_and_only_there(tracking_rows):
    ran = {key(r.kg, r.max_lambda, r.h_des, r.xdot_des) for r in tracking_rows.itertuples()}
    assert len(ran) == len(tracking_rows)
    assert ran == envelope_stride_points()


def test_tracking_never_falls_inside_the_envelope(tracking_rows):
    fell = tracking_rows[tracking_rows["status"] != "ok"]
    assert fell.empty, fell[["kg", "max_lambda", "h_des", "xdot_des", "status", "error"]]


def test_tracking_meets_the_acceptance_at_95_percent_of_them(tracking_rows):
    accepted = tracking_rows["accepted"].fillna(False).astype(bool)
    assert accepted.mean() >= 0.95, (
        f"{int(accepted.sum())}/{len(accepted)}: "
        + str(tracking_rows[~accepted][["kg", "max_lambda", "h_des", "xdot_des",
                                        "apex_error_m", "speed_error_mps", "settle_gaits"]]))
    summary = SUMMARY["map_xmp2"]["tracking"]["envelope"]["stride"]
    assert summary["points"] == len(tracking_rows)
    assert summary["accepted"] == int(accepted.sum())


@pytest.mark.parametrize("terrain", TABLE3)
def test_tracking_multipliers_stay_below_0_8(terrain):
    entry = SUMMARY["stability"]["tracking"][terrain]
    moduli = [abs(complex(re, im)) for re, im in entry["multipliers"]]
    assert entry["periodic"] and max(moduli) < 0.8
    assert entry["two_gait_max_abs_multiplier"] < 0.8


def tight(segment: dict) -> bool:
    return (not segment["fell"] and segment["settle_gaits"] is not None
            and segment["apex_error_m"] < APEX_M and segment["speed_error_mps"] < SPEED_MPS)


def test_tracking_holds_fig10_tightly_and_never_falls():
    entry = SUMMARY["fig10"]["tracking"]
    segments = {k: v for k, v in entry.items() if isinstance(v, dict) and "accepted" in v}
    assert set(segments) == {"stiff", "moderate", "soft"}
    assert entry["fell_at_s"] is None and all(tight(s) for s in segments.values())


@pytest.mark.parametrize("case", ["max_lambda_1", "max_lambda_1.5", "max_lambda_2",
                                  "max_lambda_3"])
def test_tracking_never_falls_on_fig12_and_holds_every_segment_with_a_stride(case):
    entry = SUMMARY["fig12"]["tracking"][case]
    found = SUMMARY["fig12"]["xmp2_robust"][case]
    segments = {k: v for k, v in entry.items() if isinstance(v, dict) and "stride_planned" in v}
    assert entry["fell_at_s"] is None and len(segments) == 5
    missed = [k for k, v in segments.items() if not tight(v)]
    assert all(not found[k]["stride_found"] for k in missed), missed
    # a missed segment is excused, with the search's evidence, only for want of a stride
    assert set(missed) <= set(entry["excused"]) == set(entry["no_stride_evidence"])
    assert all(not segments[k]["stride_planned"] for k in entry["excused"])
    assert entry["tight"] == (not set(missed) - set(entry["excused"]))


@pytest.mark.parametrize("terrain", TABLE3)
def test_tracking_effort_is_within_10_percent_of_the_optimum(terrain):
    entry = SUMMARY["ocp"]["closed_loop"][terrain]
    optimum = entry["optimal_effort_N2m2s"]
    assert abs(entry["tracking"]["effort_per_stride_N2m2s"] / optimum - 1.0) <= 0.10
    for name in ("xmp2_robust", "xmp2"):
        assert entry[name]["effort_per_stride_N2m2s"] / optimum == pytest.approx(
            entry[name]["ratio"])
