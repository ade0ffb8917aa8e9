"""SimResult persistence (.npz round trip, CSV export) and the typed error."""
import csv
from dataclasses import asdict

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import SOFT, TABLE4_ROBOT
from monopod.results import BOOKS, SimResult


@pytest.fixture(scope="module")
def run():
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    return S.simulate(TABLE4_ROBOT, SOFT, FixedPDController(0.06, stance_torque=-0.8), ini,
                      0.6, Targets(0.33, 0.8), S.SimOptions(max_gaits=2))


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
