"""Why xmp2_robust falls where it falls on the map (`map_xmp2.xmp2_robust.falls`): each fall
point run again with the programs it gave before the fall, and the optimal control problem's
answer to whether strides exist from the run's first apex to the nearest stride the envelope
holds on that ground (ocp.solve_start): a fall with such a start is the controller's.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from monopod.controllers.xmp2_robust import HEIGHT_CLEARANCE_M
from monopod.ocp.feasibility import Envelope, stride_exists
from monopod.ocp.solution import OcpFailed
from monopod.ocp.transition import solve_start
from monopod.params import TABLE4_ROBOT, make_terrain
from monopod.reproduce.envelope import TABLE as ENVELOPE_TABLE
from monopod.reproduce.runner import ReportRow
from monopod.studies import closed_loop

MISSED_ANGLE_DEG = 2.0
"""A touchdown this far (deg) from the angle commanded did not reach it (`falls`)."""
FALL_PROGRAMS = 4
"""Programs of xmp2_robust recorded before each of its falls on the map (`falls`)."""
START_STRIDES = (4, 5, 6)
"""Numbers of strides tried, in turn, for the optimal start from a fall point's first apex
to the nearest stride the envelope holds on its ground (`falls`, solve_start)."""


def robust_falls(part, out_dir: Path, duration_s: float) -> list[dict]:
    """xmp2_robust's fall points (map rows `part`) run again one by one for duration_s (s),
    with the programs it gave before the fall (FALL_PROGRAMS at most, _fall_program): the
    envelope's verdict, the fall's time (s), the programs, and whether the optimal control
    problem finds strides from the run's first apex to a stride the envelope holds there
    (`start`, _start_evidence)."""
    path = out_dir / ENVELOPE_TABLE
    envelope = Envelope.load(path) if path.is_file() else None
    out = []
    for r in part[part["status"] == "fell"].itertuples():
        run = closed_loop("xmp2_robust", make_terrain(None, kg=r.kg, max_lambda=r.max_lambda),
                          h_des=r.h_des, xdot_des=r.xdot_des, duration=duration_s)
        touchdowns = [(e.t, math.degrees(float(e.q[1])))
                      for e in run.result.events_of("touchdown")]
        apexes = [(g.t_apex, g.apex_height, g.apex_speed) for g in run.result.gaits
                  if math.isfinite(g.apex_height)]
        out.append({
            "kg": float(r.kg), "max_lambda": float(r.max_lambda), "h_des": float(r.h_des),
            "xdot_des": float(r.xdot_des), "envelope_verdict": r.envelope_verdict,
            "fell_at_s": None if run.fell_at is None else round(run.fell_at, 3),
            "programs": [_fall_program(k, touchdowns, apexes)
                         for k in run.controller.gait_log[:FALL_PROGRAMS]],
            "start": _start_evidence(envelope, r)})
    return out


def _nearest_held(envelope: Envelope, r) -> tuple[float, float] | None:
    """(h_des m, mean speed m/s) of the nearest stride the envelope holds on the ground of
    map row r: at the highest of the envelope's heights at or below r.h_des with a stride,
    the speed of its intervals nearest r.xdot_des; None without one."""
    heights = {float(p["h_des"]) for p in envelope.points}
    for h in sorted((h for h in heights if h <= r.h_des + 1e-9), reverse=True):
        node = envelope.node(r.kg, r.max_lambda, h, r.mu_s, r.mu_c, r.c_a, r.n)
        runs = node["intervals_mps"] if node is not None else []
        if runs:
            speeds = [min(max(r.xdot_des, low), high) for low, high in runs]
            return h, float(min(speeds, key=lambda v: abs(v - r.xdot_des)))
    return None


def _start_evidence(envelope: Envelope | None, r) -> dict:
    """Whether strides exist from the apex the map's run at row r starts at (h_des, ẋ_des,
    leg vertical: sim.flight_state) to the nearest stride the envelope holds on its ground
    (_nearest_held), each on fresh ground, within τ_max: solve_start with START_STRIDES
    strides in turn, the first that solves and re-simulates. `found`, the stride it ends in
    (m, m/s), the number of strides, IPOPT's status of each number tried (`statuses`), the
    effort (N² m² s), the lowest apex (m) and the leg's rate at each touchdown (deg/s;
    negative: the leg swings back, retraction); `found` None without an envelope stride to
    end in."""
    held = _nearest_held(envelope, r) if envelope is not None else None
    if held is None:
        return {"found": None}
    robot, terrain = TABLE4_ROBOT, make_terrain(None, kg=r.kg, max_lambda=r.max_lambda)
    end = stride_exists(robot, terrain, *held)
    evidence = {"end_h_m": held[0], "end_xdot_mps": held[1], "found": False, "strides": None,
                "end_status": end.status, "statuses": {}}
    if not end:
        return evidence
    for strides in START_STRIDES:
        try:
            start = solve_start(robot, terrain, float(r.h_des), float(r.xdot_des),
                                end.solution, strides=strides)
        except OcpFailed as exc:
            evidence["statuses"][str(strides)] = exc.status
            continue
        evidence["statuses"][str(strides)] = start.status
        apexes = [float(s["q"][-1][3] + s["q"][-1][0] * math.cos(s["q"][-1][1]))
                  for s in start.strides]
        rates = [round(math.degrees(float(s["qdot"][int(np.argmax(s["phase"] != 0))][1])), 1)
                 + 0.0 for s in start.strides]   # + 0.0: no "-0.0" for a leg at rest
        return {**evidence, "found": True, "strides": strides,
                "effort_N2m2s": round(start.effort, 3), "lowest_apex_m": round(min(apexes), 4),
                "touchdown_leg_rate_deg_s": rates}
    return evidence


def _fall_program(step, touchdowns: list[tuple], apexes: list[tuple]) -> dict:
    """One program (RobustStep) before a fall: the apex of the flight it is given for (m,
    m/s; none if the body did not rise), the touchdown angle commanded and the one the leg
    reached when the foot touched down (deg; touchdowns as (t, deg)), the stance work
    asked by (47) and the work the bounded stance torque gives over (50)'s sweep (J), the
    stance torque (Nm), whether it was saturated and the gait flagged unreachable."""
    after = [(t, g) for t, g in touchdowns if t > step.t_lo]
    until = after[0][0] if after else math.inf
    flight = [[round(h, 4), round(v, 3)] for t, h, v in apexes if step.t_lo < t < until]
    return {"apex_m_mps": flight[0] if flight else [],
            "gamma_td_deg": round(math.degrees(step.gamma_td), 2),
            "gamma_at_touchdown_deg": round(after[0][1], 2) if after else None,
            "E_m_s_J": round(step.E_m_s, 3),
            "torque_work_J": round(abs(step.tau_s * step.sweep), 3),
            "tau_s_Nm": round(step.tau_s, 2), "saturated": bool(step.saturated),
            "unreachable": bool(step.unreachable)}


def falls_row(falls: list[dict]) -> ReportRow:
    """Where xmp2_robust falls on the map, and what its programs before the fall show."""
    def where(f: dict) -> str:
        return f"k_g {f['kg']:g}, {_where_short(f)} ({f['envelope_verdict']})"

    def programs(f: dict) -> str:
        return "; ".join(
            ("apex " + (f"{p['apex_m_mps'][0]:.4f} m at {p['apex_m_mps'][1]:.2f} m/s"
                        if p["apex_m_mps"] else "none")
             + f", γ_td {p['gamma_td_deg']:+.1f} deg (reached "
             f"{p['gamma_at_touchdown_deg']:+.1f}), asked {p['E_m_s_J']:.2f} J, given "
             f"{p['torque_work_J']:.2f} J" + (" (saturated)" if p["saturated"] else ""))
            for p in f["programs"] if p["gamma_at_touchdown_deg"] is not None)

    short = [f for f in falls if any(p["saturated"] for p in f["programs"])]
    missed = [f for f in falls if any(
        p["gamma_at_touchdown_deg"] is not None
        and abs(p["gamma_at_touchdown_deg"] - p["gamma_td_deg"]) > MISSED_ANGLE_DEG
        for p in f["programs"])]
    lowest = [min((p["apex_m_mps"][0] for p in f["programs"] if p["apex_m_mps"]),
                  default=math.nan) for f in falls] or [math.nan]
    return ReportRow(
        claim="(xmp2_robust, not in the paper) on the map it never falls",
        ours=(f"fell at {len(falls)} points" + (": " if falls else "")
              + " | ".join(f"{where(f)}, fell at {fall_time(f['fell_at_s'])}: {programs(f)}"
                           for f in falls)),
        comment=("met" if not falls else
                 f"NOT met. At {len(short)} of the {len(falls)} points the stance torque was "
                 "at its bound before the fall (the ground took more per stance than the bound "
                 "gives over the sweep), at "
                 f"{sum(1 for f in falls if f['envelope_verdict'] != 'stride')} the envelope "
                 "has no stride; the apex of the flights before the fall was "
                 f"{np.nanmin(lowest):.4f}-{np.nanmax(lowest):.4f} m at its lowest (L = "
                 f"{TABLE4_ROBOT.L:g} m); at {len(missed)} the leg touched down more than "
                 f"{MISSED_ANGLE_DEG:g} deg from the angle commanded: the flight from so low "
                 "an apex is too short for the flight PD to swing the leg there, and the "
                 "saturated torque pushes the body forward over a leg behind the hip. Target "
                 "shaping cannot lower the apex target below the clearance floor (L plus "
                 f"{100 * HEIGHT_CLEARANCE_M:g} cm), where these starts already are. "
                 + _starts_text(falls)))


def _starts_text(falls: list[dict]) -> str:
    """What the optimal starts (`start` of each fall, _start_evidence) say of the falls."""
    found = [f for f in falls if f.get("start", {}).get("found")]
    tried = [f for f in falls if f.get("start", {}).get("found") is not None]
    if not tried:
        return "No start was solved (no envelope stride on these grounds to end in)."
    text = (f"From the run's first apex, the optimal control problem finds strides within "
            f"τ_max to the nearest stride the envelope holds on that ground at {len(found)} "
            f"of the {len(tried)} points tried (`start`)")
    if found:
        rates = [v for f in found for v in f["start"]["touchdown_leg_rate_deg_s"]]
        text += (": " + "; ".join(
            f"{_where_short(f)} to {f['start']['end_h_m']:g} m at "
            f"{f['start']['end_xdot_mps']:g} m/s in {f['start']['strides']} strides, apex "
            f"down to {f['start']['lowest_apex_m']:.4f} m" for f in found)
            + f". Their leg lands with a rate of {max(rates):.0f} to {min(rates):.0f} "
            "deg/s "
            "(negative: swinging back, retraction), where the flight PD (5) of xmp2_robust's "
            "program holds one angle. At these points neither τ_max nor the ground forces "
            "the fall (the optimum knows the ground; xmp2_robust meets it at the first "
            "touchdown): it is the controller's")
    missing = [f for f in tried if not f["start"]["found"]]
    if missing:
        text += (". Not found at " + "; ".join(
            f"{_where_short(f)} (" + (", ".join(
                f"{n} strides: {status}" for n, status in f["start"]["statuses"].items())
                or f"no end stride: {f['start']['end_status']}") + ")" for f in missing))
    return text + "."


def _where_short(f: dict) -> str:
    """A fall point in a few words: max λ, h_des (m), ẋ_des (m/s)."""
    return f"max λ {f['max_lambda']:g}, {f['h_des']:g} m, {f['xdot_des']:g} m/s"


def fall_time(t) -> str:
    """A fall's time (s) as text, or "no fall"."""
    return "no fall" if t is None else f"{t:.2f} s"
