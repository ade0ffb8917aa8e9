"""Choosing the integrator: SimOptions.solver's default from $MONOPOD_INTEGRATOR (set by
the commands' --integrator), the sweep's `integrator` key, and the time split every run
reports in its stats."""
from __future__ import annotations

import os

import pytest

from monopod import sim as S
from monopod.cli import build_parser
from monopod.cli.common import integrator_default
from monopod.cli.sweep import with_integrator
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import STIFF, TABLE4_ROBOT
from monopod.sim.options import INTEGRATOR_ENV
from monopod.sweep import parse_study, point
from monopod.sweep.keys import StudyError
from monopod.sweep.spec import point_key

STUDY = """
[study]
name = "two"
kind = "simulate"
duration = 0.6
[fixed]
terrain = "stiff"
h_des = 0.33
[grid]
xdot_des = [0.5, 0.8]
"""


def test_the_default_solver_follows_the_environment(monkeypatch):
    monkeypatch.delenv(INTEGRATOR_ENV, raising=False)
    assert S.SimOptions().solver == "idas"
    monkeypatch.setenv(INTEGRATOR_ENV, "cvodes")
    assert S.SimOptions().solver == "cvodes"
    assert S.SimOptions(solver="idas").solver == "idas"
    monkeypatch.setenv(INTEGRATOR_ENV, "euler")
    with pytest.raises(ValueError, match=r"SimOptions\.solver"):
        S.SimOptions()


def test_the_command_option_sets_the_default_only_while_the_command_runs(monkeypatch):
    monkeypatch.delenv(INTEGRATOR_ENV, raising=False)
    with integrator_default("cvodes"):
        assert S.SimOptions().solver == "cvodes"
    assert INTEGRATOR_ENV not in os.environ
    monkeypatch.setenv(INTEGRATOR_ENV, "idas")
    with integrator_default("cvodes"):
        assert S.SimOptions().solver == "cvodes"
    assert os.environ[INTEGRATOR_ENV] == "idas"


@pytest.mark.parametrize("command", ["simulate", "reproduce", "demo", "optimize", "compare",
                                     "stability", "sweep"])
def test_every_simulating_command_takes_integrator(command):
    action = next(a for a in build_parser()._subparsers._group_actions[0].choices[command]
                  ._actions if a.dest == "integrator")
    assert tuple(action.choices) == ("idas", "cvodes") and action.default is None


def test_the_study_key_is_checked_and_left_out_of_the_key_at_its_default():
    plain = parse_study(STUDY)
    idas = parse_study(STUDY.replace("[grid]", '[grid]\nintegrator = ["idas"]'))
    assert set(idas.keys) == set(plain.keys)
    cvodes = parse_study(STUDY.replace("[grid]", '[grid]\nintegrator = ["cvodes"]'))
    assert not set(cvodes.keys) & set(plain.keys)
    assert {p["integrator"] for p in cvodes.points} == {"cvodes"}
    with pytest.raises(StudyError, match="integrator"):
        parse_study(STUDY.replace("[grid]", '[grid]\nintegrator = ["rk4"]'))


def test_the_sweep_option_puts_the_integrator_in_every_point(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(STUDY)
    data = with_integrator(path, "cvodes")
    study = parse_study(STUDY.replace("[fixed]", '[fixed]\nintegrator = "cvodes"'))
    assert [point_key("simulate", p) for p in study.points] == list(study.keys)
    from monopod.sweep import study_from_dict
    assert study_from_dict(data).keys == study.keys
    path.write_text(STUDY.replace("[fixed]", '[fixed]\nintegrator = "idas"'))
    with pytest.raises(ValueError, match="sets integrator itself"):
        with_integrator(path, "cvodes")


def test_a_point_runs_on_its_integrator(monkeypatch):
    """The same point on either integrator: the same gaits to the integration error."""
    study = parse_study(STUDY.replace("[grid]", '[grid]\nintegrator = ["idas", "cvodes"]')
                        .replace("xdot_des = [0.5, 0.8]", "xdot_des = [0.8]"))
    rows = [point.simulate_point(p, keep_run=False)[0] for p in study.points]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["gaits"] == rows[1]["gaits"]


def test_the_time_split_adds_up_to_the_run():
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8)
    r = S.simulate(TABLE4_ROBOT, STIFF, ctrl, ini, 0.8, Targets(0.33, 0.6))
    split, counts = r.stats["time_split_s"], r.stats["split_counts"]
    parts = ("integrator", "restarts", "event_location", "recording", "python")
    assert all(split[k] >= 0.0 for k in parts)
    assert sum(split[k] for k in parts) == pytest.approx(r.stats["wall_time_s"], rel=1e-9)
    assert 0.0 < split["shots_integrator"] <= split["event_location"]
    assert counts["chunks"] + counts["shots"] == r.stats["integrator_calls"]
    located = [e for e in r.events if e.kind not in ("start", "end")]
    assert counts["events_located"] >= len([e for e in located if e.kind == "touchdown"]) >= 1
    assert counts["resets"] >= counts["events_located"]
