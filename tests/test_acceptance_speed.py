"""The speed the acceptance judges: the mean forward speed of each stride (the body's
apex-to-apex distance over the time between the apexes, `mean_speed_mps`), reported beside
the body's speed at the apex (`apex_speed_mps`, what the controllers aim at)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from monopod import studies
from monopod.params import MODERATE
from monopod.run_report import verdict
from monopod.studies import (
    APEX_TOLERANCE_M,
    SPEED_TOLERANCE_MPS,
    Segment,
    Study,
    segment_errors,
    speed_within,
)

H_DES, XDOT_DES = 0.33, 0.8


@pytest.fixture(scope="module")
def xmp2_run():
    """x-MP-II (Table 2) on Table 3's moderate ground from the set point, 2 s."""
    return studies.closed_loop("xmp2", MODERATE, h_des=H_DES, xdot_des=XDOT_DES, duration=2.0)


def test_a_rows_mean_speed_is_the_distance_between_apexes_over_their_time(xmp2_run):
    """From the SimResult's own samples: every apex is a sample of the recording (an event
    point), where the body's vertical speed changes sign; the stride ending at each apex
    covers the body's x advance since the previous apex in the time between them."""
    r = xmp2_run.result
    rows = xmp2_run.gait_rows()
    apexes = [g for g in r.gaits if math.isfinite(g.apex_height)]
    assert len(rows) == len(apexes) >= 6
    samples = [int(np.flatnonzero(r.t == g.t_apex)[0]) for g in apexes]
    for k in samples:   # an apex: rising just before, falling just after
        assert r.body_vel[k - 1, 1] > 0 > r.body_vel[k + 1, 1]
    t, x = r.t[samples], r.body_pos[samples, 0]
    assert rows[0]["mean_speed_mps"] is None          # no stride ends at the first apex
    for row, speed in zip(rows[1:], np.diff(x) / np.diff(t), strict=True):
        assert row["mean_speed_mps"] == pytest.approx(speed, rel=1e-12)
    # the leg swings through the apex: the body's apex speed is not its mean speed
    assert max(abs(row["mean_speed_mps"] - row["apex_speed_mps"]) for row in rows[1:]) > 1e-3


@dataclass
class GaitTable:
    """A run seen only through its gait rows: what segment_errors and verdict read."""

    study: Study
    rows: list[dict]
    controller_name: str = "synthetic"
    fell_at: float | None = None
    error: str | None = None
    interrupted: bool = False

    @property
    def fell(self) -> bool:
        return self.fell_at is not None

    def gait_rows(self) -> list[dict]:
        return [dict(r) for r in self.rows]


def _table(apex_speed: float, mean_speed: float, gaits: int = 12) -> GaitTable:
    """Every gait on the apex height, its apex speed and its stride's mean speed as given
    (the first gait without a stride before it)."""
    study = Study(H_DES, XDOT_DES, (Segment("moderate", MODERATE, 5.0, H_DES, XDOT_DES),))
    rows = [{"gait": j + 1, "t_apex_s": 0.3 * (j + 1), "apex_height_m": H_DES,
             "apex_speed_mps": apex_speed, "mean_speed_mps": None if j == 0 else mean_speed,
             "h_des_m": H_DES, "xdot_des_mps": XDOT_DES, "segment": "moderate",
             "terrain": MODERATE.name, "unreachable": None} for j in range(gaits)]
    return GaitTable(study, rows)


def test_apex_speed_off_but_mean_speed_on_the_set_point_is_accepted():
    run = _table(apex_speed=XDOT_DES - 2 * SPEED_TOLERANCE_MPS, mean_speed=XDOT_DES + 0.001)
    e = segment_errors(run)["moderate"]
    assert e["accepted"] and e["settle_gaits"] == 0 and e["apex_error_m"] == 0.0
    assert e["speed_error_mps"] == pytest.approx(0.001, rel=1e-9)
    assert e["apex_speed_error_mps"] == pytest.approx(2 * SPEED_TOLERANCE_MPS, rel=1e-9)
    judged = verdict(run)
    assert judged.outcome == "held" and judged.accepted
    assert judged.mean_speed_mps == pytest.approx(XDOT_DES + 0.001, rel=1e-12)
    assert judged.apex_speed_mps == pytest.approx(XDOT_DES - 2 * SPEED_TOLERANCE_MPS, rel=1e-12)
    assert "mean speed 0.8010 m/s (apex speed 0.7000 m/s" in judged.line


def test_apex_speed_on_but_mean_speed_off_the_set_point_is_not_accepted():
    run = _table(apex_speed=XDOT_DES, mean_speed=XDOT_DES - 2 * SPEED_TOLERANCE_MPS)
    e = segment_errors(run)["moderate"]
    assert not e["accepted"] and e["settle_gaits"] is None
    assert e["speed_error_mps"] == pytest.approx(2 * SPEED_TOLERANCE_MPS, rel=1e-9)
    assert e["apex_speed_error_mps"] == 0.0
    judged = verdict(run)
    assert judged.outcome == "not held" and not judged.accepted


def test_the_first_gait_has_no_stride_to_judge_and_is_judged_by_its_height():
    first = _table(apex_speed=0.0, mean_speed=XDOT_DES).rows[0]
    assert speed_within(first, XDOT_DES)
    low = dict(first, apex_height_m=H_DES - 2 * APEX_TOLERANCE_M)
    rows = [low, *_table(apex_speed=XDOT_DES, mean_speed=XDOT_DES).rows[1:]]
    run = GaitTable(_table(XDOT_DES, XDOT_DES).study, rows)
    assert segment_errors(run)["moderate"]["settle_gaits"] == 1
