"""A command stopped by a signal ends the process at once with its status (monopod.cli.leave):
no interpreter finalization after an interrupted simulation; a command that ends otherwise,
or main called with arguments (from Python), returns its status as before."""
import os
import sys

import pytest

from monopod import cli
from monopod.cli import ExitCode


class Left(Exception):
    pass


@pytest.fixture
def exits(monkeypatch):
    seen = []

    def fake_exit(status):
        seen.append(status)
        raise Left

    monkeypatch.setattr(os, "_exit", fake_exit)
    return seen


def _handler(outcome):
    def run(args):
        if isinstance(outcome, BaseException):
            raise outcome
        return outcome
    return run


def test_a_stopped_program_leaves_at_once_with_its_status(monkeypatch, exits, capsys):
    monkeypatch.setattr(sys, "argv", ["monopod", "demo"])
    monkeypatch.setitem(cli.HANDLERS, "demo", _handler(KeyboardInterrupt()))
    with pytest.raises(Left):
        cli.main()
    assert exits == [ExitCode.INTERRUPTED]
    assert "monopod demo: interrupted" in capsys.readouterr().err


def test_a_finished_program_and_a_call_from_python_return(monkeypatch, exits):
    monkeypatch.setattr(sys, "argv", ["monopod", "demo"])
    monkeypatch.setitem(cli.HANDLERS, "demo", _handler(ExitCode.OK))
    assert cli.main() == ExitCode.OK
    monkeypatch.setitem(cli.HANDLERS, "demo", _handler(KeyboardInterrupt()))
    assert cli.main(["demo"]) == ExitCode.INTERRUPTED
    assert exits == []
