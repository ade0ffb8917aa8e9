"""The robustness key: its controllers, its study (the issue's draws and sensor noise at
Fig. 10's soft set point, the same draws for every controller), a clear refusal when a
listed controller is not registered, and a short run with the registered ones."""
from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from monopod.controllers import CONTROLLERS as REGISTRY
from monopod.params import SOFT
from monopod.reproduce import robustness
from monopod.sweep import study_from_dict

REGISTERED = tuple(c for c in robustness.CONTROLLERS if c in REGISTRY)


def test_the_key_compares_the_three_controllers():
    assert robustness.CONTROLLERS == ("xmp2", "xmp2_robust", "tracking")
    assert {"xmp2", "xmp2_robust"} <= set(REGISTERED)


def test_a_listed_controller_that_is_not_registered_stops_the_key_before_it_runs(tmp_path):
    with pytest.raises(ValueError, match=r"\['nobody'\].*not registered"):
        robustness.run(tmp_path, controllers=("xmp2", "nobody"))
    assert not list(tmp_path.iterdir())


def test_the_study_draws_the_issues_grounds_and_noise():
    study = study_from_dict(robustness.study(REGISTERED))
    table = pd.DataFrame(study.points)
    assert len(table) == robustness.SAMPLES * len(REGISTERED) and robustness.SAMPLES >= 200
    assert set(table["controller"]) == set(REGISTERED)
    assert ((table["h_des"] == 0.34) & (table["xdot_des"] == 0.8)).all()   # Fig. 10's, soft
    assert (table["told_terrain"] == "soft").all()
    factor = table["kg"] / SOFT.k_g
    assert factor.between(0.5, 2.0).all() and factor.min() < 0.55 and factor.max() > 1.8
    friction = table["mu_s"] / SOFT.mu_s
    assert friction.between(0.7, 1.1).all()
    assert (table["mu_c"] / table["mu_s"] - SOFT.mu_c / SOFT.mu_s).abs().max() < 1e-12
    assert table["max_lambda"].between(1.0, 3.0).all()
    assert ((table["sensor_length_m"] == 1e-3) & (table["sensor_speed_mps"] == 0.01)
            & (table["sensor_angle_deg"] == 0.2)).all()
    by = table.pivot(index="sample", columns="controller", values="kg")
    assert by.nunique(axis=1).eq(1).all()          # the same grounds for every controller


@pytest.mark.slow
def test_a_short_run_with_the_registered_controllers(tmp_path):
    result = robustness.run(tmp_path, controllers=("xmp2", "xmp2_robust"), samples=3,
                            duration=1.5)
    summary = json.loads(json.dumps(result.summary))
    for name in ("xmp2", "xmp2_robust"):
        s = summary[name]
        assert s["draws"] == 3 and s["fell"] + s["ok"] + s["stopped"] + s["error"] == 3
        assert s["fall_rate"] == pytest.approx(s["fell"] / 3, abs=1e-4)
        assert set(s["apex_error_m"]) == {"p50", "p90", "p95"}
        assert isinstance(s["nominal_run"]["fell"], bool)
    table = pd.read_parquet(tmp_path / robustness.TABLE)
    assert len(table) == 6 and table["sample"].tolist() == [0, 1, 2, 0, 1, 2]
    assert (tmp_path / robustness.FIGURE).stat().st_size > 10_000
    assert math.isfinite(summary["wall_s"]) and len(result.rows) == 2
