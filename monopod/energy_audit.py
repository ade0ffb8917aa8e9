"""The energy audit of x-MP-II's (47): where the energy goes between an accepted liftoff,
at which (47) aims the mechanical energy, and the apex of the flight after it (J, per gait;
`make reproduce FIGS=fig10` reports it). Units: J, s."""
from __future__ import annotations

import math

import numpy as np

from monopod import functions
from monopod.studies import ClosedLoopRun, robot_for, targets_schedule

BREAKDOWN_TERMS = ("lo_miss", "actuator", "hip_damping", "leg_damping", "body_height",
                   "leg_state", "body_speed", "residual")
"""Keys of apex_energy_breakdown rows (J); see its docstring."""


def apex_energy_breakdown(run: ClosedLoopRun) -> list[dict]:
    """Where the energy goes between an accepted x-MP-II liftoff, at which (47) aims the DM's
    mechanical energy E at E_des^j, and the apex of the following flight (J, per gait).

    From the books over t_lo … t_apex: actuator (the flight PD's work, (5)), hip_damping and
    leg_damping (losses, ≥ 0). At the two ends, from the generated dm_energy: lo_miss =
    E(t_lo) − E_des^j; and at the apex E(t_apex) − E_des^j split into body_height
    (M g (y − h_des)), body_speed (½ M |v|² − ½ M ẋ_des²: the speed shortfall when < 0) and
    leg_state (the leg's energy minus its energy in (43)'s desired state: swing, extension,
    its own speed). E_des^j is (43) (the DM in the desired apex state with the new γ_td^j)
    for both energy models, so the terms are comparable. residual = lo_miss + actuator −
    hip_damping − leg_damping − (body_height + body_speed + leg_state), the integration error
    (the flight has no ground work).

    Parameters
    ----------
    run : ClosedLoopRun
        A run of x-MP-II (either energy model) on compliant ground.

    Returns
    -------
    list of dict
        Per accepted liftoff with an apex before any fall: ``gait``, ``t_lo`` (s),
        ``t_apex`` (s), ``segment`` and the BREAKDOWN_TERMS (J).
    """
    if not hasattr(run.controller, "steps"):
        raise ValueError(f"run.controller = {run.controller_name}: the breakdown needs "
                         "x-MP-II steps")
    res, robot = run.result, robot_for(run.study.segments[0].terrain)
    energy = functions.load("dm_energy")
    names = functions.param_names("dm_energy")
    full = np.array(robot.vector())
    body = full.copy()
    body[[names.index(n) for n in ("m_l", "I_l", "k")]] = 0.0  # the body point mass alone

    def split(q, qd):
        """(body kinetic, body potential, whole DM) energies (J)."""
        kb, pb = (float(v) for v in energy(q, qd, body))
        k, p = (float(v) for v in energy(q, qd, full))
        return kb, pb, k + p

    targets = targets_schedule(run.study)
    steps = {round(s.t_lo, 9): s for s in run.controller.steps}
    books = {name: res.book(name) for name in ("actuator", "hip_damping", "leg_damping")}
    rows = []
    for g in res.gaits:
        step = steps.get(round(g.t_start, 9))
        if step is None or not math.isfinite(g.t_apex) or g.t_apex <= g.t_start:
            continue
        if run.fell_at is not None and g.t_apex > run.fell_at:
            break
        i_lo, i_ap = (int(np.argmin(np.abs(res.t - t))) for t in (g.t_start, g.t_apex))
        tg = targets(g.t_start)
        desired_q = [robot.L, step.gamma_td, 0.0, tg.h_des - robot.L * math.cos(step.gamma_td)]
        kd, pd_, E_des = split(desired_q, [0.0, 0.0, tg.xdot_des, 0.0])          # (43)
        E_lo = split(res.q[i_lo], res.qdot[i_lo])[2]
        kb, pb, E_ap = split(res.q[i_ap], res.qdot[i_ap])
        row = {"gait": g.index, "t_lo": g.t_start, "t_apex": g.t_apex,
               "segment": run.study.segment_at(g.t_apex).key,
               "lo_miss": E_lo - E_des,
               **{name: float(b[i_ap] - b[i_lo]) for name, b in books.items()},
               "body_height": pb - pd_, "body_speed": kb - kd,
               "leg_state": (E_ap - kb - pb) - (E_des - kd - pd_)}
        row["residual"] = (row["lo_miss"] + row["actuator"] - row["hip_damping"]
                           - row["leg_damping"] - (E_ap - E_des))
        rows.append(row)
    return rows
