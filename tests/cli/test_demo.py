"""Hostile input to `monopod demo`: a --plot it cannot write exits 2 before any run."""
from tests.helpers.hostile import refused


def test_a_wrong_extension_is_refused(tmp_path, capsys):
    assert "must end in .png" in refused(["demo", "--plot", str(tmp_path / "demo.txt")], capsys)


def test_an_unwritable_or_wrong_kind_folder_is_named(tmp_path, capsys):
    err = refused(["demo", "--plot", "/proc/demo.png"], capsys)
    assert "--plot /proc/demo.png: the folder /proc cannot be written" in err
    blocker = tmp_path / "runs"
    blocker.write_text("")
    err = refused(["demo", "--plot", str(blocker / "demo.png")], capsys)
    assert f"{blocker} is a file, not a folder" in err
