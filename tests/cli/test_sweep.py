"""Hostile input to `monopod sweep`: each case exits 2 before any point runs, naming the
file, folder or option and what is wrong (the study checks themselves are in
tests/sweep/test_sweep.py, the folder's ownership in tests/sweep/test_study_folder.py)."""
import os
import socket

from monopod.sweep import parse_study, store
from tests.helpers.hostile import refused

STUDY = """
[study]
name = "two points"
kind = "simulate"
duration = 1.0

[fixed]
kg = 1e5
h_des = 0.33

[grid]
xdot_des = [0.3, 0.6]
"""


def _study(tmp_path, text=STUDY):
    path = tmp_path / "study.toml"
    path.write_text(text)
    return str(path)


def test_a_missing_or_unreadable_study_is_named(tmp_path, capsys):
    err = refused(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")], capsys)
    assert f"study file {tmp_path / 'none.toml'}: cannot be read" in err
    err = refused(["sweep", _study(tmp_path, "[study"), "--out", str(tmp_path / "o")], capsys)
    assert "not valid TOML" in err


def test_a_file_as_out_is_named(tmp_path, capsys):
    blocker = tmp_path / "out"
    blocker.write_text("")
    err = refused(["sweep", _study(tmp_path), "--out", str(blocker)], capsys)
    assert f"out folder {blocker}: is a file, not a folder" in err


def test_an_out_that_cannot_be_made_is_named(tmp_path, capsys):
    err = refused(["sweep", _study(tmp_path), "--out", "/proc/study"], capsys)
    assert "out folder /proc/study: cannot be made" in err


def test_zero_workers_are_refused(tmp_path, capsys):
    err = refused(["sweep", _study(tmp_path), "--out", str(tmp_path / "o"), "--workers", "0"],
                  capsys)
    assert "--workers = 0 must be >= 1" in err


def test_another_study_in_the_folder_is_refused_naming_both(tmp_path, capsys):
    folder = tmp_path / "o"
    with store.ResultStore(folder, parse_study(STUDY.replace("1.0", "2.0"))):
        pass
    err = refused(["sweep", _study(tmp_path), "--out", str(folder)], capsys)
    assert "'two points'" in err and "another study" in err and "--overwrite" in err


def test_a_folder_in_use_is_refused_naming_the_owner(tmp_path, capsys):
    folder = tmp_path / "o"
    with store.ResultStore(folder, parse_study(STUDY)):
        err = refused(["sweep", _study(tmp_path), "--out", str(folder)], capsys)
    assert f"another sweep is writing into it (pid {os.getpid()} on {socket.gethostname()}" \
        in err
