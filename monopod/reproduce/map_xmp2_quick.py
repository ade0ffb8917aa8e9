"""`make reproduce FIGS=map_xmp2_quick`: the x-MP-II map (map_xmp2) on its small grid."""
from __future__ import annotations

from pathlib import Path

from monopod.reproduce.map_xmp2 import QUICK_GRID, run_map
from monopod.reproduce.runner import FigureResult


def run(out_dir: Path) -> FigureResult:
    """QUICK_GRID into out_dir (map_xmp2_quick.png, map_xmp2_quick.parquet)."""
    return run_map(out_dir, "map_xmp2_quick", QUICK_GRID)
