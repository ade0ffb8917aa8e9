"""SimResult persistence (.npz round trip, CSV export) and the typed error."""
import csv
import json
from dataclasses import asdict

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import SOFT, TABLE4_ROBOT
from monopod.results import BOOKS, RESULT_FORMAT_VERSION, SimResult


@pytest.fixture(scope="module")
def run():
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    return S.simulate(TABLE4_ROBOT, SOFT, FixedPDController(0.06, stance_torque=-0.8), ini,
                      0.6, Targets(0.33, 0.8), options=S.SimOptions(max_gaits=2))


def test_npz_round_trip(run, tmp_path):
    path = tmp_path / "run.npz"
    run.save(path)
    back = SimResult.load(path)
    for name in SimResult.ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    assert [(e.t, e.kind) for e in back.events] == [(e.t, e.kind) for e in run.events]
    np.testing.assert_equal([asdict(g) for g in back.gaits], [asdict(g) for g in run.gaits])
    assert back.status == run.status and back.model == "DM"


def test_csv_export(run, tmp_path):
    path = tmp_path / "run.csv"
    run.to_csv(path)
    rows = list(csv.reader(path.open()))
    assert len(rows) == len(run.t) + 1
    header = rows[0]
    assert header[0] == "t_s" and "F_g_N" in header and f"{BOOKS[0]}_J" in header
    k = len(rows) // 2
    assert float(rows[k][header.index("F_g_N")]) == pytest.approx(run.F_g[k - 1])
    ev = list(csv.reader((tmp_path / "run_events.csv").open()))
    assert len(ev) == len(run.events) + 1
    gaits = list(csv.reader((tmp_path / "run_gaits.csv").open()))
    assert len(gaits) == len(run.gaits) + 1 and "apex_height" in gaits[0]


def test_shapes_and_books(run):
    n = len(run.t)
    assert run.q.shape == run.qdot.shape == run.qddot.shape == (n, 4)
    assert run.energy.shape == (n, len(BOOKS)) and run.mode.shape == (n,)
    assert np.all(np.diff(run.t) >= 0)
    assert run.balance_residual().shape == (n,)
    assert set(run.mode_names()) >= {"flight"}


# --- loading what is not a result: one ValueError naming the file -----------------------
def _rewrite(path, **changes):
    """The archive at path with members replaced (None: removed), written back."""
    with np.load(path, allow_pickle=False) as data:
        members = {k: data[k] for k in data.files}
    for key, value in changes.items():
        if value is None:
            members.pop(key)
        else:
            members[key] = value
    with open(path, "wb") as f:
        np.savez_compressed(f, **members)


@pytest.fixture
def saved(run, tmp_path):
    path = tmp_path / "run.npz"
    run.save(path)
    return path


def _refused(path, match):
    with pytest.raises(ValueError, match=match) as info:
        SimResult.load(path)
    assert str(path) in str(info.value)
    assert type(info.value) is ValueError


def test_save_writes_the_format_version_and_exactly_the_given_path(run, tmp_path):
    path = tmp_path / "run.result"            # no .npz appended
    run.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["run.result"]
    with np.load(path, allow_pickle=False) as data:
        assert int(data["format_version"]) == RESULT_FORMAT_VERSION == 1
    assert SimResult.load(path).model == "DM"


def test_a_truncated_file_is_refused(saved):
    data = saved.read_bytes()
    for cut in (len(data) // 2, len(data) - 30, 100):
        saved.write_bytes(data[:cut])
        _refused(saved, "truncated or corrupt|cannot be read")


def test_an_empty_file_is_refused(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    _refused(path, "cannot be read as a .npz archive")


def test_a_foreign_npz_is_refused_naming_the_keys(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.arange(3), y=np.ones(2))
    _refused(path, r"missing \[.*'meta'.*'t'.*\], unexpected \['x', 'y'\]")


def test_a_npy_file_is_refused(tmp_path):
    path = tmp_path / "array.npy"
    np.save(path, np.zeros(5))
    _refused(path, "a single .npy array, not a .npz archive")


def test_random_bytes_are_refused(tmp_path):
    path = tmp_path / "noise.npz"
    path.write_bytes(np.random.default_rng(1).bytes(4096))
    _refused(path, "not a .npz archive")


def test_a_pickled_member_is_never_unpickled(saved):
    _rewrite(saved, meta=np.array([{"model": "DM"}], dtype=object))
    _refused(saved, "truncated or corrupt")


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no_such\.npz"):
        SimResult.load(tmp_path / "no_such.npz")


def test_a_folder_is_refused(tmp_path):
    (tmp_path / "folder.npz").mkdir()
    _refused(tmp_path / "folder.npz", "cannot be read as a .npz archive")


@pytest.mark.parametrize("name, rows, cols", [("tau", -1, None), ("q", -1, 4), ("energy", 0, 3),
                                              ("body_vel", 0, 3), ("mode", 1, None)])
def test_arrays_of_inconsistent_lengths_are_refused(run, saved, name, rows, cols):
    """Every per-sample array has N = len(t) rows; 2-D ones their column count."""
    value = getattr(run, name)
    n = len(run.t) + rows
    value = np.resize(value, (n,) if cols is None else (n, cols))
    _rewrite(saved, **{name: value})
    _refused(saved, f"{name} has shape")


def test_a_non_numeric_array_is_refused(saved):
    _rewrite(saved, F_g=np.array(["a", "b"]))
    _refused(saved, "F_g has dtype")


def test_a_version_from_the_future_is_refused(saved):
    _rewrite(saved, format_version=np.array(RESULT_FORMAT_VERSION + 1))
    _refused(saved, f"format version {RESULT_FORMAT_VERSION + 1}: this monopod reads")


def test_a_file_from_before_format_versions_loads(run, saved):
    """No format_version: written before versions existed, with version 1's layout."""
    _rewrite(saved, format_version=None)
    back = SimResult.load(saved)
    np.testing.assert_array_equal(back.q, run.q)
    assert len(back.gaits) == len(run.gaits)


@pytest.mark.parametrize("meta, match", [("{not json", "JSONDecodeError"),
                                         ('{"model": "DM"}', "KeyError"),
                                         ('{"model": "XX", "status": "complete", "stats": {}, '
                                          '"events": [], "gaits": []}', "neither 'DM'")])
def test_malformed_meta_is_refused(saved, meta, match):
    _rewrite(saved, meta=np.array(meta))
    _refused(saved, match)


def test_malformed_events_and_gaits_are_refused(saved):
    with np.load(saved, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
    for change, match in ((lambda m: m["events"][0].update(kind="explosion"), "explosion"),
                          (lambda m: m["events"][0].update(q=[1, 2]), "4 elements"),
                          (lambda m: m["gaits"][0].update(colour="red"), "colour")):
        broken = json.loads(json.dumps(meta))
        change(broken)
        _rewrite(saved, meta=np.array(json.dumps(broken)))
        _refused(saved, match)
