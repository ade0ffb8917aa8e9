"""The command line: help texts, terrain parsing, bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from monopod import cli, params, run_report, studies
from monopod.controllers import CONTROLLERS
from monopod.controllers.base import Targets
from monopod.controllers.pd import steady_gait_defaults
from monopod.controllers.raibert import RAIBERT_STANCE_TORQUE_DM
from monopod.reproduce.runner import FIGURES


@pytest.mark.parametrize("command", [[], ["simulate"], ["reproduce"], ["demo"], ["optimize"]])
def test_help_documents_every_command(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([*command, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "usage: monopod" in text
    if command == ["simulate"]:
        for option in ("--controller", "--terrain", "--h-des", "--xdot-des", "--duration",
                       "--out", "--plot", "--json", "max_lambda"):
            assert option in text
    if command == ["optimize"]:
        assert "positive_work" in text and "--objective" in text


def test_console_entry_help_runs_in_a_fresh_process():
    out = subprocess.run([sys.executable, "-m", "monopod.cli", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and "simulate" in out.stdout and "reproduce" in out.stdout


def test_terrain_names_and_custom_terrains():
    assert cli.parse_terrain("soft") is params.SOFT
    assert cli.parse_terrain("rigid").model == "rigid"
    t = cli.parse_terrain("kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2")
    assert (t.k_g, t.mu_s, t.mu_c) == (150000.0, 0.6, 0.5)
    assert t.lambda_r(1) == pytest.approx(1.0 + 1.0 * (1.0 - 2.718281828459045 ** -1))
    plain = cli.parse_terrain("kg=90000")
    assert plain.lambda_r(3) == 1.0 and plain.model == "viscoplastic"


# --- short closed-loop runs through the command line ------------------------------------
def _simulate(tmp_path, *options):
    js = tmp_path / "gaits.json"
    code = cli.main(["simulate", *options, "--duration", "0.75", "--json", str(js)])
    return code, (json.loads(js.read_text())["gaits"] if js.exists() else None)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_hops_a_short_run_on_moderate_ground(controller, tmp_path, capsys):
    """0.75 s from the set points (0.33 m, 0.8 m/s): at least two gaits with an apex, none
    below the leg length, every apex within 3 cm and 0.2 m/s of the set points."""
    code, gaits = _simulate(tmp_path, "--controller", controller, "--terrain", "moderate")
    assert code == 0, capsys.readouterr()
    assert len(gaits) >= 2
    for g in gaits:
        assert params.TABLE4_ROBOT.L < g["apex_height_m"] and abs(g["apex_height_m"] - 0.33) < 0.03
        assert abs(g["apex_speed_mps"] - 0.8) < 0.2
    assert [g["gait"] for g in gaits] == list(range(1, len(gaits) + 1))


@pytest.mark.parametrize("controller", ["pd", "raibert", "mp"])
def test_simple_model_controllers_hop_on_rigid_ground(controller, tmp_path, capsys):
    code, gaits = _simulate(tmp_path, "--controller", controller, "--terrain", "rigid")
    assert code == 0, capsys.readouterr()
    assert len(gaits) >= 2 and all(g["terrain"] == "rigid" for g in gaits)
    assert all(abs(g["apex_height_m"] - 0.33) < 0.03 for g in gaits)


@pytest.mark.parametrize("controller", ["xmp2", "xmp2_full"])
def test_xmp2_on_rigid_ground_is_refused_with_a_reason(controller, tmp_path, capsys):
    code, gaits = _simulate(tmp_path, "--controller", controller, "--terrain", "rigid")
    assert code == 2 and gaits is None
    assert "Detailed Model" in capsys.readouterr().err


def test_pd_options_set_the_program_and_are_refused_elsewhere(tmp_path, capsys):
    run = studies.closed_loop("pd", params.MODERATE, h_des=0.33, xdot_des=0.8, duration=0.3,
                              gamma_td=0.12, stance_torque=-1.0)
    assert (run.controller.program.gamma_td, run.controller.program.stance_torque) == (0.12, -1.0)
    assert cli.main(["simulate", "--controller", "mp", "--gamma-td", "0.1"]) == 2
    assert "--gamma-td" in capsys.readouterr().err
    assert cli.main(["simulate", "--controller", "xmp2", "--stance-torque", "-1"]) == 2
    assert "--stance-torque" in capsys.readouterr().err


def test_pd_defaults_are_the_neutral_point_and_the_energy_neutral_torque():
    """γ_td = asin(ẋ_des · 0.5 T_n / (2 L)), T_n = 2π √(M/k) of Table 4 (Eqs. (6), (9)); τ_s the
    DM's energy-neutral Raibert torque."""
    d = steady_gait_defaults(params.TABLE4_ROBOT, Targets(0.33, 0.8))
    half_period = math.pi * math.sqrt(4.0 / 12000.0)
    assert d["gamma_td"] == pytest.approx(math.asin(0.8 * half_period / (2 * 0.3)), rel=1e-12)
    assert d["stance_torque"] == RAIBERT_STANCE_TORQUE_DM


def test_gait_table_numbers_gaits_as_the_result_does(capsys):
    run = studies.closed_loop("raibert", params.STIFF, h_des=0.33, xdot_des=0.8, duration=0.75)
    run_report.print_gait_table(run)
    lines = capsys.readouterr().out.splitlines()
    n = len(run.result.gaits)
    assert f"{n} gaits simulated (gaits 0-{n - 1};" in lines[0]
    listed = [int(line.split()[0]) for line in lines[2:]]
    assert listed == [g.index for g in run.result.gaits if g.t_apex == g.t_apex]


def test_help_lists_custom_terrain_keys_figures_and_controllers(capsys):
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--help"])
    text = capsys.readouterr().out
    for word in ("N/m^n", "mu_s", "mu_c", "c_a", "s/m", "a(i) = max_lambda − 1", "β(i) = 1",
                 "--gamma-td", "--stance-torque", *CONTROLLERS):
        assert word in text
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--help"])
    text = capsys.readouterr().out
    assert all(key in text for key in FIGURES)
