"""Hostile input to `monopod optimize`: each case exits 2 before any solve and says what is
wrong (a failed solve's exit 4 is in tests/ocp/test_guesses.py)."""
from pathlib import Path

import pytest

from tests.helpers.hostile import refused


@pytest.mark.parametrize("option, name", [("--out", "stride.csv"), ("--plot", "stride.jpg"),
                                          ("--animate", "stride.avi")])
def test_a_wrong_extension_is_refused(option, name, tmp_path, capsys):
    assert "must end in" in refused(["optimize", option, str(tmp_path / name)], capsys)
    assert not list(tmp_path.iterdir())


def test_an_unknown_objective_or_guess_is_refused_with_the_choices(tmp_path, capsys):
    err = refused(["optimize", "--objective", "speed"], capsys)
    assert "invalid choice: 'speed'" in err and "positive_work" in err
    err = refused(["optimize", "--guess", str(tmp_path / "nowhere.npz")], capsys)
    assert "is neither auto, crude, xmp2 nor an existing .npz file" in err


def test_an_unwritable_folder_is_named(capsys):
    err = refused(["optimize", "--out", "/proc/stride.npz"], capsys)
    assert "--out /proc/stride.npz: the folder /proc cannot be written" in err


def test_bad_set_points_are_named(capsys):
    assert "nan must be a finite number" in refused(["optimize", "--h-des", "nan"], capsys)
    assert "leg length" in refused(["optimize", "--h-des", "0.2"], capsys)


@pytest.mark.slow
def test_an_animation_alone_is_named_and_no_plot_is_claimed(tmp_path, capsys):
    from monopod import cli

    animation = tmp_path / "stride.gif"
    assert cli.main(["optimize", "--terrain", "stiff", "--animate", str(animation)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert animation.is_file()
    assert next(line for line in lines if str(animation) in line).startswith(
        f"animation: {animation} (")
    written = [line.split("wrote ", 1)[1] for line in lines if "wrote " in line]
    assert all(Path(name).is_file() for name in written), written
