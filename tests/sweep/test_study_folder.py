"""A sweep's output folder is its study's: the study's hash recorded, another study refused
(or cleared with --overwrite), the same one resumed; the lock holds its owner's pid and
host, goes away however the sweep ends, and a dead owner's lock is taken over; files follow
the umask. No cluster: the store is used directly, and the command only on folders whose
points are all finished (nothing to run)."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from monopod import cli
from monopod.sweep import engine, parse_study, store
from monopod.sweep.store import StoreError

ROOT = Path(__file__).resolve().parents[2]

FOUR = """
[study]
name = "four points"
kind = "simulate"
duration = 2.0

[fixed]
controller = "xmp2"
xdot_des = 0.3

[grid]
kg = [5e4, 2e5]
h_des = [0.33, 0.36]
"""

FOUR_REWRITTEN = """
# the same points, written otherwise: another name, other order, comments, spacing
[study]
name   = "four points, again"
kind   = "simulate"

[fixed]
xdot_des   = 0.3
duration   = 2.0          # moved from [study]
controller = "xmp2"

[grid]
h_des = [ 0.36, 0.33 ]
kg    = [ 2e5, 5e4 ]
"""

OTHER = FOUR.replace("duration = 2.0", "duration = 3.0").replace("four points", "longer")


def _finish(folder: Path, study) -> None:
    """Store a made-up row for every point of `study` (the store does not look inside)."""
    with store.ResultStore(folder, study, log=lambda _: None) as results:
        results.append([(k, p, {"status": "error", "error": "made up", "wall_s": 0.0}, None)
                        for k, p in zip(study.keys, study.points, strict=True)])
        results.compact()


def _keys(folder: Path) -> set[str]:
    import pyarrow.parquet as pq
    return set(pq.read_table(folder / store.RESULTS_FILE, columns=["key"])["key"].to_pylist())


def test_the_hash_is_of_the_points_and_settings_not_the_file():
    four, again, other = parse_study(FOUR), parse_study(FOUR_REWRITTEN), parse_study(OTHER)
    assert len(four.fingerprint) == 16 and int(four.fingerprint, 16) >= 0
    assert again.fingerprint == four.fingerprint          # layout, order, name: same study
    assert other.fingerprint != four.fingerprint          # another duration: another study
    fewer = parse_study(FOUR.replace("kg = [5e4, 2e5]", "kg = [5e4]"))
    assert fewer.fingerprint != four.fingerprint


def test_the_folder_records_the_study_hash(tmp_path):
    study = parse_study(FOUR)
    _finish(tmp_path, study)
    meta = json.loads((tmp_path / store.META_FILE).read_text())
    assert (meta["study"], meta["study_hash"]) == ("four points", study.fingerprint)


def test_another_study_is_refused_naming_both_and_the_folder(tmp_path):
    four, other = parse_study(FOUR), parse_study(OTHER)
    _finish(tmp_path, four)
    with pytest.raises(StoreError) as refused:
        store.ResultStore(tmp_path, other)
    message = str(refused.value)
    for named in (str(tmp_path), "'four points'", four.fingerprint, "'longer'",
                  other.fingerprint, "--overwrite"):
        assert named in message
    assert _keys(tmp_path) == set(four.keys)                # nothing touched
    assert not (tmp_path / store.LOCK_FILE).exists()        # and the lock is gone


def test_the_command_refuses_another_study_with_exit_2(tmp_path, capsys):
    folder, other_file = tmp_path / "out", tmp_path / "other.toml"
    _finish(folder, parse_study(FOUR))
    other_file.write_text(OTHER)
    assert cli.main(["sweep", str(other_file), "--out", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "'four points'" in err and "'longer'" in err and str(folder) in err
    assert _keys(folder) == set(parse_study(FOUR).keys)


def test_the_same_study_resumes_however_it_is_written(tmp_path, capsys):
    folder, again = tmp_path / "out", tmp_path / "again.toml"
    _finish(folder, parse_study(FOUR))
    again.write_text(FOUR_REWRITTEN)
    assert cli.main(["sweep", str(again), "--out", str(folder)]) == 0   # nothing left to run
    out = capsys.readouterr().out
    assert "4 points, 4 already finished" in out and "0 to run" in out
    assert _keys(folder) == set(parse_study(FOUR).keys)


def test_overwrite_deletes_the_old_results_first(tmp_path):
    four, other = parse_study(FOUR), parse_study(OTHER)
    _finish(tmp_path, four)
    (tmp_path / store.RUNS_DIR).mkdir()
    (tmp_path / store.RUNS_DIR / f"{four.keys[0]}.npz").write_bytes(b"old")
    with store.ResultStore(tmp_path, other, overwrite=True) as results:
        assert results.read().empty and results.finished_keys() == set()
    assert not (tmp_path / store.RESULTS_FILE).exists()
    assert not (tmp_path / store.RUNS_DIR).exists()
    assert json.loads((tmp_path / store.META_FILE).read_text())["study_hash"] == \
        other.fingerprint
    assert (tmp_path / "study.json").exists() is False
    assert (tmp_path / "study.toml").read_text() == OTHER


def test_overwrite_reaches_the_engine_from_the_command_line(tmp_path, monkeypatch):
    seen = {}

    def record(study, out, **options):
        seen.update(options)

    monkeypatch.setattr(engine, "run_sweep", record)
    study = tmp_path / "s.toml"
    study.write_text(FOUR)
    assert cli.main(["sweep", str(study), "--out", str(tmp_path / "o"), "--overwrite"]) == 0
    assert seen["overwrite"] is True
    assert cli.main(["sweep", str(study), "--out", str(tmp_path / "o")]) == 0
    assert seen["overwrite"] is False


def _forget_hash(folder: Path) -> None:
    """Make sweep.json as monopod wrote it before folders recorded their study's hash."""
    meta = json.loads((folder / store.META_FILE).read_text())
    del meta["study_hash"]
    (folder / store.META_FILE).write_text(json.dumps(meta))


def test_a_folder_from_before_hashes_resumes_its_own_points_only(tmp_path):
    four = parse_study(FOUR)
    _finish(tmp_path, four)
    _forget_hash(tmp_path)
    superset = parse_study(FOUR.replace("kg = [5e4, 2e5]", "kg = [5e4, 2e5, 4e5]"))
    with store.ResultStore(tmp_path, superset) as results:   # its points include the stored
        assert results.finished_keys() == set(four.keys)
    _forget_hash(tmp_path)
    with pytest.raises(StoreError, match=r"hash not recorded.*another study"):
        store.ResultStore(tmp_path, parse_study(OTHER))


def test_a_file_where_the_folder_should_be_is_named(tmp_path, capsys):
    blocker = tmp_path / "results"
    blocker.write_text("")
    with pytest.raises(StoreError, match=f"{blocker}: is a file, not a folder"):
        store.ResultStore(blocker, parse_study(FOUR))
    study = tmp_path / "s.toml"
    study.write_text(FOUR)
    assert cli.main(["sweep", str(study), "--out", str(blocker)]) == 2
    assert f"out folder {blocker}: is a file, not a folder" in capsys.readouterr().err


def test_an_unwritable_folder_is_named_with_the_reason(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(FOUR)
    assert cli.main(["sweep", str(study), "--out", "/proc/monopod-sweep"]) == 2
    err = capsys.readouterr().err
    assert "out folder /proc/monopod-sweep: cannot be made" in err and ".tmp" not in err


# --- the lock --------------------------------------------------------------------------
def test_the_lock_holds_pid_and_host_and_goes_with_the_store(tmp_path):
    lock = tmp_path / store.LOCK_FILE
    with store.ResultStore(tmp_path, parse_study(FOUR)):
        owner = json.loads(lock.read_text())
        assert (owner["pid"], owner["host"]) == (os.getpid(), socket.gethostname())
    assert not lock.exists()


@pytest.mark.parametrize("raised", [RuntimeError, KeyboardInterrupt])
def test_the_lock_is_removed_when_the_sweep_raises(tmp_path, raised):
    with pytest.raises(raised):
        with store.ResultStore(tmp_path, parse_study(FOUR)):
            raise raised()
    assert not (tmp_path / store.LOCK_FILE).exists()


def test_a_live_lock_is_refused_naming_pid_and_host(tmp_path):
    study = parse_study(FOUR)
    with store.ResultStore(tmp_path, study):
        with pytest.raises(StoreError) as refused:
            store.ResultStore(tmp_path, study)
    message = str(refused.value)
    assert "another sweep" in message
    assert f"pid {os.getpid()} on {socket.gethostname()}, running" in message
    assert not (tmp_path / store.LOCK_FILE).exists()


def _hold(folder: Path, then: str) -> subprocess.Popen:
    """A Python process that opens the folder's store, says 'held', then runs `then`."""
    code = textwrap.dedent(f"""
        import sys, time
        from monopod.sweep import parse_study, store
        s = store.ResultStore({str(folder)!r}, parse_study({FOUR!r}))
        print("held", flush=True)
        {then}
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            env=env)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_process_that_exits_without_closing_removes_its_lock(tmp_path):
    proc = _hold(tmp_path, "sys.exit(0)")
    assert proc.wait(timeout=60) == 0
    assert not (tmp_path / store.LOCK_FILE).exists()


def test_another_process_s_live_lock_is_refused_and_a_dead_one_s_taken_over(tmp_path):
    proc = _hold(tmp_path, "time.sleep(120)")
    try:
        with pytest.raises(StoreError, match=f"pid {proc.pid} on {socket.gethostname()}, "
                                             "running"):
            store.ResultStore(tmp_path, parse_study(FOUR))
    finally:
        proc.send_signal(signal.SIGKILL)    # no finally, no atexit: the lock stays behind
        proc.wait(timeout=60)
    assert json.loads((tmp_path / store.LOCK_FILE).read_text())["pid"] == proc.pid
    warnings = []
    with store.ResultStore(tmp_path, parse_study(FOUR), log=warnings.append):
        assert json.loads((tmp_path / store.LOCK_FILE).read_text())["pid"] == os.getpid()
    assert len(warnings) == 1
    assert f"pid {proc.pid} on {socket.gethostname()}, no longer running" in warnings[0]
    assert "taken over" in warnings[0]
    assert not (tmp_path / store.LOCK_FILE).exists()


def test_a_lock_from_another_machine_is_refused_and_an_old_empty_one_taken(tmp_path):
    lock = tmp_path / store.LOCK_FILE
    lock.write_text(json.dumps({"pid": 12345, "host": "elsewhere.example",
                                "started_utc": "2026-01-01T00:00:00Z"}))
    with pytest.raises(StoreError, match=f"pid 12345 on elsewhere.example.*delete {lock}"):
        store.ResultStore(tmp_path, parse_study(FOUR))
    lock.write_text("")          # what monopod left behind before locks held their owner
    warnings = []
    with store.ResultStore(tmp_path, parse_study(FOUR), log=warnings.append):
        pass
    assert warnings == [] and not lock.exists()


# --- file modes ------------------------------------------------------------------------
@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640), (0o002, 0o664)])
def test_every_file_follows_the_umask(tmp_path, umask, mode):
    study = parse_study(FOUR)
    previous = os.umask(umask)
    try:
        with store.ResultStore(tmp_path, study) as results:
            results.append([(study.keys[0], study.points[0], {"status": "ok", "wall_s": 0.0},
                             b"npz bytes")])
            part = next((tmp_path / store.PARTS_DIR).glob("*.parquet"))
            assert part.stat().st_mode & 0o777 == mode
            results.compact()
        _short_run().save(tmp_path / "run.npz")
    finally:
        os.umask(previous)
    for written in (store.RESULTS_FILE, store.META_FILE, "study.toml",
                    f"{store.RUNS_DIR}/{study.keys[0]}.npz", "run.npz"):
        assert (tmp_path / written).stat().st_mode & 0o777 == mode, written


def _short_run():
    from monopod import params, studies
    return studies.closed_loop("raibert", params.STIFF, h_des=0.33, xdot_des=0.8,
                               duration=0.05).result


def test_a_result_that_cannot_be_written_names_the_file_not_a_temporary_one():
    with pytest.raises(OSError) as failed:
        _short_run().save("/proc/monopod-run.npz")
    assert "/proc/monopod-run.npz: cannot be written" in str(failed.value)
    assert ".tmp" not in str(failed.value)


@pytest.mark.parametrize("where", ["results", "part"])
def test_results_stored_before_a_column_was_added_are_refused_by_name(tmp_path, where):
    """A folder of the same study written by a version without the apex-speed column (its
    speed_error_mps judged the apex speed) is refused with the cause named, whether its rows
    sit in results.parquet or in a part file left by an interrupted sweep."""
    import pyarrow.parquet as pq
    study = parse_study(FOUR)
    _finish(tmp_path, study)
    old = pq.read_table(tmp_path / store.RESULTS_FILE).drop_columns(["apex_speed_error_mps"])
    if where == "part":
        (tmp_path / store.RESULTS_FILE).unlink()
        pq.write_table(old, tmp_path / store.PARTS_DIR / "old.parquet")
    else:
        pq.write_table(old, tmp_path / store.RESULTS_FILE)
    with pytest.raises(StoreError, match=r"other columns .*another version of monopod"):
        store.ResultStore(tmp_path, study)
    assert not (tmp_path / store.LOCK_FILE).exists()
