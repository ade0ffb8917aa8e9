"""The committed envelope and controller map agree: every gait a controller holds on the map
(accepted, |τ| ≤ τ_max) is at a set point where the envelope solved a stride, and each map
row's verdict is the envelope's. Read from the committed tables, recomputed here from their
columns (not by the reproduction's own functions)."""
import json
import math
from pathlib import Path

import pandas as pd
import pytest

from monopod.params import TABLE4_ROBOT

REPRODUCTION = Path(__file__).resolve().parents[2] / "reproduction"
NODE = ("kg", "max_lambda", "h_des", "mu_s", "mu_c", "c_a", "n")


@pytest.fixture(scope="module")
def tables():
    envelope = pd.read_parquet(REPRODUCTION / "envelope.parquet")
    mapped = pd.read_parquet(REPRODUCTION / "map_xmp2.parquet")
    return envelope[envelope["allow_slip"]], mapped


def _runs(envelope, row) -> list:
    """The [low, high] runs with a stride of the row's node (the slip search)."""
    same = [e for e in envelope.itertuples(index=False)
            if all(math.isclose(getattr(e, k), getattr(row, k), rel_tol=1e-6) for k in NODE)]
    assert len(same) == 1, f"{len(same)} envelope rows for {row}"
    return json.loads(same[0].intervals_mps)


def test_every_held_gait_has_a_stride(tables):
    envelope, mapped = tables
    held = mapped[mapped["accepted"].fillna(False).astype(bool) & (mapped["status"] == "ok")
                  & (mapped["max_abs_torque_Nm"] <= TABLE4_ROBOT.tau_max * (1 + 1e-9))]
    assert len(held) > 100       # the map holds gaits at most of its points
    outside = [(r.controller, r.kg, r.max_lambda, r.h_des, r.xdot_des)
               for r in held.itertuples(index=False)
               if not any(low - 1e-9 <= r.xdot_des <= high + 1e-9
                          for low, high in _runs(envelope, r))]
    assert outside == []
    # the envelope starts from the held gaits of the controllers not told the terrain
    # (tracking holds the envelope's own strides)
    summary = json.loads((REPRODUCTION / "summary.json").read_text())["envelope"]
    assert summary["held_outside"] == 0
    assert summary["held_gaits"] == int((held["controller"] != "tracking").sum())


def test_the_maps_verdicts_are_the_envelopes(tables):
    envelope, mapped = tables
    for r in mapped.drop_duplicates([*NODE, "xdot_des"]).itertuples(index=False):
        inside = any(low - 1e-9 <= r.xdot_des <= high + 1e-9
                     for low, high in _runs(envelope, r))
        assert (r.envelope_verdict == "stride") == inside, r
        assert r.envelope_verdict in ("stride", "none_found", "infeasible")
