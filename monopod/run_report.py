"""What a closed-loop run reports (`monopod simulate`): its verdict in one line, its gait
table, and its files (the gaits and the verdict as JSON, the SimResult as .npz). The
acceptance the verdict applies is monopod.studies' (its module docstring)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from monopod.studies import (
    APEX_TOLERANCE_M,
    SETTLE_GAITS,
    SPEED_TOLERANCE_MPS,
    TAIL_GAITS,
    ClosedLoopRun,
    plural,
    segment_errors,
)

VERDICT_OUTCOMES = {
    "held": "every gait from some gait on is within the acceptance's tolerances of the set "
            "point, and the robot did not fall",
    "unreachable": "not held, and the controller flagged its last gaits unreachable (the set "
                   "point beyond τ_max): the gait it holds instead is given",
    "not held": "not held, and the controller did not flag the set point unreachable",
    "fell": "the robot fell (`fall_time`)",
    "stopped": "the simulator stopped before the end (its error), without a fall",
    "interrupted": "Ctrl-C or SIGTERM stopped the run: no verdict",
}
"""What `Verdict.outcome` can be."""


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """A closed-loop run in one line: held, unreachable, not held, fell at t, stopped or
    interrupted, and whether the acceptance (module docstring) is met.

    Parameters
    ----------
    outcome : str
        A key of VERDICT_OUTCOMES.
    accepted : bool
        Every segment met the acceptance (`segment_errors`).
    fell_at_s : float or None
        The fall time (s, `fall_time`), None without a fall.
    apex_height_m, mean_speed_mps, apex_speed_mps : float or None
        The gait held at the end, averaged over the last TAIL_GAITS gaits of the last
        segment (None with fewer gaits): the apex height (m), the mean forward speed of the
        strides (m/s, the speed the acceptance judges) and the body's forward speed at the
        apex (m/s, the one the controllers aim at).
    settle_gaits : int or None
        Gaits of the last segment until every later gait is within the tolerances.
    line : str
        The one line `monopod simulate` prints last.
    """

    outcome: str
    accepted: bool
    fell_at_s: float | None
    apex_height_m: float | None
    mean_speed_mps: float | None
    apex_speed_mps: float | None
    settle_gaits: int | None
    line: str

    def to_dict(self) -> dict:
        """The verdict as JSON-ready values (`monopod simulate --json`'s "verdict")."""
        return {"outcome": self.outcome, "accepted": self.accepted,
                "fell_at_s": self.fell_at_s, "apex_height_m": self.apex_height_m,
                "mean_speed_mps": self.mean_speed_mps, "apex_speed_mps": self.apex_speed_mps,
                "settle_gaits": self.settle_gaits,
                "line": self.line}


def verdict(run: ClosedLoopRun) -> Verdict:
    """The run's verdict (VERDICT_OUTCOMES) against the acceptance of the module docstring.

    Parameters
    ----------
    run : ClosedLoopRun

    Returns
    -------
    Verdict
    """
    errors = segment_errors(run)
    accepted = all(e["accepted"] for e in errors.values())
    last = run.study.segments[-1]
    rows = [r for r in run.gait_rows() if r["segment"] == last.key]
    tail = rows[-TAIL_GAITS:] if len(rows) >= TAIL_GAITS else []
    apex = float(np.mean([r["apex_height_m"] for r in tail])) if tail else None
    mean_speed = (float(np.mean([r["mean_speed_mps"] for r in tail
                                 if r["mean_speed_mps"] is not None])) if tail else None)
    apex_speed = float(np.mean([r["apex_speed_mps"] for r in tail])) if tail else None
    settle = errors[last.key]["settle_gaits"]
    held = bool(rows) and settle is not None and not run.fell
    set_point = f"h_des {last.h_des:g} m, xdot_des {last.xdot_des:g} m/s"
    acceptance = (f"acceptance {'met' if accepted else 'NOT met'} (apex within "
                  f"{1e3 * APEX_TOLERANCE_M:g} mm and mean speed within "
                  f"{SPEED_TOLERANCE_MPS:g} m/s of the set point within {SETTLE_GAITS} gaits, "
                  "no fall)")
    held_gait = ("" if apex is None else
                 f"apex {apex:.4f} m, mean speed {mean_speed:.4f} m/s (apex speed "
                 f"{apex_speed:.4f} m/s; means of the last {TAIL_GAITS} gaits)")
    if run.interrupted:
        outcome, text = "interrupted", f"{run.status}: no verdict"
    elif run.fell:
        outcome, text = "fell", f"fell at t = {run.fell_at:.3f} s; {acceptance}"
    elif run.error is not None:
        outcome, text = "stopped", f"simulator stopped ({run.result.status}); {acceptance}"
    elif held:
        outcome = "held"
        text = (f"held {set_point}: settled after {plural(settle, 'gait')}"
                + (f", {held_gait}" if held_gait else "") + f"; {acceptance}")
    elif any(r["unreachable"] for r in rows[-TAIL_GAITS:]):
        outcome = "unreachable"
        text = (f"unreachable {set_point}: the gait held instead is "
                + (held_gait or "not settled") + f"; {acceptance}")
    else:
        outcome = "not held"
        text = (f"not held {set_point}"
                + (f": {held_gait}" if held_gait else f": {plural(len(rows), 'gait')}, "
                   f"fewer than the {TAIL_GAITS} the errors need") + f"; {acceptance}")
    return Verdict(outcome=outcome, accepted=accepted, fell_at_s=run.fell_at,
                   apex_height_m=apex, mean_speed_mps=mean_speed, apex_speed_mps=apex_speed,
                   settle_gaits=settle,
                   line=f"verdict: {text}")


def reported_rows(run: ClosedLoopRun, outcome: str) -> list[dict]:
    """`run.gait_rows()` as `monopod simulate` reports them: 'unreachable' is the
    controller's flag only where the run did not hold its set point (a held run never says
    unreachable, whatever the controller aimed at on the way).

    Parameters
    ----------
    run : ClosedLoopRun
    outcome : str
        The run's verdict outcome (VERDICT_OUTCOMES).

    Returns
    -------
    list of dict
    """
    rows = run.gait_rows()
    if outcome == "held":
        for row in rows:
            if row["unreachable"] is not None:
                row["unreachable"] = False
    return rows


def print_gait_table(run: ClosedLoopRun, *, every: int = 1) -> None:
    """Print the apex table of a run, gaits numbered as in its SimResult.

    Parameters
    ----------
    run : ClosedLoopRun
    every : int
        Print every `every`-th row.
    """
    rows = reported_rows(run, verdict(run).outcome)
    gaits = run.result.gaits
    span = f"gaits 0-{gaits[-1].index}" if gaits else "no gait"
    print(f"{run.controller_name}: {plural(len(gaits), 'gait')} simulated ({span}; "
          "gait j: the flight after liftoff j-1, its apex, the stance to liftoff j), "
          f"{len(rows)} with an apex in flight listed"
          + (f" up to the fall at t = {run.fell_at:.3f} s (FELL)" if run.fell else "")
          + (f"; simulator stopped: {run.error}" if run.error else "")
          + "; mean m/s: the mean forward speed of the stride ending at the apex (judged), "
          "apex m/s: the body's forward speed at the apex")
    print(f"{'gait':>4} {'t_apex s':>9} {'apex m':>8} {'h_des':>6} {'mean m/s':>9} "
          f"{'apex m/s':>9} {'xdot_des':>8} {'terrain':>10} {'unreachable':>11}")
    for r in rows[::every]:
        flag = {None: "-", True: "yes", False: "no"}[r["unreachable"]]
        mean = "-" if r["mean_speed_mps"] is None else f"{r['mean_speed_mps']:.4f}"
        print(f"{r['gait']:>4} {r['t_apex_s']:9.3f} {r['apex_height_m']:8.4f} {r['h_des_m']:6.3f} "
              f"{mean:>9} {r['apex_speed_mps']:9.4f} {r['xdot_des_mps']:8.3f} "
              f"{r['terrain']:>10} {flag:>11}")


def save_gaits_json(run: ClosedLoopRun, path: Path) -> None:
    """Write the per-gait summary of a run as JSON (written to a temporary name, then
    renamed), creating the folder.

    Parameters
    ----------
    run : ClosedLoopRun
    path : Path
        The .json file: {"complete": false when the run was interrupted, "stage": where an
        interrupted run stopped ({"t_s", "duration_s"}) or null, "status": `run.status`,
        "verdict": `verdict(run).to_dict()`, "gaits": a list of objects with the keys of
        GAIT_ROW_FIELDS (`reported_rows`)}.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    judged = verdict(run)
    stage = ({"t_s": float(run.result.t[-1]) if len(run.result.t) else 0.0,
              "duration_s": run.study.duration} if run.interrupted else None)
    document = {"complete": not run.interrupted, "stage": stage, "status": run.status,
                "verdict": judged.to_dict(), "gaits": reported_rows(run, judged.outcome)}
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(json.dumps(document, indent=1) + "\n")
    temporary.replace(path)


def save_npz(run: ClosedLoopRun, path: Path) -> None:
    """Write the run's SimResult (`SimResult.save`, read back by `SimResult.load`), creating
    the folder.

    Parameters
    ----------
    run : ClosedLoopRun
    path : Path
        The .npz file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    run.result.save(path)
