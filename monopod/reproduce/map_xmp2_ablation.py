"""`make reproduce FIGS=map_xmp2_ablation`: what each part of xmp2_robust buys on the
controller map.

The map's GRID (monopod.reproduce.map_xmp2, DURATION_S from the apex at the set point) for
xmp2_robust with all its parts and with each part of RobustParts turned off in turn (one
sweep, the sweep's `parts_off` key). Per variant: points, accepted, fell, the gaits flagged
`unreachable` in the runs' tails, and the same at the points where the OCP envelope has a
`stride` (its table beside summary.json; run `envelope` first).

It runs the whole grid, not only the stride points (a shorter run): some parts buy their
falls off the stride points (`low_speed` and `guards` at ẋ_des near 0 and on the softest
ground, where the envelope has none), and at the stride points alone such a part would
read as buying nothing.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from monopod.controllers.xmp2_robust import RobustParts
from monopod.reproduce.map_xmp2 import DURATION_S, GRID, envelope_verdicts
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sweep.engine import run_sweep

ALL_PARTS = "all_parts"
"""The summary key of the controller with every part on."""


def study(grid: dict) -> dict:
    """The sweep study: xmp2_robust over `grid` (as map_xmp2.study), with no part off and
    with each part of RobustParts off."""
    return {"study": {"name": "map_xmp2_ablation", "kind": "simulate", "duration": DURATION_S},
            "grid": {"controller": ["xmp2_robust"], **grid,
                     "parts_off": ["", *RobustParts.parts()]}}


def run(out_dir: Path) -> FigureResult:
    """Sweep the variants over map_xmp2.GRID and count what each part buys.

    Parameters
    ----------
    out_dir : Path
        The folder with the envelope's table (for the `stride` points).

    Returns
    -------
    FigureResult
        Summary: per variant (ALL_PARTS, or the part turned off) points, accepted, fell,
        unreachable_gaits and the same under `stride` (the envelope's stride points); the
        grid and the wall time (s). One report row.
    """
    with tempfile.TemporaryDirectory(prefix="map_xmp2_ablation-") as folder:
        outcome = run_sweep(study(GRID), folder, progress=False,
                            log=lambda line: print(line, flush=True))
    table = outcome.table.copy()
    table["envelope_verdict"] = envelope_verdicts(table, out_dir)
    summary = {(off or ALL_PARTS): _counts(table[table["parts_off"] == off])
               for off in ["", *RobustParts.parts()]}
    summary["grid"] = {k: list(v) for k, v in GRID.items()}
    summary["wall_s"] = round(outcome.run_s, 1)
    return FigureResult(key="map_xmp2_ablation", summary=summary, rows=[_row(summary)])


def _counts(part) -> dict:
    """points, accepted, fell, unreachable_gaits; the same at the envelope's stride points."""
    def counts(rows) -> dict:
        return {"points": len(rows),
                "accepted": int(rows["accepted"].fillna(False).astype(bool).sum()),
                "fell": int((rows["status"] == "fell").sum()),
                "unreachable_gaits": int(rows["unreachable_gaits"].fillna(0).sum())}
    return {**counts(part), "stride": counts(part[part["envelope_verdict"].eq("stride")])}


def _row(summary: dict) -> ReportRow:
    full = summary[ALL_PARTS]

    def line(key: str) -> str:
        c = summary[key]
        return (f"{key}: accepted {c['accepted']}/{c['points']}, fell {c['fell']}; at the "
                f"stride points {c['stride']['accepted']}/{c['stride']['points']}, fell "
                f"{c['stride']['fell']}")

    parts = RobustParts.parts()
    idle = [p for p in parts if summary[p]["accepted"] >= full["accepted"]
            and summary[p]["fell"] <= full["fell"]
            and summary[p]["stride"]["accepted"] >= full["stride"]["accepted"]]
    return ReportRow(
        claim="(robust x-MP-II on the map, one part off at a time) what each part buys",
        ours="; ".join(line(k) for k in (ALL_PARTS, *parts)),
        comment=("Off, each part falls back to what Table 2 does there (RobustParts). "
                 + (f"Parts that buy nothing on the map (as many accepted, no more falls "
                    f"without them): {', '.join(idle)}."
                    if idle else "Every part buys accepted points or fewer falls.")))
