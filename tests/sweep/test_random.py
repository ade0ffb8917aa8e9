"""Random studies ([random]) and the extra point keys (robot_*, told_terrain, sensor_*): the
laws' bounds, the same draws for the same seed whatever the order or the number of samples,
common draws across a grid, a resumed study equal to an uninterrupted one, and every bad
table refused naming its key (exit 2 from the command)."""
from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pandas as pd
import pytest
from distributed import Client, LocalCluster
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from monopod import cli
from monopod.params import MODERATE, SOFT, TABLE4_ROBOT
from monopod.sweep import engine, keys, point, spec, study_from_dict
from monopod.sweep.keys import StudyError

BASE = {"study": {"name": "r", "kind": "simulate", "duration": 1.0},
        "fixed": {"controller": "xmp2", "terrain": "soft", "h_des": 0.34, "xdot_des": 0.8}}


def _study(random: dict, **sections):
    return study_from_dict({**BASE, **sections, "random": random})


def _drawn(study, key: str) -> list[float]:
    return [p[key] for p in study.points]


LOW = st.floats(-10.0, 10.0, allow_nan=False)
WIDTH = st.floats(1e-3, 10.0)
SEED = st.integers(0, 2**63 - 1)
SAMPLES = st.integers(1, 12)


@settings(max_examples=40, deadline=None)
@given(low=LOW, width=WIDTH, seed=SEED, samples=SAMPLES)
def test_uniform_draws_lie_in_their_bounds(low, width, seed, samples):
    study = _study({"samples": samples, "seed": seed,
                    "xdot0": {"dist": "uniform", "low": low, "high": low + width}})
    values = _drawn(study, "xdot0")
    assert len(values) == samples
    assert all(low <= v <= low + width for v in values)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.05, 3.0), ratio=st.floats(1.01, 20.0), seed=SEED, samples=SAMPLES)
def test_factor_laws_scale_the_nominal_value(a, ratio, seed, samples):
    """kg drawn log-uniform between a and a·ratio times the soft ground's k_g."""
    study = _study({"samples": samples, "seed": seed,
                    "kg": {"dist": "loguniform", "factor": [a, a * ratio]}})
    factors = np.array(_drawn(study, "kg")) / SOFT.k_g
    assert np.all((factors >= a * (1 - 1e-12)) & (factors <= a * ratio * (1 + 1e-12)))
    assert all(p["terrain"] == "custom" and p["mu_s"] == SOFT.mu_s for p in study.points)


@settings(max_examples=40, deadline=None)
@given(sd=st.floats(1e-4, 0.05), half=st.floats(1e-3, 0.035), seed=SEED, samples=SAMPLES)
def test_a_truncated_normal_stays_inside(sd, half, seed, samples):
    """h0 ~ N(h_des, sd) kept within h_des ± half."""
    study = _study({"samples": samples, "seed": seed,
                    "h0": {"dist": "normal", "sd": sd, "low": 0.34 - half,
                           "high": 0.34 + half}})
    assert all(0.34 - half <= v <= 0.34 + half for v in _drawn(study, "h0"))


def test_normal_draws_have_their_mean_and_sd():
    study = _study({"samples": 4000, "seed": 1, "xdot0": {"dist": "normal", "sd": 0.1}})
    values = np.array(_drawn(study, "xdot0"))
    assert abs(values.mean() - 0.8) < 4 * 0.1 / math.sqrt(4000)   # mean: the nominal
    assert abs(values.std() - 0.1) < 0.01


LAWS = {"kg": {"dist": "loguniform", "factor": [0.5, 2.0]},
        "mu_s": {"dist": "uniform", "factor": [0.7, 1.1]},
        "mu_c": {"scale_with": "mu_s"},
        "max_lambda": {"dist": "uniform", "low": 1.0, "high": 3.0},
        "h0": {"dist": "normal", "sd_factor": 0.01}}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=SEED, samples=st.integers(1, 6), more=st.integers(0, 4),
       order=st.permutations(list(LAWS)))
def test_the_same_seed_gives_the_same_draws(seed, samples, more, order):
    """Whatever the order of the laws, and with more samples the first ones unchanged."""
    keys = ("kg", "mu_s", "mu_c", "max_lambda", "h0", "sample")
    first = _study({"samples": samples, "seed": seed, **LAWS})
    again = _study({"samples": samples + more, "seed": seed, **{k: LAWS[k] for k in order}})
    assert [[p[k] for k in keys] for p in first.points] == \
        [[p[k] for k in keys] for p in again.points[:samples]]
    assert first.keys == again.keys[:samples]
    other = _study({"samples": samples, "seed": (seed + 1) % 2**63, **LAWS})
    assert _drawn(other, "kg") != _drawn(first, "kg")
    for p in first.points:   # mu_c keeps its ratio to mu_s
        assert p["mu_c"] / p["mu_s"] == pytest.approx(SOFT.mu_c / SOFT.mu_s, rel=1e-12)


def test_a_grid_sees_the_same_draws_for_each_sample():
    study = _study({"samples": 5, "seed": 3, **LAWS, "sensor_length_m": {
        "dist": "uniform", "low": 0.0, "high": 1e-3}},
        grid={"controller": ["xmp2", "xmp2_robust"]},
        fixed={k: v for k, v in BASE["fixed"].items() if k != "controller"})
    assert len(study.points) == 10
    table = pd.DataFrame(study.points)
    by = table.pivot(index="sample", columns="controller", values="kg")
    assert (by["xmp2"] == by["xmp2_robust"]).all()
    seeds = table.pivot(index="sample", columns="controller", values="sensor_seed")
    assert (seeds["xmp2"] == seeds["xmp2_robust"]).all() and seeds["xmp2"].is_unique
    assert study.columns[-1] == "sample" and "sensor_seed" in study.columns


def test_a_study_without_extra_keys_keeps_its_columns_and_point_keys():
    """The columns and the point keys of a study that uses none of the new keys are those of
    before (the key: the sha256 of the kind and the inputs, written out here)."""
    study = study_from_dict({**BASE, "grid": {"xdot_des": [0.3, 0.8]},
                             "fixed": {k: v for k, v in BASE["fixed"].items()
                                       if k != "xdot_des"}})
    assert study.columns == keys.INPUT_COLUMNS["simulate"]
    for p, key in zip(study.points, study.keys, strict=True):
        text = json.dumps({"kind": "simulate", **p}, sort_keys=True, allow_nan=True)
        assert key == hashlib.sha256(text.encode()).hexdigest()[:16]
    with_defaults = study_from_dict({**BASE, "fixed": {**BASE["fixed"], "sensor_length_m": 0.0,
                                                       "robot_k": TABLE4_ROBOT.k},
                                     "grid": {"h0": [0.34]}})
    plain = study_from_dict({**BASE, "grid": {"h0": [0.34]}})
    assert with_defaults.keys == plain.keys   # extra keys at their defaults do not count


def test_the_extra_keys_reach_the_run():
    study = study_from_dict({**BASE, "fixed": {**BASE["fixed"], "robot_k": 11000.0,
                                               "robot_M": 4.2, "sensor_angle_deg": 0.2,
                                               "sensor_seed": 5, "told_terrain": "moderate"},
                             "grid": {"h0": [0.34]}})
    p = study.points[0]
    robot = point.point_robot(p, point.point_terrain(p))
    assert (robot.k, robot.M, robot.L) == (11000.0, 4.2, TABLE4_ROBOT.L)
    noise = spec.sensor_noise(p)
    assert noise.angle_rad == pytest.approx(math.radians(0.2)) and noise.seed == 5
    assert noise.length_m == 0.0
    assert spec.told_terrain(p["told_terrain"], point.point_terrain(p)) == MODERATE
    assert spec.told_terrain("", point.point_terrain(p)) == point.point_terrain(p)


def _fake_simulate(p: dict, keep_run: bool):
    """A point 'run' in microseconds: its status and errors follow from its inputs."""
    return {"status": "fell" if p["kg"] < 6e4 else "ok", "error": None,
            "apex_error_m": p["kg"] * 1e-9, "speed_error_mps": p["mu_s"],
            "accepted": bool(p["max_lambda"] < 2.0)}, None


@pytest.fixture(scope="module")
def threads():
    """An in-process cluster (threads), so that a patched point runner is the one run."""
    with LocalCluster(n_workers=1, processes=False, threads_per_worker=2,
                      dashboard_address=":0", silence_logs=40) as cluster, Client(cluster) as c:
        yield c


@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(samples=st.integers(2, 8), seed=SEED, stop_after=st.integers(1, 7))
def test_a_resumed_random_study_equals_an_uninterrupted_one(samples, seed, stop_after,
                                                             threads, tmp_path_factory,
                                                             monkeypatch):
    monkeypatch.setitem(point.POINT_RUNNERS, "simulate", _fake_simulate)
    monkeypatch.setattr(point, "warm_up", lambda: None)
    study = _study({"samples": samples, "seed": seed, **LAWS})
    whole, parts = tmp_path_factory.mktemp("whole"), tmp_path_factory.mktemp("parts")
    quiet = {"client": threads, "batch_size": 1, "log": lambda _: None}
    uninterrupted = engine.run_sweep(study, whole, **quiet).table
    seen = []

    def stop(stored):
        seen.extend(stored)
        if len(seen) >= min(stop_after, samples - 1):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        engine.run_sweep(study, parts, on_batch=stop, **quiet)
    resumed = engine.run_sweep(study, parts, **quiet)
    assert resumed.skipped >= 1 and resumed.skipped + resumed.ran == samples
    timing = ["wall_s", "cpu_s"]
    pd.testing.assert_frame_equal(resumed.table.drop(columns=timing),
                                  uninterrupted.drop(columns=timing))
    assert list(resumed.table["sample"]) == list(range(samples))


BAD_RANDOM = [
    ({"seed": 1, "kg": {"dist": "uniform", "low": 1, "high": 2}}, r"samples = None"),
    ({"samples": 0, "seed": 1, "kg": {"dist": "uniform", "low": 1, "high": 2}},
     r"samples = 0"),
    ({"samples": 2, "seed": -1, "kg": {"dist": "uniform", "low": 1, "high": 2}}, r"seed = -1"),
    ({"samples": 2, "seed": 1}, "no key is drawn"),
    ({"samples": 2, "seed": 1, "kgg": {"dist": "uniform", "low": 1, "high": 2}},
     r"\[random\] kgg: not a key"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "gauss", "low": 1, "high": 2}},
     r"\[random\] kg: dist = 'gauss'"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "uniform", "low": 2, "high": 1}},
     r"\[random\] kg: low = 2 must be below high"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "loguniform", "low": 0.0, "high": 1.0}},
     r"\[random\] kg: low = 0.0: a loguniform law needs low > 0"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "loguniform", "factor": [0.5]}},
     r"\[random\] kg: factor = \[0.5\]"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "uniform", "factor": [0.5, 2], "low": 1}},
     r"\[random\] kg: give factor or low and high"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "normal", "sd": 1.0, "sd_factor": 0.1}},
     r"\[random\] kg: a normal law takes sd or sd_factor"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "normal", "sd": 1.0, "width": 2}},
     r"\[random\] kg: normal takes mean, sd"),
    ({"samples": 2, "seed": 1, "mu_c": {"scale_with": "mu_s"}},
     r"\[random\] mu_c: scale_with = 'mu_s' must name another key"),
    ({"samples": 2, "seed": 1, "kg": {"dist": "uniform", "low": -5e4, "high": 1e3}},
     r"point 1 of 2 \(sample=0, kg=-.*\): k_g = -"),
    ({"samples": 2, "seed": 1, "controller": {"dist": "uniform", "low": 0, "high": 1}},
     r"\[random\] controller: not a key"),
    ({"samples": 2, "seed": 1, "sensor_speed_mps": {"dist": "normal", "mean": -1.0,
                                                    "sd": 0.01}},
     r"sensor_speed_mps = -0\.9\d* must be >= 0"),
    ({"samples": 2, "seed": 1, "robot_k": {"dist": "uniform", "low": -2.0, "high": -1.0}},
     r"robot_k = -"),
    ({"samples": 2, "seed": 1, "h0": {"dist": "normal", "sd": 1e-6, "low": 1.0, "high": 2.0}},
     r"h0 \(sample 0\): 1000 normal draws"),
]


@pytest.mark.parametrize("random, message", BAD_RANDOM)
def test_a_bad_random_table_is_refused_naming_the_key(random, message):
    with pytest.raises(StudyError, match=message):
        _study(random)


def test_a_drawn_key_cannot_be_set_by_the_grid():
    with pytest.raises(StudyError, match=r"\[random\] max_lambda is drawn"):
        _study({"samples": 2, "seed": 1, "max_lambda": {"dist": "uniform", "low": 1,
                                                        "high": 2}},
               grid={"max_lambda": [1.0, 2.0]})


@pytest.mark.parametrize("fixed, message", [
    ({"told_terrain": "rigid"}, r"told_terrain = 'rigid' must be one of soft, moderate"),
    ({"sensor_seed": 1.5}, r"sensor_seed = 1.5 must be an integer"),
    ({"sensor_angle_deg": -0.2}, r"sensor_angle_deg = -0.2 must be >= 0"),
    ({"robot_L": 0.4}, r"h_des = 0.34 m must exceed the leg length L = 0.4"),
    ({"robot_M": "heavy"}, r"robot_M = 'heavy' must be a finite number"),
])
def test_bad_extra_keys_are_refused_naming_them(fixed, message):
    with pytest.raises(StudyError, match=message):
        study_from_dict({**BASE, "fixed": {**BASE["fixed"], **fixed}, "grid": {"h0": [0.35]}})


def test_the_command_refuses_a_bad_random_table_with_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[study]\nname = "r"\nkind = "simulate"\nduration = 1.0\n[fixed]\n'
                    'terrain = "soft"\nh_des = 0.34\nxdot_des = 0.8\n[random]\nsamples = 3\n'
                    'seed = 1\nkg = {dist = "loguniform", factor = [2.0, 0.5]}\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "[random] kg: factor = [2.0, 0.5]" in err and not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_point_of_a_controller_told_the_terrain_runs_on_the_ground_drawn():
    study = study_from_dict({"study": {"name": "told", "kind": "simulate", "duration": 1.5},
                             "points": [{"controller": "tracking", "kg": 1.2e5,
                                         "told_terrain": "soft", "h_des": 0.34,
                                         "xdot_des": 0.8}]})
    row, _ = point.simulate_point(study.points[0], keep_run=False)
    assert row["error"] is None and row["status"] == "ok"
