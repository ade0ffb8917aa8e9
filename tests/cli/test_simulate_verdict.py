"""`monopod simulate` answers in one line: its last line and --json's "verdict" say held,
unreachable (with the gait held instead) or fell at t, and whether the acceptance is met;
one fall time in the table, the JSON and the plot; a held run never says unreachable."""
from __future__ import annotations

import dataclasses
import json
import re

import pytest

from monopod import run_report, studies
from monopod.cli import main
from monopod.results import SimResult


def simulate(tmp_path, capsys, *options: str) -> tuple[int, list[str], dict]:
    """Run `monopod simulate` with `options`; (exit status, stdout lines, the --json)."""
    path = tmp_path / "run.json"
    code = main(["simulate", *options, "--json", str(path), "--out", str(tmp_path / "run.npz")])
    lines = capsys.readouterr().out.strip().splitlines()
    return code, lines, json.loads(path.read_text())


def test_a_held_set_point_says_held_and_acceptance_met(tmp_path, capsys):
    code, lines, document = simulate(tmp_path, capsys, "--duration", "2.5")
    verdict = document["verdict"]
    assert code == 0 and document["complete"] is True and document["stage"] is None
    assert verdict["outcome"] == "held" and verdict["accepted"] is True
    assert lines[-1] == verdict["line"]
    assert lines[-1].startswith("verdict: held h_des 0.33 m, xdot_des 0.8 m/s")
    assert "acceptance met" in lines[-1] and verdict["fell_at_s"] is None
    rows = document["gaits"][-studies.TAIL_GAITS:]
    for key in ("apex_height_m", "mean_speed_mps", "apex_speed_mps"):
        assert verdict[key] == pytest.approx(sum(r[key] for r in rows) / len(rows), rel=1e-12)
    assert all(r["unreachable"] is False for r in document["gaits"])


def test_a_set_point_beyond_the_actuator_says_unreachable_and_the_gait_held(tmp_path, capsys):
    code, lines, document = simulate(tmp_path, capsys, "--terrain", "soft", "--h-des", "0.40",
                                     "--xdot-des", "1.4", "--duration", "4")
    verdict = document["verdict"]
    assert code == 0 and verdict["outcome"] == "unreachable" and verdict["accepted"] is False
    assert lines[-1] == verdict["line"]
    assert lines[-1].startswith("verdict: unreachable h_des 0.4 m, xdot_des 1.4 m/s: the gait "
                                f"held instead is apex {verdict['apex_height_m']:.4f} m, "
                                f"mean speed {verdict['mean_speed_mps']:.4f} m/s (apex speed "
                                f"{verdict['apex_speed_mps']:.4f} m/s")
    assert "acceptance NOT met" in lines[-1]
    assert any(r["unreachable"] for r in document["gaits"][-studies.TAIL_GAITS:])


def test_a_fall_has_one_time_in_the_table_the_json_and_the_plot(tmp_path, capsys):
    code, lines, document = simulate(tmp_path, capsys, "--controller", "pd", "--terrain", "soft",
                                     "--duration", "4")
    verdict = document["verdict"]
    assert code == 1 and verdict["outcome"] == "fell" and verdict["accepted"] is False
    fell_at = verdict["fell_at_s"]
    assert lines[-1] == f"verdict: fell at t = {fell_at:.3f} s; " + lines[-1].split("; ", 1)[1]
    assert f"up to the fall at t = {fell_at:.3f} s (FELL)" in lines[0]
    assert document["status"] == f"fell at t = {fell_at:.6f} s"
    result = SimResult.load(tmp_path / "run.npz")
    # the simulator stops the run later, where the body passes below 0.5 L: not a second
    # fall time in what the user reads
    assert result.event_times("fall")[0] > fell_at
    assert result.stats["study"]["fell_at_s"] == fell_at
    labels = [line.get_label() for line in result.plot().axes[0].get_lines()]
    assert f"pd (fell at {fell_at:.3f} s)" in labels
    assert fell_at == studies.fall_time(result, studies.robot_for(studies.TABLE3_TERRAINS[
        "soft"]).L)


def test_a_run_that_holds_its_set_point_is_never_reported_unreachable():
    run = studies.closed_loop("xmp2_robust", studies.TABLE3_TERRAINS["moderate"], h_des=0.33,
                              xdot_des=0.8, duration=2.5)
    # the controller aimed below the set point on the way (as it may while the set point is
    # held within the tolerances): its flag stays in gait_rows, not in what is reported
    log = run.controller.gait_log
    log[:] = [dataclasses.replace(step, unreachable=True) for step in log]
    assert any(r["unreachable"] for r in run.gait_rows())
    verdict = run_report.verdict(run)
    assert verdict.outcome == "held" and verdict.accepted
    assert not any(r["unreachable"] for r in run_report.reported_rows(run, verdict.outcome))
    assert "unreachable" not in verdict.line


def test_every_outcome_is_documented_in_the_help(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    for outcome in run_report.VERDICT_OUTCOMES:
        assert re.search(rf"^\s+{outcome}\s", text, re.MULTILINE), outcome
