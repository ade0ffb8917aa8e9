"""The command line: help texts, terrain parsing, bad input."""
from __future__ import annotations

import subprocess
import sys

import pytest

from monopod import cli, params


@pytest.mark.parametrize("command", [[], ["simulate"], ["reproduce"], ["demo"], ["optimize"]])
def test_help_documents_every_command(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(command + ["--help"])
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


@pytest.mark.parametrize("text, word", [("mud", "terrain"), ("kg=abc", "kg"),
                                        ("mu_s=0.5", "kg"), ("kg=1e5,foo=1", "foo"),
                                        ("kg=-5", "k_g"), ("kg=1e5,mu_s=0.3,mu_c=0.5", "mu_c")])
def test_bad_terrains_name_the_parameter(text, word):
    with pytest.raises(ValueError, match=word):
        cli.parse_terrain(text)


def test_bad_option_exits_with_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--controller", "lqr"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err
