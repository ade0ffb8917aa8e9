"""Hostile input to `monopod simulate`: each case exits 2 before the run and names the
option, the value or path and what is wrong."""
import os

import pytest

from monopod import cli
from tests.helpers.hostile import refused

SHORT = ["--duration", "0.4"]


@pytest.mark.parametrize("terrain, named", [("kg=2e5,kg=3e5,mu_s=0.6,mu_c=0.5", "kg repeats kg"),
                                            ("kg=2e5,k_g=3e5,mu_s=0.6,mu_c=0.5", "k_g repeats kg"),
                                            ("kg=2e5,mu_s=0.6,mu_c=0.5,mu_s=0.7", "mu_s repeats")])
def test_the_cli_refuses_a_terrain_parameter_given_twice(terrain, named, capsys):
    assert named in refused(["simulate", f"--terrain={terrain}"], capsys)


@pytest.mark.parametrize("option, value, named", [
    ("--h-des", "nan", "nan must be a finite number"), ("--h-des", "1e300", "h_des = 1e+300"),
    ("--xdot-des", "-1e300", "xdot_des = -1e+300"), ("--xdot-des", "nan", "xdot_des = nan")])
def test_the_cli_names_nan_and_huge_targets_as_themselves(option, value, named, capsys):
    err = refused(["simulate", f"{option}={value}"], capsys)
    assert named in err and "leg length" not in err


@pytest.mark.parametrize("text, word", [("mud", "terrain"), ("kg=abc", "kg"),
                                        ("mu_s=0.5", "kg"), ("kg=1e5,foo=1", "foo"),
                                        ("kg=-5", "k_g"), ("kg=1e5,mu_s=0.3,mu_c=0.5", "mu_c")])
def test_bad_terrains_name_the_parameter(text, word):
    with pytest.raises(ValueError, match=word):
        cli.parse_terrain(text)


def test_bad_option_exits_with_usage(capsys):
    assert "invalid choice" in refused(["simulate", "--controller", "lqr"], capsys)


@pytest.mark.parametrize("option, name", [
    ("--out", "run.csv"), ("--out", "run"), ("--json", "gaits.txt"), ("--plot", "fig"),
    ("--plot", "fig.jpg"), ("--animate", "run.avi")])
def test_a_wrong_extension_is_refused_before_the_run(option, name, tmp_path, capsys):
    path = tmp_path / name
    assert cli.main(["simulate", option, str(path), *SHORT]) == 2
    err = capsys.readouterr().err
    assert option in err or name in err
    assert "must end in" in err
    assert not list(tmp_path.iterdir())          # nothing written, not even renamed


def test_a_directory_or_a_missing_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "runs.npz"
    folder.mkdir()
    assert cli.main(["simulate", "--out", str(folder), *SHORT]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert cli.main(["simulate", "--out", str(tmp_path / "nowhere" / "run.npz"), *SHORT]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    assert cli.main(["simulate", "--json", str(folder / "g.json"), *SHORT]) == 2


@pytest.mark.parametrize("option, name", [("--out", "run.npz"), ("--json", "gaits.json"),
                                          ("--plot", "run.png"), ("--animate", "run.gif")])
def test_a_folder_that_cannot_be_written_is_named_not_a_temporary_file(option, name, capsys):
    """Under /proc no file can be made, whatever the permissions say (root included)."""
    err = refused(["simulate", option, f"/proc/{name}", *SHORT], capsys)
    assert f"{option} /proc/{name}: the folder /proc cannot be written" in err
    assert ".tmp" not in err


def test_a_file_where_a_folder_is_expected_is_named(tmp_path, capsys):
    blocker = tmp_path / "runs"
    blocker.write_text("")
    err = refused(["simulate", "--out", str(blocker / "run.npz"), *SHORT], capsys)
    assert f"--out {blocker / 'run.npz'}: {blocker} is a file, not a folder" in err
