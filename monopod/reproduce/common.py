"""Helpers shared by the closed-loop reproductions (Figs. 2, 10-13)."""
from __future__ import annotations

from monopod.reproduce.schedules import APEX_TOLERANCE_M, SETTLE_GAITS, SPEED_TOLERANCE_MPS


def fmt_errors(e: dict) -> str:
    """'apex 1.2 mm, speed 0.012 m/s, settled in 4 gaits' (or 'fell')."""
    if e["fell"]:
        return "fell"
    if e["apex_error_m"] is None:
        return f"only {e['gaits']} gaits"
    settle = "never settled" if e["settle_gaits"] is None else f"settled in {e['settle_gaits']} gaits"
    return (f"apex {1e3 * e['apex_error_m']:.1f} mm, speed {e['speed_error_mps']:.3f} m/s, "
            f"{settle}")


ACCEPTANCE = (f"within {SETTLE_GAITS} gaits after each change: apex error < "
              f"{1e3 * APEX_TOLERANCE_M:.0f} mm and speed error < {SPEED_TOLERANCE_MPS} m/s, no fall")


def summary_entry(e: dict) -> dict:
    """The summary.json keys of one segment (issue 4) plus gaits-to-settle."""
    return {"apex_error_m": e["apex_error_m"], "speed_error_mps": e["speed_error_mps"],
            "fell": e["fell"], "settle_gaits": e["settle_gaits"], "accepted": e["accepted"]}
