"""monopod sweep: study files, the dask engine on a 2-worker local cluster, the Parquet store,
resume after an interruption, errors recorded, and a point equal to `monopod simulate`."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from distributed import Client, LocalCluster

from monopod import cli
from monopod.ocp.envelope import HeldGait
from monopod.params import MODERATE, TABLE4_ROBOT
from monopod.studies import closed_loop
from monopod.sweep import engine, keys, parse_study, point, store, study_from_dict
from monopod.sweep.keys import StudyError

STUDY_TOML = """
[study]
name = "six points"
kind = "simulate"
duration = 2.0

[fixed]
controller = "xmp2_full"
xdot_des = 0.3

[grid]
kg = [5e4, 2e5, 4e5]
h_des = [0.33, 0.36]
"""

SIMULATE_COLUMNS = [
    "key", "controller", "terrain", "kg", "mu_s", "mu_c", "c_a", "n", "max_lambda", "h_des",
    "xdot_des", "h0", "xdot0", "duration", "status", "error", "gaits", "apex_error_m",
    "speed_error_mps", "apex_speed_error_mps", "settle_gaits", "accepted", "fell_at_s",
    "unreachable_gaits",
    "max_abs_torque_Nm", "energy_per_stride_J", "effort_per_stride_N2m2s",
    "cost_of_transport", "stance_time_s", "slip_time_s", "wall_s", "cpu_s"]
"""The columns the results must have (the sweep's contract), written out independently."""


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def six(client, tmp_path_factory):
    """The six-point study run once on the 2-worker cluster: (outcome, out folder, log)."""
    out = tmp_path_factory.mktemp("six")
    lines = []
    outcome = engine.run_sweep(parse_study(STUDY_TOML), out, client=client, log=lines.append)
    return outcome, out, lines


@pytest.mark.slow
def test_six_points_on_two_worker_processes(six):
    outcome, out, _lines = six
    table = pq.read_table(out / store.RESULTS_FILE).to_pandas()
    assert len(table) == 6 and table["key"].is_unique
    assert outcome.workers == 2 and outcome.ran == 6 and outcome.skipped == 0
    assert set(table["status"]) <= {"ok", "fell", "stopped"}
    assert sorted(zip(table["kg"], table["h_des"], strict=True)) == sorted(
        (kg, h) for kg in (5e4, 2e5, 4e5) for h in (0.33, 0.36))
    ok = table[table["status"] == "ok"]
    assert len(ok) >= 1 and (ok["gaits"] >= 5).all() and ok["wall_s"].gt(0).all()
    assert (ok["max_abs_torque_Nm"] <= 4.0 + 1e-9).all()   # Table 4's torque limit
    assert not (out / store.PARTS_DIR).exists() or not list((out / store.PARTS_DIR).glob("*"))
    assert (out / "study.toml").read_text() == STUDY_TOML
    meta = json.loads((out / store.META_FILE).read_text())
    assert meta["versions"]["monopod"] and meta["points"] == 6


@pytest.mark.slow
def test_a_rerun_skips_every_finished_point(six, client):
    outcome, out, _ = six
    lines = []
    again = engine.run_sweep(parse_study(STUDY_TOML), out, client=client, log=lines.append)
    assert again.skipped == 6 and again.ran == 0 and again.tasks == 0
    assert "6 already finished" in lines[0]
    pd.testing.assert_frame_equal(again.table, outcome.table)


@pytest.mark.slow
def test_the_parquet_schema(six):
    _, out, _ = six
    names = pq.read_schema(out / store.RESULTS_FILE).names
    assert set(SIMULATE_COLUMNS) <= set(names)
    assert pq.read_schema(out / store.RESULTS_FILE) == store.schema("simulate")
    optimize = store.schema("optimize").names
    assert {"optimal_cost", "xmp2_cost", "ratio", "success", "solve_time_s",
            "objective"} <= set(optimize)
    types = {f.name: str(f.type) for f in store.schema("simulate")}
    assert types["status"] == "string" and types["kg"] == "double" and types["gaits"] == "int64"
    table = pq.read_table(out / store.RESULTS_FILE).to_pandas()
    assert table["unreachable_gaits"].isna().all()   # xmp2_full does not shape its targets


@pytest.mark.slow
def test_one_row_equals_the_same_monopod_simulate_run(six, tmp_path):
    outcome, _, _ = six
    row = outcome.table.set_index(["kg", "h_des"]).loc[(2e5, 0.33)]
    path = tmp_path / "gaits.json"
    code = cli.main(["simulate", "--controller", "xmp2_full", "--terrain", "kg=200000",
                     "--h-des", "0.33", "--xdot-des", "0.3", "--duration", "2",
                     "--json", str(path)])
    saved = json.loads(path.read_text())
    gaits = saved["gaits"]
    assert code == (1 if row["status"] == "fell" else 0)
    assert saved["status"] == "complete" and row["status"] == "ok"
    assert row["gaits"] == len(gaits)
    tail = gaits[-5:]   # the acceptance: mean absolute errors over the last 5 gaits
    assert row["apex_error_m"] == pytest.approx(
        np.mean([abs(g["apex_height_m"] - 0.33) for g in tail]), rel=1e-9, abs=1e-12)
    assert row["speed_error_mps"] == pytest.approx(   # the mean speed's: what is judged
        np.mean([abs(g["mean_speed_mps"] - 0.3) for g in tail]), rel=1e-9, abs=1e-12)
    assert row["apex_speed_error_mps"] == pytest.approx(
        np.mean([abs(g["apex_speed_mps"] - 0.3) for g in tail]), rel=1e-9, abs=1e-12)
    assert row["stance_time_s"] == pytest.approx(
        np.mean([g["stance_time_s"] for g in tail if math.isfinite(g["stance_time_s"])][-5:]),
        rel=1e-9)


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_with_nothing_lost_or_doubled(client, tmp_path):
    study = parse_study(STUDY_TOML)
    seen = []

    def stop_after_two(stored):
        seen.extend(stored)
        if len(seen) >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        engine.run_sweep(study, tmp_path, client=client, batch_size=1, on_batch=stop_after_two,
                         log=lambda _: None)
    kept = pq.read_table(tmp_path / store.RESULTS_FILE).to_pandas()
    assert sorted(kept["key"]) == sorted(key for key, *_ in seen)   # every stored batch kept
    lines = []
    resumed = engine.run_sweep(study, tmp_path, client=client, batch_size=1, log=lines.append)
    assert resumed.skipped == len(kept) and resumed.ran == 6 - len(kept)
    final = pq.read_table(tmp_path / store.RESULTS_FILE).to_pandas()
    assert len(final) == 6 and final["key"].is_unique and set(final["key"]) == set(study.keys)
    before = kept.set_index("key")
    after = final.set_index("key").loc[before.index]
    pd.testing.assert_frame_equal(after, before)   # the first run's rows, unchanged


def test_part_files_left_by_a_crash_are_merged_once(tmp_path):
    study = parse_study(STUDY_TOML)
    rows = [(k, p, {"status": "error", "error": "x", "wall_s": 0.0}, None)
            for k, p in zip(study.keys[:3], study.points[:3], strict=True)]
    with store.ResultStore(tmp_path, study) as s:
        s.append(rows[:2])
        s.compact()
        s.append(rows[1:])            # a part whose first key is already merged
    (tmp_path / store.PARTS_DIR / ".half-written.tmp").write_bytes(b"PAR1")
    with store.ResultStore(tmp_path, study) as s:   # the next start compacts
        table = s.read()
    assert sorted(table["key"]) == sorted(study.keys[:3])
    assert not list((tmp_path / store.PARTS_DIR).iterdir())


def test_a_point_that_raises_is_recorded_as_error(tmp_path, monkeypatch):
    """In-process workers (threads), so that the patched closed_loop is the one they run."""
    real = point.closed_loop

    def failing(controller, terrain, **kw):
        if kw["h_des"] == 0.36:
            raise RuntimeError("boom at h_des 0.36")
        return real(controller, terrain, **kw)

    monkeypatch.setattr(point, "closed_loop", failing)
    study = study_from_dict({"study": {"name": "errors", "kind": "simulate", "duration": 0.5},
                             "fixed": {"controller": "xmp2", "kg": 2e5, "xdot_des": 0.8},
                             "grid": {"h_des": [0.33, 0.36]}})
    with LocalCluster(n_workers=1, processes=False, threads_per_worker=1,
                      dashboard_address=":0", silence_logs=40) as cluster, Client(cluster) as c:
        outcome = engine.run_sweep(study, tmp_path, client=c, log=lambda _: None)
    table = outcome.table.set_index("h_des")
    assert table.loc[0.36, "status"] == "error"
    assert table.loc[0.36, "error"] == "RuntimeError: boom at h_des 0.36"
    assert table.loc[0.33, "status"] in ("ok", "fell", "stopped")
    assert outcome.counts["error"] == 1


BAD_STUDIES = [
    ('[study]\nname="b"\nkind="simulate"\n[grid]\nkgg=[1e5]\n', "unknown key 'kgg'"),
    ('[study]\nname="b"\nkind="simulate"\n[grid]\nkg=[]\n', "kg is an empty list"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\ncontroller="xmp2"\n'
     'h_des=0.33\n[grid]\nkg=[1e5, -3.0]\nxdot_des=[0.5]\n', r"point 2 of 2 \(kg=-3.0"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\ncontroller="xmp2"\n'
     'kg=1e5\n[grid]\nh_des=[0.33, 0.25]\nxdot_des=[0.5]\n', r"point 2 of 2.*h_des = 0.25"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\ncontroller="xmp2"\n'
     'terrain="rigid"\nh_des=0.33\nxdot_des=0.5\n[grid]\nh0=[0.33]\n', "Detailed Model"),
    ('[study]\nname="b"\nkind="optimize"\n[fixed]\nduration=1.0\n',
     "duration is for kind simulate"),
    ('[study]\nname="b"\nkind="sim"\n', "kind"),
    ('[study]\nname="b"\nkind="optimize"\n[fixed]\nterrain="soft"\nh_des=0.33\n'
     'xdot_des=0.8\n[grid]\nrobot_k=[1.2e4, -5.0]\n', r"point 2 of 2.*robot_k = -5"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\nterrain="soft"\n'
     'h_des=0.33\nxdot_des=0.8\n[grid]\nobjective=["effort"]\n',
     "objective is for kind optimize"),
    ('[study]\nname="e"\nkind="envelope"\n[grid]\nkg=[1e5]\nh_des=[0.33]\nxdot_des=[0.5]\n',
     "unknown key 'xdot_des'"),
    ('[study]\nname="e"\nkind="envelope"\n[grid]\nkg=[1e5]\n', "h_des is not set"),
    ('[study]\nname="e"\nkind="envelope"\n[fixed]\nkg=1e5\nh_des=0.33\nallow_slip=1\n'
     '[grid]\nmax_lambda=[1.0]\n', "allow_slip = 1 must be true or false"),
    ('[study]\nname="e"\nkind="envelope"\n[fixed]\nkg=1e5\nh_des=0.33\n'
     'held_gaits="xmp2:fast"\n[grid]\nmax_lambda=[1.0]\n', "held_gaits = 'xmp2:fast'"),
    ('[study]\nname="e"\nkind="envelope"\n[fixed]\nkg=1e5\nh_des=0.33\n'
     'held_gaits="nobody:0.5"\n[grid]\nmax_lambda=[1.0]\n', "controller = 'nobody'"),
    ('[study]\nname="b"\nkind="simulate"\n', "no points"),
    ('[study]\nname="b"\nkind="simulate"\n[grid]\nkg=[1e5]\n[[points]]\nkg=2e5\n', "not both"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\ncontroller="xmp2"\n'
     'h_des=0.33\nxdot_des=0.5\n[[points]]\nkg=1e5\n[[points]]\nkg=1e5\n',
     "point 2 of 2 .* repeats point 1"),
    ('[study]\nname="b"\nkind="simulate"\nduration=1.0\n[fixed]\ncontroller="xmp2"\n'
     'h_des=0.33\nxdot_des=0.5\n[[points]]\nterrain="soft"\nmu_s=0.3\n', "is a preset"),
]


def test_points_listed_one_by_one():
    study = parse_study('[study]\nname="p"\nkind="simulate"\nduration=1.0\n[fixed]\n'
                        'controller="xmp2"\n[[points]]\nterrain="soft"\nh_des=0.33\n'
                        'xdot_des=0.5\n[[points]]\nkg=1e5\nh_des=0.35\nxdot_des=0.3\nh0=0.34\n')
    soft, custom = study.points
    assert (soft["terrain"], soft["kg"], soft["mu_s"], soft["h0"]) == ("soft", 8e4, 0.5, 0.33)
    assert (custom["terrain"], custom["kg"], custom["h0"], custom["xdot0"]) == \
        ("custom", 1e5, 0.34, 0.3)
    assert len(set(study.keys)) == 2


@pytest.mark.parametrize("text, message", BAD_STUDIES)
def test_a_bad_study_is_refused_naming_the_key_and_point(text, message):
    with pytest.raises(StudyError, match=message):
        parse_study(text)


def test_the_command_refuses_a_bad_study_before_anything_runs(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_STUDIES[2][0])
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "kg" in capsys.readouterr().err and not (tmp_path / "out").exists()
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    good = tmp_path / "good.toml"
    good.write_text(STUDY_TOML)
    assert cli.main(["sweep", str(good), "--out", str(blocker)]) == 2
    assert "out folder" in capsys.readouterr().err


def test_batches_keep_short_points_together():
    assert engine.points_per_task("simulate", [6.0] * 600, 600, 2) == 3  # ~1 s of 0.36 s runs
    assert engine.points_per_task("simulate", [6.0] * 40, 40, 2) == 3    # 8 tasks per worker
    assert engine.points_per_task("optimize", [], 40, 2) == 1


@pytest.mark.slow
def test_the_map_marks_failures(six, tmp_path):
    from monopod.sweep import plots
    _, out, _ = six
    png = plots.plot_results(out, x="h_des", y="kg", metric="speed_error_mps",
                             out=tmp_path / "map.png")
    assert png.stat().st_size > 1000
    with pytest.raises(ValueError, match="--metric"):
        plots.plot_results(out, x="h_des", y="kg", metric="nonsense")
    png = tmp_path / "facets.png"
    assert cli.main(["sweep", "plot", str(out), "--x", "kg", "--y", "xdot_des", "--metric",
                     "apex_error_m", "--facet", "h_des", "--hue", "controller",
                     "--out", str(png)]) == 0
    assert png.stat().st_size > 1000
    assert cli.main(["sweep", "plot", str(out), "--x", "kg", "--y", "nope", "--metric",
                     "apex_error_m"]) == 2


@pytest.mark.slow
def test_a_killed_worker_loses_no_point(client, tmp_path):
    """A worker process killed mid-sweep: its task runs again elsewhere, every point is
    stored once."""
    import os
    import signal

    killed = []

    def kill_one_worker(stored):
        if not killed:
            pid = next(iter(client.run(os.getpid).values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    study = parse_study(STUDY_TOML.replace('name = "six points"', 'name = "killed"'))
    outcome = engine.run_sweep(study, tmp_path, client=client, batch_size=1,
                               on_batch=kill_one_worker, log=lambda _: None)
    final = pq.read_table(tmp_path / store.RESULTS_FILE).to_pandas()
    assert killed and len(final) == 6 and final["key"].is_unique
    assert set(final["key"]) == set(study.keys) and outcome.counts["error"] == 0


@pytest.mark.slow
def test_ctrl_c_at_the_terminal_exits_130_and_keeps_the_finished_points(tmp_path):
    """SIGINT to the command's whole process group, as a terminal sends it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    path = tmp_path / "study.toml"
    path.write_text(STUDY_TOML.replace("duration = 2.0", "duration = 6.0")
                    .replace("h_des = [0.33, 0.36]", "h_des = [0.31, 0.32, 0.33]"))
    log = tmp_path / "log.txt"
    with log.open("w") as sink:
        proc = subprocess.Popen([sys.executable, "-m", "monopod.cli", "sweep", str(path),
                                 "--out", str(tmp_path / "out"), "--workers", "1"],
                                stdout=sink, stderr=subprocess.STDOUT, start_new_session=True,
                                # as a terminal's foreground command: Ctrl-C's default
                                # action, even when this suite runs where SIGINT is
                                # inherited ignored (a background job under nohup)
                                preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                 signal.SIG_DFL))
        deadline = time.monotonic() + 120
        while "points (" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=60)
    text = log.read_text()
    assert code == 130, text
    assert "Traceback" not in text, text
    kept = pq.read_table(tmp_path / "out" / store.RESULTS_FILE).to_pandas()
    assert 1 <= len(kept) < 9 and kept["key"].is_unique


@pytest.mark.slow
def test_the_map_reproduction_counts_every_point(tmp_path):
    """map_xmp2's machinery on a 4-point grid per controller (the real grids run in
    `make reproduce FIGS=map_xmp2` / `map_xmp2_quick`)."""
    from monopod.reproduce import map_xmp2, runner

    assert runner.FIGURES["map_xmp2"] == "monopod.reproduce.map_xmp2"
    assert runner.FIGURES["map_xmp2_quick"] == "monopod.reproduce.map_xmp2_quick"
    grid = {"kg": [5e5], "max_lambda": [1.0], "h_des": [0.335], "xdot_des": [0.0, 0.8]}
    # an envelope node at the grid's terrain and height, with strides from 0.2 to 1.0 m/s
    pd.DataFrame([{"k_g": 5e5, "max_lambda": 1.0, "h_des": 0.335, "mu_s": 0.6, "mu_c": 0.5,
                   "c_a": 0.2, "n": 1.5, "allow_slip": True, "intervals_mps": "[[0.2, 1.0]]",
                   "intervals_no_slip_mps": "[[0.2, 1.0]]", "speeds": "[]"}]).to_parquet(
        tmp_path / map_xmp2.ENVELOPE_TABLE)
    result = map_xmp2.run_map(tmp_path, "map_xmp2_quick", grid)
    for name in map_xmp2.GAIT_CONTROLLERS:
        counts = result.summary[name]
        assert counts["points"] == 2
        assert counts["ok"] + counts["fell"] + counts["stopped"] + counts["error"] == 2
        assert counts["envelope"]["stride"]["points"] == 1        # 0.8 m/s
        assert counts["envelope"]["none_found"]["points"] == 1    # in place
    rows = pq.read_table(tmp_path / "map_xmp2_quick.parquet").to_pandas()
    assert rows.set_index("xdot_des")["envelope_verdict"].to_dict() == {0.0: "none_found",
                                                                        0.8: "stride"}
    assert (tmp_path / "map_xmp2_quick.png").exists()
    robust = len(map_xmp2.GAIT_CONTROLLERS) - len(map_xmp2.PAPER_CONTROLLERS)
    # the map row of each controller of ours, the envelope row of each controller, and
    # where xmp2_robust fell
    assert len(result.rows) == 5 + robust + len(map_xmp2.GAIT_CONTROLLERS) + 1
    assert result.rows[-1].claim.endswith("on the map it never falls")
    assert (result.rows[-1].comment == "met") == (not result.summary["xmp2_robust"]["falls"])
    standing = result.summary["fall_cases"]["standing"]
    assert abs(standing["stance_sweep_deg"][0]) < 0.1   # (50)'s sweep vanishes at ẋ_des = 0


def test_sweep_help_names_the_options(capsys):
    with pytest.raises(SystemExit):
        cli.main(["sweep", "--help"])
    text = capsys.readouterr().out
    assert all(opt in text for opt in ("--out", "--workers", "--scheduler", "--keep-runs"))
    with pytest.raises(SystemExit):
        cli.main(["sweep", "plot", "--help"])
    text = capsys.readouterr().out
    assert all(opt in text for opt in ("--x", "--y", "--metric", "--facet", "--hue"))


@pytest.mark.slow
def test_keep_runs_stores_each_full_result(client, tmp_path):
    from monopod.results import SimResult

    study = study_from_dict({"study": {"name": "runs", "kind": "simulate", "duration": 1.0},
                             "fixed": {"controller": "xmp2", "terrain": "stiff", "h_des": 0.33},
                             "grid": {"xdot_des": [0.6, 0.8]}})
    outcome = engine.run_sweep(study, tmp_path, client=client, keep_runs=True,
                               log=lambda _: None)
    for _, row in outcome.table.iterrows():
        result = SimResult.load(tmp_path / store.RUNS_DIR / f"{row['key']}.npz")
        assert result.t[-1] == pytest.approx(1.0)
        assert float(np.max(np.abs(result.tau))) == pytest.approx(row["max_abs_torque_Nm"])


def test_an_optimize_point_carries_the_robots_leg():
    study = study_from_dict({"study": {"name": "legs", "kind": "optimize"},
                             "fixed": {"terrain": "stiff", "h_des": 0.32, "xdot_des": 0.8},
                             "grid": {"robot_k": [6000.0, 12000.0]}})
    assert [p["robot_k"] for p in study.points] == [6000.0, 12000.0]
    assert "robot_b_l" not in study.columns
    terrain = point.point_terrain(study.points[0])
    assert point.point_robot(study.points[0], terrain).k == 6000.0
    assert point.point_robot(study.points[0], terrain).b_l == TABLE4_ROBOT.b_l


@pytest.mark.slow
def test_an_optimize_point_against_xmp2(client, tmp_path):
    study = study_from_dict({"study": {"name": "stride", "kind": "optimize",
                                       "objective": "effort"},
                             "fixed": {"terrain": "soft", "h_des": 0.33},
                             "grid": {"xdot_des": [0.8]}})
    row = engine.run_sweep(study, tmp_path, client=client, log=lambda _: None).table.iloc[0]
    assert row["status"] == "ok" and row["success"]
    assert row["ratio"] == pytest.approx(row["xmp2_cost"] / row["optimal_cost"])
    assert row["ratio"] > 1.0     # the optimum is cheaper than x-MP-II's own steady stride
    assert 0 < row["solve_time_s"] < row["wall_s"]


def test_one_sweep_at_a_time_per_folder(tmp_path):
    study = parse_study(STUDY_TOML)
    with store.ResultStore(tmp_path, study):
        with pytest.raises(store.StoreError, match="another sweep"):
            store.ResultStore(tmp_path, study)
    store.ResultStore(tmp_path, study).close()   # free again


def test_import_monopod_does_not_load_dask_or_pandas():
    import subprocess
    import sys

    code = ("import sys, monopod; print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'dask', 'distributed', 'pandas', 'pyarrow', 'tqdm'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]"
    assert callable(__import__("monopod").sweep)


def test_an_envelope_study_resolves_the_maps_terrains():
    from monopod.reproduce import envelope as reproduction
    held = {(5e4, 1.0, 0.31, 0.6, 0.5, 0.2, 1.5): (reproduction.HeldGait("xmp2", 0.6),
                                                  reproduction.HeldGait("xmp2_robust", 0.3))}
    study = study_from_dict(reproduction.study(held))
    assert study.kind == "envelope" and len(study.points) == 27
    assert all(set(p) == set(keys.INPUT_COLUMNS["envelope"]) for p in study.points)
    first = study.points[0]      # the costliest first: soft, deforming, high
    assert (first["kg"], first["max_lambda"], first["h_des"]) == (5e4, 3.0, 0.36)
    assert (first["mu_s"], first["mu_c"], first["c_a"], first["n"]) == (0.6, 0.5, 0.2, 1.5)
    (held,) = [p for p in study.points if p["held_gaits"]]
    assert (held["kg"], held["max_lambda"], held["h_des"]) == (5e4, 1.0, 0.31)
    assert held["held_gaits"] == "xmp2:0.6,xmp2_robust:0.3" and held["allow_slip"] is True
    assert sorted({p["kg"] for p in study.points}) == pytest.approx([5e4, 158113.883, 5e5])


def test_an_envelope_row_fits_the_store(tmp_path, monkeypatch):
    """The row of an envelope point (its search and crude checks replaced by fixed results
    here: the physics is in test_ocp_envelope.py) is stored with the kind's schema."""
    found = {"xdot_min_mps": 0.1, "xdot_max_mps": 1.5, "first_none_below_mps": 0.05,
             "first_none_above_mps": 1.55, "intervals_mps": [[0.1, 1.5]],
             "intervals_no_slip_mps": [[0.3, 1.5]],
             "speeds": [{"xdot_mps": 0.1, "verdict": "stride", "verdict_no_slip": "none_found",
                         "statuses": {}, "effort": 1.0}],
             "cost_of_transport_min": 0.2, "cost_of_transport_speed_mps": 0.8,
             "held_gaits_tried": 1, "held_gaits_solved": 1, "solves": 9, "failures": 2,
             "failure_statuses": {"Infeasible_Problem_Detected": 2}, "time_s": 3.0}
    seen = {}
    checks = [{"xdot_mps": 0.1, "status": "Solve_Succeeded", "route": "slip", "time_s": 1.0,
               "success": True}]
    def speed_range(robot, where, *, allow_slip, held_gaits):
        seen.update(allow_slip=allow_slip, held_gaits=held_gaits)
        return found

    monkeypatch.setattr(point, "speed_range", speed_range)
    monkeypatch.setattr(point, "crude_checks", lambda robot, where, result: checks)
    study = study_from_dict({"study": {"name": "e", "kind": "envelope"},
                             "points": [{"kg": 1e5, "max_lambda": 2.0, "h_des": 0.33,
                                         "held_gaits": "xmp2_robust:0.5"}]})
    row, blob = point.run_point("envelope", study.points[0])
    assert row["status"] == "ok" and blob is None, row.get("error")
    assert seen == {"allow_slip": True, "held_gaits": (HeldGait("xmp2_robust", 0.5),)}
    assert json.loads(row["intervals_mps"]) == [[0.1, 1.5]]
    assert (row["crude_checked"], row["crude_solved"]) == (1, 1)
    assert json.loads(row["failure_statuses"]) == found["failure_statuses"]
    with store.ResultStore(tmp_path, study) as results:
        results.append([(study.keys[0], study.points[0], row, None)])
        results.compact()
        table = results.read()
    assert table.iloc[0]["xdot_max_mps"] == 1.5 and table.iloc[0]["kg"] == 1e5
    assert table.iloc[0]["held_gaits"] == "xmp2_robust:0.5" and table.iloc[0]["allow_slip"]


def test_a_simulate_row_carries_the_mean_and_the_apex_speed_errors():
    """speed_error_mps is the strides' mean forward speed's error (what `accepted` judges),
    apex_speed_error_mps the apex speed's, both over the last 5 gaits, recomputed here from
    the run's samples at its apexes; on x-MP-II's gait (Table 2, moderate ground) they
    differ: the leg swings through the apex, so the body's apex speed is not its mean."""
    study = study_from_dict({"study": {"name": "one", "kind": "simulate", "duration": 2.0},
                             "points": [{"terrain": "moderate", "controller": "xmp2",
                                         "h_des": 0.33, "xdot_des": 0.8}]})
    row, _ = point.run_point("simulate", study.points[0])
    run = closed_loop("xmp2", MODERATE, h_des=0.33, xdot_des=0.8, duration=2.0)
    r = run.result
    apexes = [g for g in r.gaits if math.isfinite(g.apex_height)][-6:]
    x = [float(r.body_pos[np.flatnonzero(r.t == g.t_apex)[0], 0]) for g in apexes]
    means = [(b - a) / (g1.t_apex - g0.t_apex)
             for a, b, g0, g1 in zip(x, x[1:], apexes, apexes[1:], strict=False)]
    assert row["status"] == "ok" and row["gaits"] >= 6
    assert row["speed_error_mps"] == pytest.approx(
        np.mean([abs(v - 0.8) for v in means]), rel=1e-9)
    assert row["apex_speed_error_mps"] == pytest.approx(
        np.mean([abs(g.apex_speed - 0.8) for g in apexes[1:]]), rel=1e-9)
    assert abs(row["speed_error_mps"] - row["apex_speed_error_mps"]) > 1e-3
