"""Hostile input to `monopod stability`: each case exits 2 before any run, naming the
option; --gaits spans the return map over N gaits."""
import json

import pytest

from monopod import cli
from tests.helpers.hostile import refused


@pytest.mark.parametrize("argv, named", [
    (["--gaits", "0"], "gaits = 0 must be an int >= 1"),
    (["--settle-gaits", "3"], "settle_gaits = 3 must be an int >= 5"),
    (["--terrain", "rigid"], "give a compliant terrain"),
    (["--controller", "lqr"], "invalid choice: 'lqr'"),
    (["--json", "/proc/mu.json"], "--json /proc/mu.json: the folder /proc cannot be written")])
def test_bad_input_is_refused_naming_it(argv, named, capsys):
    assert named in refused(["stability", *argv], capsys)


def test_a_wrong_extension_is_refused(tmp_path, capsys):
    assert "must end in .json" in refused(["stability", "--json", str(tmp_path / "mu.txt")],
                                          capsys)


def test_gaits_spans_the_map_and_is_recorded(tmp_path, capsys):
    out = tmp_path / "mu.json"
    assert cli.main(["stability", "--terrain", "soft", "--gaits", "2", "--json", str(out)]) == 0
    assert "eigenvalues of the 2-gait map" in capsys.readouterr().out
    assert json.loads(out.read_text())["gaits"] == 2
