"""Hostile input to `monopod reproduce`: an unknown figure or an --out that is not a
usable folder exits 2 before any reproduction, naming the path and the problem."""
from monopod.reproduce.runner import FIGURES
from tests.helpers.hostile import refused


def test_an_unknown_figure_is_refused_with_the_valid_ones(tmp_path, capsys):
    err = refused(["reproduce", "no_such_figure", "--out", str(tmp_path)], capsys)
    assert "no_such_figure" in err and all(key in err for key in FIGURES)


def test_a_file_given_as_the_folder_is_named(tmp_path, capsys):
    blocker = tmp_path / "reproduction"
    blocker.write_text("")
    err = refused(["reproduce", "fig2", "--out", str(blocker)], capsys)
    assert f"--out {blocker}: is a file, not a folder" in err


def test_a_missing_parent_or_an_unwritable_folder_is_named(tmp_path, capsys):
    err = refused(["reproduce", "fig2", "--out", str(tmp_path / "a" / "b")], capsys)
    assert f"the folder {tmp_path / 'a'} does not exist" in err
    err = refused(["reproduce", "fig2", "--out", "/proc/reproduction"], capsys)
    assert "--out /proc/reproduction: the folder /proc cannot be written" in err
    assert "cannot write: [Errno" not in err
