"""Helpers shared by the closed-loop reproductions (Figs. 2, 10-13)."""
from __future__ import annotations

from itertools import pairwise

from monopod import studies
from monopod.studies import (
    APEX_TOLERANCE_M,
    SETTLE_GAITS,
    SPEED_TOLERANCE_MPS,
    Study,
    first_settled,
    plural,
    speed_within,
)

_STUDY_RUNS: dict = {}


def study_run(controller_name: str, study: Study, **controller_options):
    """studies.run_study, kept for the process: Figs. 10 and 13 share the Fig. 10 runs."""
    key = (controller_name, study, tuple(sorted(controller_options.items())))
    if key not in _STUDY_RUNS:
        _STUDY_RUNS[key] = studies.run_study(controller_name, study, **controller_options)
    return _STUDY_RUNS[key]


def fmt_errors(e: dict) -> str:
    """'apex 1.2 mm, mean speed 0.012 m/s, settled in 4 gaits' (or 'fell'): the acceptance's
    errors (studies.segment_errors; the speed error is the mean forward speed's)."""
    if e["fell"]:
        return "fell"
    if e["apex_error_m"] is None:
        return f"only {e['gaits']} gaits"
    settle = ("never settled" if e["settle_gaits"] is None
              else f"settled in {gaits(e['settle_gaits'])}")
    return (f"apex {1e3 * e['apex_error_m']:.1f} mm, mean speed {e['speed_error_mps']:.3f} "
            f"m/s, {settle}")


def gaits(n: int) -> str:
    """'1 gait', '3 gaits'."""
    return plural(n, "gait")


def trend(values: list[float]) -> str:
    """'grows' / 'falls' (strictly, in order) or 'is not monotonic'."""
    pairs = list(pairwise(values))
    if all(b > a for a, b in pairs):
        return "grows"
    if all(b < a for a, b in pairs):
        return "falls"
    return "is not monotonic"


def speed_settle_gaits(rows: list[dict], tolerance: float = SPEED_TOLERANCE_MPS, *,
                       speed: str = "mean") -> int | None:
    """Gaits (apex rows) before every later speed is within tolerance of its set point (m/s):
    the stride's mean forward speed (speed 'mean', the acceptance's: studies.speed_within)
    or the body's speed at the apex ('apex', the speed the paper's figures plot); None if
    never."""
    if speed == "apex":
        return first_settled([abs(r["apex_speed_mps"] - r["xdot_des_mps"]) < tolerance
                              for r in rows])
    return first_settled([speed_within(r, r["xdot_des_mps"], tolerance) for r in rows])


ACCEPTANCE = (f"within {SETTLE_GAITS} gaits after each change: apex error < "
              f"{1e3 * APEX_TOLERANCE_M:.0f} mm and mean-speed error < {SPEED_TOLERANCE_MPS} "
              "m/s, no fall")


def summary_entry(e: dict) -> dict:
    """The summary.json keys of one segment (studies.segment_errors) plus gaits-to-settle:
    speed_error_mps is the mean forward speed's, apex_speed_error_mps the apex speed's."""
    return {"apex_error_m": e["apex_error_m"], "speed_error_mps": e["speed_error_mps"],
            "apex_speed_error_mps": e["apex_speed_error_mps"],
            "fell": e["fell"], "settle_gaits": e["settle_gaits"], "accepted": e["accepted"]}
