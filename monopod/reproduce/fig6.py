"""Figs. 5-6: the two-body system (upper 4 kg, lower 0.1 kg, leg 0.30 m, k = 12,000 N/m)
falling vertically from 1 cm onto k_g = 1e6 N/m with (20), a = 0.5, β = 1.

The paper reports 5 recompressions before the force is zeroed and a remaining compression
of about 0.45 mm. Leg damping and c_a are not stated: we use Table 4's b_l = 3 Ns/m and
c_a = 0.2, and report the sensitivity to both. The two bodies are point masses joined by
a massless spring-damper (Fig. 5); we also run the Detailed Model dropped upright
(m_l = 0.1 kg rod instead of a point mass) for comparison.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from monopod import plotting
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import FIG6_GROUND, TABLE4_ROBOT
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sim import SimOptions, UpperBody, flight_state, simulate, simulate_drop

UPPER_MASS, LOWER_MASS, LEG, K_LEG, HEIGHT = 4.0, 0.1, 0.30, 12_000.0, 0.01
B_LEG = TABLE4_ROBOT.b_l
OPTIONS = SimOptions(rtol=1e-9, atol=1e-10, dt_contact=5e-6)
PAPER_RECOMPRESSIONS, PAPER_RESIDUAL_M = 5, 0.45e-3


def drop(c_a: float = FIG6_GROUND.c_a, b: float = B_LEG):
    """The Fig. 5 drop; returns (result, recompressions and rebounds before liftoff)."""
    r = simulate_drop(LOWER_MASS, HEIGHT, FIG6_GROUND.with_(c_a=c_a), 1.0, options=OPTIONS,
                      upper=UpperBody(UPPER_MASS, K_LEG, b, LEG))
    t_end = r.event_times("liftoff")[0]
    first_zero = r.event_times("foot_off")[0]
    count = lambda kind, t1: int(sum(1 for e in r.events if e.kind == kind and e.t <= t1))
    return r, {"recompressions": count("recompression", first_zero),
               "recompressions_in_stance": count("recompression", t_end),
               "rebounds": count("rebound", t_end), "residual_depth_m": r.point.y_e,
               "max_penetration_m": float(-r.y.min()), "liftoff_s": float(t_end)}


def dm_drop() -> dict:
    """The Detailed Model dropped upright from 1 cm with an m_l = 0.1 kg leg rod."""
    robot = TABLE4_ROBOT.with_(M=UPPER_MASS, m_l=LOWER_MASS, I_l=LOWER_MASS * LEG ** 2 / 12,
                               L=LEG, k=K_LEG)
    r = simulate(robot, FIG6_GROUND, FixedPDController(0.0, kp=0.0, kd=0.0),
                 flight_state(robot, LEG + HEIGHT, 0.0), 0.6, Targets(LEG, 0.0),
                 options=SimOptions(rtol=1e-8, atol=1e-10, dt_contact=1e-5, max_gaits=1))
    first_zero = r.event_times("foot_off")[0] if r.events_of("foot_off") else np.inf
    mc = r.events_of("max_compression")
    return {"recompressions": int(sum(1 for e in r.events if e.kind == "recompression"
                                      and e.t <= first_zero)),
            "residual_depth_m": float(mc[-1].info["y_e"]) if mc else 0.0,
            "rebounds": len(r.events_of("rebound"))}


def penetration_at_force(r, force_N: float) -> float:
    """Penetration y_g (m) when the restitution force of the first contact last falls to
    force_N: where a run that ends contacts below force_N (the paper's Matlab criterion,
    Section 5: 5 N) would declare the impact over."""
    first_zero = r.event_times("foot_off")[0]
    above = np.where((r.t <= first_zero) & (r.F_g >= force_N))[0][-1]
    return float(-r.y[above])


def force_at_penetration(r, y_g: float) -> float:
    """The contact-end force (N) at which the last restitution passes the penetration y_g."""
    first_zero = r.event_times("foot_off")[0]
    last = np.where((r.t <= first_zero) & (-r.y >= y_g))[0][-1]
    return float(r.F_g[last])


def run(out_dir: Path) -> FigureResult:
    """Reproduce Figs. 5-6 (see the module docstring).

    The two-body drop, its sensitivity to c_a and the leg damping, and the
    Detailed Model dropped upright.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig6.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    base, nums = drop()
    sens_ca = {c: drop(c_a=c)[1] for c in (0.05, 0.1, 0.2, 0.4)}
    sens_b = {b: drop(b=b)[1] for b in (0.0, 3.0, 10.0, 30.0)}
    dm = dm_drop()
    td = base.event_times("touchdown")[0]
    t_end = nums["liftoff_s"]
    contact = (base.t >= td) & (base.t <= t_end)
    fig, ax = plotting.new_figure(1, 2, figsize=(11, 4))
    ax[0].plot(1e3 * -base.y[contact], base.F_g[contact])
    for e in base.events_of("max_compression"):
        ax[0].plot(1e3 * e.info["y_cmax"], e.info["F_g"], "k.")
    ax[0].set_xlabel("penetration y_g (mm)")
    ax[0].set_ylabel("F_g (N)")
    ax[0].set_title(f"{nums['recompressions']} recompressions, y_e = "
                    f"{1e3 * nums['residual_depth_m']:.3f} mm")
    ax[1].plot(base.t[contact], base.F_g[contact])
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("F_g (N)")
    fig.suptitle("Fig. 6: two-body drop from 1 cm on k_g = 1e6 N/m, a = 0.5, β = 1")
    plotting.save_figure(fig, out_dir / "fig6.png")
    at_5N = penetration_at_force(base, 5.0)
    force_for_paper = force_at_penetration(base, PAPER_RESIDUAL_M)
    summary = {**nums, "penetration_at_5N_contact_end_m": at_5N,
               "contact_end_force_for_paper_residual_N": force_for_paper,
               "paper_recompressions": PAPER_RECOMPRESSIONS,
               "paper_residual_depth_m": PAPER_RESIDUAL_M, "c_a": FIG6_GROUND.c_a, "b_l": B_LEG,
               "sensitivity_c_a": {str(k): v for k, v in sens_ca.items()},
               "sensitivity_b_l": {str(k): v for k, v in sens_b.items()},
               "detailed_model": dm}
    all_y_e = [v["residual_depth_m"] for v in (*sens_ca.values(), *sens_b.values())]
    lo, hi = min(all_y_e), max(all_y_e)
    lam_max = 1 + 0.5  # (20) with a = 0.5 as i → ∞
    one_shot = nums["max_penetration_m"] * (1 - lam_max ** (-1 / FIG6_GROUND.n))  # (22)
    fmt = lambda d: ", ".join(f"{k}: {v['recompressions']} / {1e3 * v['residual_depth_m']:.3f} mm"
                              for k, v in d.items())
    rows = [
        ReportRow(
            claim="5 recompressions before the force is zeroed",
            ours=f"{nums['recompressions']} (c_a = 0.2, b_l = 3 Ns/m)",
            comment=f"c_a sensitivity (recompressions / y_e): {fmt(sens_ca)}; b_l: {fmt(sens_b)}"),
        ReportRow(
            claim="Remaining compression about 0.45 mm",
            ours=f"residual depth y_e = {1e3 * nums['residual_depth_m']:.3f} mm, largest "
                 f"penetration {1e3 * nums['max_penetration_m']:.3f} mm",
            comment=f"lower than the paper's, and insensitive to the unstated damping: y_e spans "
                    f"{1e3 * lo:.3f}–{1e3 * hi:.3f} mm over c_a ∈ [0.05, 0.4] and b_l ∈ [0, 30] "
                    "Ns/m (the recompression count is what the damping changes). Reading "
                    "'remaining compression' as the final y_e; one instance with λ_r = 1.5 at our "
                    f"largest penetration would leave {1e3 * one_shot:.3f} mm, so the paper's "
                    "value lies between the two readings. The Detailed Model dropped upright gives "
                    f"{dm['recompressions']} recompressions and y_e = "
                    f"{1e3 * dm['residual_depth_m']:.3f} mm (its lower body is a rod, not a "
                    "point mass). Likely cause: the paper's Matlab run declared contact over "
                    "below 5 N (Section 5); the penetration when our restitution force falls to "
                    f"5 N is {1e3 * at_5N:.3f} mm, and the paper's 0.45 mm is where it falls to "
                    f"{force_for_paper:.1f} N, so 'remaining compression' read at a few-newton "
                    "contact-end threshold reproduces the paper's value, while our event-driven "
                    "contact ends at zero force, on y_e"),
    ]
    return FigureResult(key="fig6", summary=summary, rows=rows, figures=["fig6.png"])
