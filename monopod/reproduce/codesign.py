"""`make reproduce FIGS=codesign`: which leg for which ground (no paper figure).

At Fig. 10's set point of each Table-3 terrain (h_des 0.32 / 0.33 / 0.34 m on stiff /
moderate / soft ground, mean speed SPEED_MPS), without and with permanent deformation (max λ
in MAX_LAMBDAS, Fig. 12's (20)):

- the co-designed leg: the minimum-effort stride with the leg spring k free in K_BOUNDS
  (monopod.ocp.solve_stride's `design`), started by the route 'auto' from Table 4's robot
  (CODESIGN_STARTS starts spread over the bounds where the sweep finds one family or none)
  and once per stride family the fixed-k sweep below reveals
  (monopod.ocp.design.stride_family: the stance's recompressions, or the foot sliding),
  from that family's least-effort fixed-k stride, the best kept; and with k and
  the leg damping b_l free (B_L_BOUNDS), from each family's co-designed spring; the effort
  beside the nominal robot's;
- checked, not trusted: a sweep of fixed-k optimal strides (kind 'optimize', sweep_ks, on
  the sweep engine) must bracket the co-designed k, and the co-designed effort must be at
  most the sweep's minimum (within BRACKET_TOLERANCE);
- the closed loop with the co-designed robot: each controller of CLOSED_LOOP_CONTROLLERS at
  the same set point with the nominal and the co-designed (k, b_l) robot: does it hold the
  set point (the acceptance of monopod.studies), at what effort per stride;
- the physics: the series stiffness of leg and ground at the co-designed stride's peak
  ground force, and the energy the ground and the leg damper take per stance.

Writes codesign.png and codesign.parquet (the sweep's rows). The sweep, then the cases (one
task each), run on the same dask workers (monopod.sweep.engine.connect).
"""
from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
from dask.distributed import as_completed

from monopod.ocp import OcpFailed, solve_stride
from monopod.ocp.design import best_per_family, stride_family
from monopod.ocp.problem import is_stance
from monopod.ocp.reference import NoReference
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT, permanent_deformation
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10
from monopod.studies import TAIL_GAITS, closed_loop, segment_errors
from monopod.sweep.engine import connect, run_sweep
from monopod.sweep.store import RUNS_DIR

SET_POINTS = tuple((seg.terrain.name, seg.h_des) for seg in FIG10.segments)
"""(Table-3 terrain, h_des in m) of Fig. 10's segments."""
SPEED_MPS = FIG10.segments[0].xdot_des
"""Fig. 10's forward-speed set point (m/s), held as the stride's mean speed."""
MAX_LAMBDAS = (1.0, 2.0)
K_BOUNDS = {"stiff": (4000.0, 48000.0), "moderate": (2500.0, 25000.0),
            "soft": (1500.0, 12000.0)}
"""Bounds of the leg spring k (N/m) per ground, a decade or more around Table 4's 12 kN/m,
narrowed where the ground's optimum is not: above them on the softer grounds the fixed-k
solves (and the co-designs' starts) fail after their whole route budget (minutes each on
a shared machine) with deforming ground."""
B_L_BOUNDS = (0.0, 40.0)
"""Bounds of the leg damping b_l (Ns/m)."""
SWEEP_POINTS = 12
"""Fixed k per ground, geometric over its K_BOUNDS (Table 4's k besides when inside)."""


def sweep_ks(terrain: str) -> tuple[float, ...]:
    """The fixed-k sweep's leg springs (N/m) on a Table-3 ground: SWEEP_POINTS geometric over
    its K_BOUNDS, and Table 4's k."""
    lo, hi = K_BOUNDS[terrain]
    return tuple(sorted({*np.geomspace(lo, hi, SWEEP_POINTS).round(1), TABLE4_ROBOT.k}))
CODESIGN_STARTS = 4
"""Starts spread over the bounds (solve_stride's design_starts) of the co-design from Table
4's robot when the fixed-k sweep found one stride family or none: a family's strides can
still have several local optima in k (moderate ground at max λ 1 has two)."""
NOMINAL_START = "route 'auto' from Table 4's robot"
"""The start of every co-design besides the sweep's families: solve_stride's own route
from the nominal robot, as the nominal stride is solved (IPOPT from a fixed-k stride,
interpolated onto the design's NLP, can end in a worse local optimum than that route)."""
BRACKET_TOLERANCE = 0.01
"""The co-designed effort may exceed the fixed-k sweep's minimum by this fraction."""
CLOSED_LOOP_CONTROLLERS = ("xmp2_robust", "tracking")
"""The controllers run with the nominal and the co-designed robot (any name of
monopod.controllers.CONTROLLERS added here is run and reported the same way)."""
CLOSED_LOOP_DURATION_S = 5.0
FIGURE = "codesign.png"
TABLE = "codesign.parquet"


def cases() -> list[tuple[str, float, float]]:
    """(terrain name, max λ, h_des) of every case, in report order."""
    return [(name, lam, h) for name, h in SET_POINTS for lam in MAX_LAMBDAS]


def case_terrain(name: str, max_lambda: float):
    """The terrain of a case: Table 3's, with Fig. 12's permanent deformation for max λ > 1."""
    base = TABLE3_TERRAINS[name]
    return permanent_deformation(base, max_lambda) if max_lambda > 1 else base


def case_key(name: str, max_lambda: float) -> str:
    """A case's key in the summary: 'terrain, max lambda λ'."""
    return f"{name}, max lambda {max_lambda:g}"


def study() -> dict:
    """The fixed-k sweep (monopod.sweep.study_from_dict's form): every case × its ground's
    sweep_ks."""
    points = [{"terrain": name, "max_lambda": lam, "h_des": h, "xdot_des": SPEED_MPS,
               "robot_k": float(k), "objective": "effort"}
              for name, lam, h in cases() for k in sweep_ks(name)]
    return {"study": {"name": "codesign: fixed-k optimal strides", "kind": "optimize"},
            "points": points}


def bracket(ks: np.ndarray, efforts: np.ndarray, k_star: float, effort_star: float) -> dict:
    """The fixed-k curve's check of a co-designed k.

    Parameters
    ----------
    ks, efforts : numpy.ndarray
        The sweep's leg springs (N/m) and optimal efforts (N² m² s; NaN where none found).
    k_star, effort_star : float
        The co-designed k (N/m) and its effort.

    Returns
    -------
    dict
        k_min (the sweep's best k), effort_min, bracket (the neighbours of k_min, N/m; the
        bound itself where k_min is at an end), brackets (k_star inside it), effort_ok
        (effort_star ≤ effort_min (1 + BRACKET_TOLERANCE)), effort_margin (effort_star /
        effort_min − 1).
    """
    ok = np.isfinite(efforts)
    if not ok.any():
        return {"k_min": None, "effort_min": None, "bracket": None, "brackets": None,
                "effort_ok": None, "effort_margin": None}
    i = int(np.nanargmin(efforts))
    lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, len(ks) - 1)]
    best = float(efforts[i])
    return {"k_min": float(ks[i]), "effort_min": best, "bracket": [float(lo), float(hi)],
            "brackets": bool(lo <= k_star <= hi),
            "effort_ok": bool(effort_star <= best * (1 + BRACKET_TOLERANCE)),
            "effort_margin": float(effort_star / best - 1)}


def stance_energy(stride) -> dict:
    """What a stride's stance costs the robot and where it goes.

    Returns
    -------
    dict
        ground_loss_J: −∫ F_g ẏ_ft dt over the stance, the energy the ground takes (its
        damping and, on deforming ground, the crater); leg_damping_loss_J: ∫ b_l l̇² dt;
        peak_force_N, peak ground force; ground_stiffness_Npm, the ground's tangent
        stiffness n k_g y^{n−1} at that force, (18) with ẏ = 0; series_stiffness_Npm, leg
        and ground in series, 1 / (1/k + 1/k_ground), all at the collocation points.
    """
    stance = np.array([is_stance(stride.phases[int(p)]) for p in stride.phase])
    inside = stance & np.isfinite(stride.F_g)
    t, f_g = stride.t[inside], stride.F_g[inside]
    ground = float(-np.trapezoid(f_g * stride.qdot[inside, 3], t))
    damping = float(np.trapezoid(stride.robot.b_l * stride.qdot[stance, 0] ** 2, stride.t[stance]))
    return {"ground_loss_J": ground, "leg_damping_loss_J": damping,
            "peak_force_N": float(np.max(f_g))}


def with_series_stiffness(energy: dict, robot, terrain) -> dict:
    """The energy dict with ground_stiffness_Npm and series_stiffness_Npm (stance_energy)."""
    n, force = terrain.n, energy["peak_force_N"]
    # (18) at rest, F = λ k_g y^n: dF/dy = n (λ k_g)^{1/n} F^{(n−1)/n}, λ = 1 on fresh ground
    ground = n * terrain.k_g ** (1 / n) * force ** ((n - 1) / n)
    return {**energy, "ground_stiffness_Npm": float(ground),
            "series_stiffness_Npm": float(1 / (1 / robot.k + 1 / ground))}


def closed_loop_effort(run) -> dict:
    """A closed-loop run at the set point: accepted (monopod.studies' acceptance), fell,
    and ∫τ² dt per stride (N² m² s) over its last TAIL_GAITS apex-to-apex strides (by the
    trapezoid rule on the simulator's samples), None without them."""
    errors = segment_errors(run)[run.study.segments[0].key]
    apexes = [r["t_apex_s"] for r in run.gait_rows()][-(TAIL_GAITS + 1):]
    effort = None
    if len(apexes) == TAIL_GAITS + 1:
        t, tau = np.asarray(run.result.t), np.asarray(run.result.tau)
        inside = (t >= apexes[0]) & (t <= apexes[-1])
        effort = float(np.trapezoid(tau[inside] ** 2, t[inside]) / TAIL_GAITS)
    return {"accepted": bool(errors["accepted"]), "fell": bool(run.fell),
            "effort": effort, "apex_error_m": errors["apex_error_m"],
            "speed_error_mps": errors["speed_error_mps"]}


def _closed_loop(controller: str, terrain, h_des: float, robot) -> dict:
    """closed_loop_effort of the controller with `robot` at the case's set point; for a
    controller that holds an optimal stride (tracking) where none is found for this robot,
    that instead (no_reference: the planner's message)."""
    try:
        run = closed_loop(controller, terrain, h_des=h_des, xdot_des=SPEED_MPS, robot=robot,
                          duration=CLOSED_LOOP_DURATION_S)
    except NoReference as exc:
        return {"accepted": False, "fell": False, "effort": None, "no_reference": str(exc)}
    return closed_loop_effort(run)


def _solve(robot, terrain, h_des: float, design: dict | None, starts: int = CODESIGN_STARTS,
           guess="auto", allow_slip: bool = False):
    """solve_stride at the case's set point (a design from `starts` starts, from `guess`),
    or (None, the failure's message)."""
    try:
        return solve_stride(robot, terrain, h_des, SPEED_MPS, design=design, guess=guess,
                            design_starts=starts if design else 1,
                            allow_slip=allow_slip), None
    except OcpFailed as exc:
        return None, f"no stride found: {exc.cause} ({exc.explanation()})"


def family_starts(rows, runs: Path) -> dict[str, dict]:
    """Per stride family among a case's fixed-k strides (the sweep's rows and its kept
    runs), the least-effort one: k (N/m), effort, file (its .npz), slip (the foot
    slides)."""
    strides = []
    for r in rows[rows["success"].astype(bool)].itertuples():
        file = runs / f"{r.key}.npz"
        with np.load(file, allow_pickle=False) as data:
            family = stride_family(data["phases"], bool(data["in_place"]))
        strides.append((family, float(r.optimal_cost),
                        {"k": float(r.robot_k), "effort": float(r.optimal_cost),
                         "file": file, "slip": family == "slip"}))
    return best_per_family(strides)


def _design_record(stride, nominal_effort, terrain) -> dict:
    return {"k": stride.robot.k, "b_l": stride.robot.b_l, "effort": stride.effort,
            "on_bounds": stride.on_bounds(),
            "effort_vs_nominal": stride.effort / nominal_effort if nominal_effort else None,
            "resimulation_defect": stride.resimulation_defect,
            "period_s": stride.period, "stance_time_s": stride.stance_time,
            "phases": list(stride.phases), "family": stride_family(stride.phases,
                                                                   stride.in_place),
            "guess_source": stride.guess_source,
            "energy": with_series_stiffness(stance_energy(stride), stride.robot, terrain)}


def _case(name: str, lam: float, h_des: float, rows, runs: Path) -> dict:
    """Everything of one case but the figure: co-designs (once per stride family of the
    sweep), sweep check, closed loops."""
    terrain = case_terrain(name, lam)
    rows = rows.sort_values("robot_k")
    ks, efforts = rows["robot_k"].to_numpy(float), rows["optimal_cost"].to_numpy(float)
    nominal_row = rows[np.isclose(rows["robot_k"], TABLE4_ROBOT.k)]
    nominal_effort = (float(nominal_row["optimal_cost"].iloc[0])
                      if len(nominal_row) and bool(nominal_row["success"].iloc[0]) else None)
    out = {"terrain": name, "max_lambda": lam, "h_des": h_des, "xdot_des": SPEED_MPS,
           "nominal_effort": nominal_effort,
           "sweep": {"k": ks.tolist(), "effort": [None if not math.isfinite(e) else e
                                                  for e in efforts]}}
    nominal, _ = (_solve(TABLE4_ROBOT, terrain, h_des, None) if nominal_effort is not None
                  else (None, None))
    k_bounds = K_BOUNDS[name]
    spring, both = {"k": k_bounds}, {"k": k_bounds, "b_l": B_L_BOUNDS}
    families_found = family_starts(rows, runs)
    # the nominal solve's own route from Table 4's robot (spread over the bounds unless the
    # sweep found several families: within one family the optima in k are not told apart),
    # then each family of the sweep from its cheapest stride
    starts = {NOMINAL_START: (TABLE4_ROBOT, "auto", False,
                              1 if len(families_found) > 1 else CODESIGN_STARTS,
                              nominal_effort),
              **{family: (TABLE4_ROBOT.with_(k=start["k"]), start["file"], start["slip"], 1,
                          start["effort"]) for family, start in families_found.items()}}
    families, errors = {}, {}
    for family, (robot, guess, slip, count, start_effort) in starts.items():
        k_stride, errors["k"] = _solve(robot, terrain, h_des, spring, starts=count,
                                       guess=guess, allow_slip=slip)
        # b_l free from the family's co-designed spring (b_l = Table 4's there), from which
        # the larger design can only improve; else from the family's own start
        warm = (k_stride.robot, k_stride) if k_stride is not None else (robot, guess)
        both_stride, errors["k_b_l"] = _solve(warm[0], terrain, h_des, both, starts=count,
                                              guess=warm[1], allow_slip=slip)
        families[family] = {"k": k_stride, "k_b_l": both_stride, "record": {
            "start_k": robot.k, "start_effort": start_effort,
            "k": None if k_stride is None else k_stride.robot.k,
            "effort": None if k_stride is None else k_stride.effort,
            "k_b_l_effort": None if both_stride is None else both_stride.effort,
            "error": errors["k"] or errors["k_b_l"]}}
    out["families"] = {f: v["record"] for f, v in families.items()}
    strides = {}
    for label in ("k", "k_b_l"):
        found = [v[label] for v in families.values() if v[label] is not None]
        strides[label] = min(found, key=lambda s: s.effort) if found else None
        out[label] = (None if strides[label] is None
                      else _design_record(strides[label], nominal_effort, terrain))
        out[f"{label}_error"] = None if strides[label] is not None else errors.get(label)
    out["check"] = (bracket(ks, efforts, out["k"]["k"], out["k"]["effort"])
                    if out["k"] else None)
    out["nominal_energy"] = (with_series_stiffness(stance_energy(nominal), TABLE4_ROBOT, terrain)
                             if nominal is not None else None)
    out["closed_loop"] = {}
    robots = {"nominal": TABLE4_ROBOT}
    if strides["k_b_l"] is not None:
        robots["codesigned"] = strides["k_b_l"].robot
    for controller in CLOSED_LOOP_CONTROLLERS:
        out["closed_loop"][controller] = {
            which: _closed_loop(controller, terrain, h_des, robot)
            for which, robot in robots.items()}
    return out


def _figure(points: list[dict], out_dir: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SET_POINTS), figsize=(4.2 * len(SET_POINTS), 3.8),
                             squeeze=False)
    axes = axes[0]
    colours = {1.0: "C0", 2.0: "C3"}
    for ax, (name, h_des) in zip(axes, SET_POINTS, strict=True):
        for p in (p for p in points if p["terrain"] == name):
            c, lam = colours.get(p["max_lambda"], "k"), p["max_lambda"]
            ks = np.array(p["sweep"]["k"])
            e = np.array([np.nan if v is None else v for v in p["sweep"]["effort"]])
            ax.plot(ks, e, "o-", color=c, ms=3, label=f"fixed k, max λ {lam:g}")
            failed = ~np.isfinite(e)
            if failed.any() and np.isfinite(e).any():
                ax.plot(ks[failed], np.full(failed.sum(), np.nanmin(e)), "x", color=c,
                        label=f"no stride found, max λ {lam:g}")
            if p["k"]:
                ax.plot(p["k"]["k"], p["k"]["effort"], "*", color=c, ms=13, mec="k",
                        label=f"co-designed k, max λ {lam:g}")
            if p["k_b_l"]:
                ax.plot(p["k_b_l"]["k"], p["k_b_l"]["effort"], "D", color=c, ms=6, mec="k",
                        label=f"co-designed k, b_l (b_l {p['k_b_l']['b_l']:.2g}), max λ {lam:g}")
        ax.axvline(TABLE4_ROBOT.k, color="0.6", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("leg spring k (N/m)")
        ax.set_title(f"{name} (h_des {h_des} m, {SPEED_MPS} m/s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("optimal effort ∫τ² dt per stride (N² m² s)")
    axes[-1].legend(fontsize=6.5, loc="best")
    fig.suptitle("Co-design: minimum-effort stride vs the leg spring (dotted: Table 4's k)")
    fig.tight_layout()
    fig.savefig(out_dir / FIGURE, dpi=110)
    plt.close(fig)


def _fmt(value, spec: str = ".4g") -> str:
    return "n/a" if value is None else format(value, spec)


def _case_sentence(p: dict) -> str:
    head = f"{p['terrain']}, max λ {p['max_lambda']:g}: "
    if not p["k"]:
        return head + f"no co-designed stride ({p['k_error']})"
    k, c = p["k"], p["check"]
    ends = ", on its bound" if k["on_bounds"] else ""
    both = p["k_b_l"]
    text = (head + f"k* {k['k']:.0f} N/m{ends}, effort {k['effort']:.4g} (nominal "
            f"{_fmt(p['nominal_effort'])}); sweep min {_fmt(c['effort_min'])} at k "
            f"{_fmt(c['k_min'], '.0f')}, bracket {c['bracket']}: "
            f"{'brackets' if c['brackets'] else 'DOES NOT bracket'}, effort "
            f"{'≤' if c['effort_ok'] else '>'} min (1 + {BRACKET_TOLERANCE:g})")
    if both:
        text += (f"; with b_l free: k {both['k']:.0f} N/m, b_l {both['b_l']:.3g} Ns/m"
                 + (f" (on bound: {', '.join(f'{n} {w}' for n, w in both['on_bounds'].items())})"
                    if both["on_bounds"] else "") + f", effort {both['effort']:.4g}")
    return text


def _closed_loop_sentence(points: list[dict]) -> str:
    parts = []
    for p in points:
        for controller, runs in p["closed_loop"].items():
            bits = []
            for which, r in runs.items():
                verdict = ("has no stride to hold" if "no_reference" in r else "fell"
                           if r["fell"] else "holds" if r["accepted"] else "does not settle")
                bits.append(f"{which} {verdict}, effort {_fmt(r['effort'])}")
            parts.append(f"{p['terrain']} max λ {p['max_lambda']:g}, {controller}: "
                         + "; ".join(bits))
    return ". ".join(parts)


def _elastic_k(elastic: list[dict], terrain: str) -> float:
    """The co-designed k (N/m) of a ground without deformation; NaN when not solved."""
    return next((p["k"]["k"] for p in elastic if p["terrain"] == terrain), math.nan)


def _spread(values: list[float]) -> float:
    """The ratio max / min of positive values (1: all equal)."""
    return max(values) / min(values)


def _energy_sentence(p: dict) -> str:
    """Nominal → co-designed (k) series stiffness and stance losses of one case."""
    nominal, mine = p["nominal_energy"], p["k"]["energy"]
    if nominal is None:
        return (f"{p['terrain']} max λ {p['max_lambda']:g}: co-designed series stiffness "
                f"{mine['series_stiffness_Npm']:.0f} N/m, ground loss "
                f"{mine['ground_loss_J']:.3f} J, leg damper {mine['leg_damping_loss_J']:.3f} J "
                "per stance (no nominal stride)")
    return (f"{p['terrain']} max λ {p['max_lambda']:g}: series stiffness "
            f"{nominal['series_stiffness_Npm']:.0f} → {mine['series_stiffness_Npm']:.0f} N/m, "
            f"ground loss {nominal['ground_loss_J']:.3f} → {mine['ground_loss_J']:.3f} J, leg "
            f"damper {nominal['leg_damping_loss_J']:.3f} → {mine['leg_damping_loss_J']:.3f} J "
            "per stance")


def _recompressions(design: dict) -> int:
    """Recompressions in a co-designed stride's stance (its phases)."""
    return sum(ph.startswith("recompression") for ph in design["phases"])


def _check_sentence(points: list[dict]) -> str:
    """Which cases the fixed-k sweep does not confirm, and why it can happen."""
    failed = [p for p in points if p["check"] and not (p["check"]["brackets"]
                                                        and p["check"]["effort_ok"])]
    if not failed:
        return " The sweep confirms every co-designed spring."
    return (" The sweep does not confirm " + "; ".join(
        f"{p['terrain']} max λ {p['max_lambda']:g} (co-designed k {p['k']['k']:.0f} N/m, "
        f"effort {p['k']['effort']:.4g}; the sweep's best {p['check']['effort_min']:.4g} at "
        f"k {p['check']['k_min']:.0f} N/m, {_recompressions(p['k'])} "
        "recompression(s) in the co-designed stance)" for p in failed)
        + ": IPOPT's optimum is local, and the co-design ends where the stride family of "
        "its start ends (below).")


def _families_sentence(points: list[dict]) -> str:
    """Per case, its families' co-designed efforts."""
    return "; ".join(
        f"{p['terrain']} max λ {p['max_lambda']:g}: " + ", ".join(
            f"{family} from k {r['start_k']:.0f} → k {_fmt(r['k'], '.0f')}, effort "
            f"{_fmt(r['effort'])}"
            for family, r in p["families"].items())
        for p in points)


def _table4_sentence(solved: list[dict]) -> str:
    """Where Table 4's leg spring is already the optimum (within 5 %)."""
    close = [p for p in solved if abs(p["k"]["k"] / TABLE4_ROBOT.k - 1) < 0.05]
    if not close:
        return ""
    return (" Table 4's spring k = 12 kN/m is within 5 % of the optimum on "
            + ", ".join(f"{p['terrain']} max λ {p['max_lambda']:g}" for p in close)
            + " ground: the paper's leg is tuned to that ground at this set point.")


def _loss_trend(energy: list[dict]) -> str:
    """Where the co-designed leg cut or raised the ground's loss per stance."""
    with_nominal = [p for p in energy if p["nominal_energy"]]
    cut = [p for p in with_nominal
           if p["k"]["energy"]["ground_loss_J"] < p["nominal_energy"]["ground_loss_J"]]
    softer = [p for p in cut if p["k"]["k"] < TABLE4_ROBOT.k]
    if not with_nominal:
        return ""
    names = ", ".join(f"{p['terrain']} max λ {p['max_lambda']:g}" for p in cut)
    stiffer = [p for p in with_nominal if p["k"]["k"] > TABLE4_ROBOT.k * 1.05]
    damper = "; ".join(
        f"{p['terrain']} max λ {p['max_lambda']:g}: {p['nominal_energy']['leg_damping_loss_J']:.3f}"
        f" → {p['k']['energy']['leg_damping_loss_J']:.3f} J" for p in stiffer)
    stiff_text = (f"Where the optimum is a stiffer leg than Table 4's, the leg compresses less "
                  f"and its damper takes less ({damper}), at the price of more ground loss "
                  "where the ground takes more of the deflection. " if stiffer else "")
    return stiff_text + (
            f"The co-designed leg lowers the ground's loss in {len(cut)} of {len(with_nominal)} "
            "cases" + (f" ({names})" if cut else "")
            + (f", with a softer leg than Table 4's in {len(softer)} of them: in series, the "
               "softer spring takes more of the deflection and returns it, the ground takes "
               "less of it at a lower force and dissipates less. " if cut else ". "))


def _discussion(points: list[dict], summary: dict) -> str:
    """What the numbers show, from the numbers."""
    solved = [p for p in points if p["k"]]
    elastic = sorted((p for p in solved if p["max_lambda"] == 1.0),
                     key=lambda p: -TABLE3_TERRAINS[p["terrain"]].k_g)   # stiff first
    text = [
        "Co-design of the leg with the stride (monopod.ocp.solve_stride's design) at Fig. 10's "
        f"set point of each Table-3 ground ({SPEED_MPS} m/s mean speed, no slip), minimum "
        "effort ∫τ² dt per stride (N² m² s): the leg spring k alone in "
        + ", ".join(f"[{lo:g}, {hi:g}] N/m on {name}" for name, (lo, hi) in K_BOUNDS.items())
        + " ground, started by the route 'auto' from Table 4's robot (from "
        f"{CODESIGN_STARTS} starts spread over the bounds where the sweep finds one stride "
        "family or none) and once per stride family the fixed-k sweep reveals (the number "
        "of recompressions in the stance) from "
        "that family's least-effort fixed-k stride, the best kept (" + _families_sentence(points)
        + "); then k with the leg damping b_l in "
        f"[{B_L_BOUNDS[0]:g}, {B_L_BOUNDS[1]:g}] Ns/m; checked against {SWEEP_POINTS} fixed-k "
        "optimal strides per case (and Table 4's k) on the sweep engine (the table above, "
        "per case)." + _check_sentence(points) + _table4_sentence(solved)]
    if len(elastic) >= 2:
        ks = [p["k"]["k"] for p in elastic]
        series = [p["k"]["energy"]["series_stiffness_Npm"] for p in elastic]
        direction = ("softer ground wants a softer leg" if ks[-1] < ks[0] else
                     "softer ground wants a stiffer leg" if ks[-1] > ks[0] else
                     "the ground does not move the optimum")
        text.append(
            "Without permanent deformation, from stiff to soft ground ("
            + ", ".join(f"{p['terrain']}: k_g {TABLE3_TERRAINS[p['terrain']].k_g:.0f} N/m^1.5, "
                        f"k* {p['k']['k']:.0f} N/m, ground tangent stiffness at the peak "
                        f"force {p['k']['energy']['ground_stiffness_Npm']:.0f} N/m, series "
                        f"stiffness {p['k']['energy']['series_stiffness_Npm']:.0f} N/m"
                        for p in elastic)
            + f"): {direction}. Leg and ground are two springs in series under one force, "
            "1/k_s = 1/k + 1/k_ground; k* spans a factor "
            f"{_spread(ks):.2f} over the grounds and the series stiffness k_s a factor "
            f"{_spread(series):.2f}, so the optimum "
            + ("does not keep the bounce's stiffness k_s (and with it the stance time) fixed "
               "by stiffening the leg on soft ground: it softens the leg with the ground."
               if _spread(series) > _spread(ks) or ks[-1] < ks[0] else
               "keeps the bounce's series stiffness closer to fixed than the leg's."))
    energy = [p for p in solved if p["k"]["energy"]]
    if energy:
        text.append("Where the stance's energy goes, Table 4's leg → the co-designed leg (the "
                    "ground loss is −∫F_g ẏ_ft dt, the ground's damping (17)-(18) and on "
                    "deforming ground the crater's work; the leg damper ∫b_l l̇² dt): "
                    + "; ".join(_energy_sentence(p) for p in energy) + ". "
                    + _loss_trend(energy) +
                    "Every joule the stance loses the hip must put back within |τ| ≤ τ_max, "
                    "and τ² grows faster than the work it does: the co-design trades the leg "
                    "spring's stiffness against these losses and against the leg's swing.")
    deforming = [p for p in solved if p["max_lambda"] > 1]
    if deforming:
        text.append(
            "With permanent deformation (max λ 2): "
            + "; ".join(f"{p['terrain']}: k* {p['k']['k']:.0f} N/m (without deformation "
                        f"{_elastic_k(elastic, p['terrain']):.0f}), "
                        f"{_recompressions(p['k'])} recompression(s) in its stance"
                        for p in deforming)
            + ". The restitution branch of (18) is steeper (λ_r > λ_c), so the crater's share "
            "of the deflection is lost at every impact. The fixed-k curves jump up where the "
            "fixed-k stride's stance changes its number of recompressions (one below the jump, "
            "none above it, on each deforming ground: the route that finds the stride replays "
            "the stride of the same ground without deformation and models the recompressions "
            "the replay shows). Each count is a stride family of its own, the transcription "
            "models one at a time, and the co-design moves within the family its start lands "
            "in: which is why it is checked against the sweep.")
    damping = [p for p in solved if p["k_b_l"]]
    if damping:
        lower = sum(p["k_b_l"]["b_l"] <= B_L_BOUNDS[0] + 1e-9 for p in damping)
        losses = [p["k"]["energy"]["leg_damping_loss_J"] for p in damping]
        text.append(
            f"With b_l free, it ends on its lower bound {B_L_BOUNDS[0]:g} Ns/m in {lower} of "
            f"{len(damping)} cases (b_l: " + ", ".join(f"{p['k_b_l']['b_l']:.3g}"
                                                       for p in damping) + " Ns/m). "
            "Physically: the leg damper's force b_l l̇ always opposes the leg's rate, so its "
            "power b_l l̇² is never negative: it only dissipates, it stores nothing and "
            "returns nothing, unlike the spring. With Table 4's b_l it takes "
            f"{min(losses):.3f}-{max(losses):.3f} J per stance at the co-designed spring, "
            "energy the hip must put back within |τ| ≤ τ_max, and ∫τ² dt grows with every "
            "joule put back. The periodic stride is held by the OCP's constraints, not by "
            "damping, so nothing in the objective pays for b_l > 0 and the optimum takes "
            "the least the bounds allow. (A real leg has friction that cannot be designed "
            "away, and damping may help a controller reject disturbances: that is the "
            "closed loop's question, not the stride's.)")
    text.append("Closed loop at the same set point, Table 4's robot beside the co-designed "
                f"(k, b_l) robot, effort ∫τ² dt per stride over the last {TAIL_GAITS} strides "
                f"of {CLOSED_LOOP_DURATION_S:g} s: {_closed_loop_sentence(points)}.")
    text.append(f"The whole key took {summary['time_s']:.0f} s, its sweep "
                f"{summary['sweep_time_s']:.0f} s on {summary['workers']} workers.")
    return "\n\n".join(text)


def run(out_dir: Path) -> FigureResult:
    """`make reproduce FIGS=codesign`: the fixed-k sweep on the sweep engine, the co-designs
    and their closed loops; codesign.png and codesign.parquet into out_dir.

    Returns
    -------
    FigureResult
        summary: per case (key 'terrain, max lambda λ') the co-designs ('k', 'k_b_l'), the
        nominal effort, the sweep's curve and its check ('check'), the energies and the
        closed loops; 'all_bracketed' and 'all_effort_ok' over the cases with a check.
    """
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="codesign-") as folder, connect() as client:
        outcome = run_sweep(study(), folder, client=client, progress=False, keep_runs=True,
                            log=lambda line: print(line, flush=True))
        table = outcome.table
        table.to_parquet(out_dir / TABLE, index=False)
        # the cases (co-designs, checks, closed loops) on the sweep's workers, one task each
        futures = [client.submit(_case, name, lam, h_des,
                                 table[(table["terrain"] == name)
                                       & np.isclose(table["max_lambda"], lam)],
                                 Path(folder) / RUNS_DIR, pure=False)
                   for name, lam, h_des in cases()]
        for future in as_completed(futures):
            print(f"codesign: {_case_sentence(future.result())}", flush=True)
        points = [future.result() for future in futures]
    _figure(points, out_dir)
    checks = [p["check"] for p in points if p["check"] and p["check"]["brackets"] is not None]
    summary = {"cases": {case_key(p["terrain"], p["max_lambda"]): p for p in points},
               "k_bounds_Npm": {name: list(b) for name, b in K_BOUNDS.items()},
               "b_l_bounds_Nspm": list(B_L_BOUNDS),
               "sweep_ks_Npm": {name: list(sweep_ks(name)) for name in K_BOUNDS},
               "bracket_tolerance": BRACKET_TOLERANCE,
               "closed_loop_controllers": list(CLOSED_LOOP_CONTROLLERS),
               "all_bracketed": all(c["brackets"] for c in checks) if checks else None,
               "all_effort_ok": all(c["effort_ok"] for c in checks) if checks else None,
               "checked_cases": len(checks), "table": TABLE,
               "sweep_time_s": outcome.run_s, "workers": outcome.workers,
               "time_s": time.perf_counter() - started}
    rows = [ReportRow(
        claim="(no paper claim) co-designed leg spring: a fixed-k sweep brackets it, its "
              f"effort ≤ the sweep's minimum (1 + {BRACKET_TOLERANCE:g})",
        ours="; ".join(_case_sentence(p) for p in points),
        comment=f"{len(checks)} of {len(points)} cases checked; all bracketed: "
                f"{summary['all_bracketed']}, all within tolerance: {summary['all_effort_ok']}; "
                f"{SWEEP_POINTS} fixed k per case and Table 4's")]
    return FigureResult(key="codesign", summary=summary, rows=rows,
                        discussion=_discussion(points, summary), figures=[FIGURE])
