"""The feasibility envelope of the periodic stride (monopod.ocp.envelope): for ground
stiffness × permanent deformation × apex height, the mean forward speeds at which a stride
with |τ| ≤ τ_max exists and re-simulates (strides may slip, as the controllers' do; the
no-slip envelope beside it), with a verdict and its evidence per speed, and the smallest
cost of transport met on the way.

Grid: the terrains and heights of the studies' map (monopod.reproduce.map_xmp2: its custom
terrains, Table 3's moderate friction μ_s 0.6, μ_c 0.5, damping c_a 0.2 s/m and exponent
n 1.5), K_GS × MAX_LAMBDAS × H_DESES: 27 nodes, run on the sweep engine (kind 'envelope',
one worker process per core), each node's speeds searched in [0, 3] m/s from its seeds and
from every gait a controller holds there on the map (MAP_TABLE, the map's last run: a held
gait is a stride that exists), then checked from the crude guess. The table goes to
envelope.parquet beside summary.json, where monopod.ocp.Envelope.load reads it for the
map's verdicts; `held_outside` counts the map's held gaits the envelope has no stride for.
"""
from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np

from monopod.ocp.envelope import (
    COARSE_STEP_MPS,
    ENVELOPE_RESOLUTION_MPS,
    ENVELOPE_SPEEDS_MPS,
    FINE_UP_TO_MPS,
    MAP_STEP_MPS,
    MAX_SPEED_MPS,
    VERDICTS,
    HeldGait,
    format_held_gaits,
)
from monopod.ocp.feasibility import Envelope
from monopod.params import MODERATE, TABLE4_ROBOT
from monopod.plotting import new_figure, save_figure
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sweep.engine import run_sweep

K_GS = tuple(float(v) for v in np.geomspace(5e4, 5e5, 3))   # N/m^1.5
MAX_LAMBDAS = (1.0, 2.0, 3.0)
H_DESES = (0.31, 0.335, 0.36)     # m
FIGURE = "envelope.png"
TABLE = "envelope.parquet"
MAP_TABLE = "map_xmp2.parquet"
"""The map's table (`make reproduce FIGS=map_xmp2` writes it beside summary.json): its
accepted points are the held gaits that start the search."""
SET_POINT_MPS = 0.8        # the closed-loop reproductions' speed
MAP_SPEEDS_MPS = tuple(round(0.1 * i, 1) for i in range(13))
"""The map's set-point speeds (m/s): the verdicts are counted there."""
NODE_COLUMNS = ("kg", "max_lambda", "h_des", "mu_s", "mu_c", "c_a", "n")


def held_gaits(map_table) -> dict[tuple, tuple[HeldGait, ...]]:
    """The map's held gaits by node: its points accepted (status ok) with |τ| ≤ τ_max.

    Parameters
    ----------
    map_table : pandas.DataFrame
        The map's rows (controller, the node's columns, xdot_des, accepted, status,
        max_abs_torque_Nm).

    Returns
    -------
    dict
        (kg, max_lambda, h_des, mu_s, mu_c, c_a, n) → HeldGait per accepted point.
    """
    held = map_table[map_table["accepted"].fillna(False).astype(bool)
                     & (map_table["status"] == "ok")
                     & (map_table["max_abs_torque_Nm"] <= TABLE4_ROBOT.tau_max * (1 + 1e-9))]
    out: dict[tuple, list] = {}
    for row in held.itertuples(index=False):
        node = tuple(float(getattr(row, c)) for c in NODE_COLUMNS)
        out.setdefault(node, []).append(HeldGait(row.controller, float(row.xdot_des)))
    return {node: tuple(gaits) for node, gaits in out.items()}


def _node_of(node: tuple, held: dict) -> tuple[HeldGait, ...]:
    """The held gaits of a node (the map's k_g as the envelope's, to NODE_REL_TOL)."""
    for other, gaits in held.items():
        if all(math.isclose(a, b, rel_tol=1e-6) for a, b in zip(node, other, strict=True)):
            return gaits
    return ()


def study(held: dict | None = None, *, allow_slip: bool = True) -> dict:
    """The envelope's sweep study (monopod.sweep.study_from_dict's form): a point per node of
    K_GS × MAX_LAMBDAS (the rest Table 3's moderate ground, as the map's) × H_DESES, with
    the node's held gaits (`held`, as held_gaits returns), strides allowed to slip or not."""
    points = []   # the costliest nodes first (high, soft, deforming), so none comes last alone
    for h in sorted(H_DESES, reverse=True):
        for lam in sorted(MAX_LAMBDAS, reverse=True):
            for k_g in K_GS:
                node = (k_g, lam, h, MODERATE.mu_s, MODERATE.mu_c, MODERATE.c_a, MODERATE.n)
                points.append({"kg": k_g, "max_lambda": lam, "h_des": h,
                               "allow_slip": allow_slip,
                               "held_gaits": format_held_gaits(_node_of(node, held or {}))})
    name = "envelope" if allow_slip else "envelope_no_slip"
    return {"study": {"name": name, "kind": "envelope"}, "points": points}


def _points(table) -> list[dict]:
    """The sweep's rows as summary points (None where no stride was found)."""
    points = []
    for row in table.to_dict("records"):
        p = {"k_g": row["kg"], **{k: row[k] for k in ("max_lambda", "h_des", "mu_s", "mu_c",
                                                        "c_a", "n", "status", "error",
                                                        "held_gaits", "allow_slip")}}
        for k in ("xdot_max_mps", "xdot_min_mps", "first_none_below_mps",
                  "first_none_above_mps", "cost_of_transport_min",
                  "cost_of_transport_speed_mps", "search_s", "wall_s"):
            value = row[k]
            p[k] = None if value is None or not math.isfinite(value) else float(value)
        for k in ("solves", "failures", "held_gaits_tried", "held_gaits_solved"):
            p[k] = int(row[k] or 0)
        p["allow_slip"] = bool(p["allow_slip"])
        for k in ("intervals_mps", "intervals_no_slip_mps", "speeds", "crude_checks"):
            p[k] = json.loads(row[k] or "[]")
        p["failure_statuses"] = json.loads(row["failure_statuses"] or "{}")
        p["map_verdicts"] = _map_verdicts(p)
        points.append(p)
    return points


def _map_verdicts(p: dict) -> dict:
    """The verdicts of one node at the map's speeds, with slip and without (counts)."""
    env = Envelope([p])
    out = {}
    for name, slip in (("slip", True), ("no_slip", False)):
        verdicts = [env.verdict(p["k_g"], p["max_lambda"], p["h_des"], v, mu_s=p["mu_s"],
                                mu_c=p["mu_c"], c_a=p["c_a"], n=p["n"], allow_slip=slip)
                    for v in MAP_SPEEDS_MPS]
        out[name] = {v: verdicts.count(v) for v in VERDICTS}
    return out


def held_outside(map_table, envelope: Envelope) -> list[dict]:
    """The map's held gaits (held_gaits) at which the envelope has no stride.

    Parameters
    ----------
    map_table : pandas.DataFrame
        The map's rows.
    envelope : Envelope
        The envelope.

    Returns
    -------
    list of dict
        controller, kg, max_lambda, h_des, xdot_des and the envelope's verdict (None off
        its grid) of each.
    """
    out = []
    for node, gaits in held_gaits(map_table).items():
        kg, lam, h, mu_s, mu_c, c_a, n = node
        for gait in gaits:
            verdict = envelope.verdict(kg, lam, h, gait.xdot_des, mu_s=mu_s, mu_c=mu_c,
                                       c_a=c_a, n=n)
            if verdict != "stride":
                out.append({"controller": gait.controller, "kg": kg, "max_lambda": lam,
                            "h_des": h, "xdot_des": gait.xdot_des, "verdict": verdict})
    return out


def _lost_sentence(points: list[dict]) -> str:
    """Which nodes have no stride at all, in words."""
    lost = [p for p in points if p["xdot_max_mps"] is None]
    if not lost:
        return "Every node has strides."
    return ("No stride was found (from every seed, by the routes of SEED_ROUTES in both "
            "transcriptions, and from every held gait given) at " + "; ".join(
                f"k_g {p['k_g']:.3g}, max λ {p['max_lambda']:g}, h {p['h_des']} m "
                f"({p['held_gaits_tried']} held gaits tried)" for p in lost)
            + ": their verdict is none_found, not infeasible, unless IPOPT reported local "
            "infeasibility from two starts.")


def _discussion(points: list[dict], summary: dict) -> str:
    """The report's paragraph on the envelope: how it is found, what it lost and why."""
    lost: dict[str, int] = {}
    for p in points:
        for status, count in p["failure_statuses"].items():
            lost[status] = lost.get(status, 0) + count
    counts, plain = summary["map_verdicts"], summary["no_slip"]["map_verdicts"]
    return (
        "**Envelope.** Speeds are the stride's mean forward speed (apex-to-apex distance over "
        "the period), the speed the map's acceptance judges. The grid is the map's (k_g × max "
        "λ × h_des with Table 3's moderate friction and damping); at each node the search "
        f"solves on a grid of speeds ({MAP_STEP_MPS:g} m/s, the map's, up to "
        f"{FINE_UP_TO_MPS:g} m/s, then {COARSE_STEP_MPS:g} m/s) in two transcriptions, the "
        "foot sticking from touchdown (with the recompressions of stiff deforming ground "
        "modelled: the no-slip envelope), then extended where the foot slides after "
        "touchdown until it sticks (a no-slip stride is a stride whose slide lasts zero). "
        "The search starts from its seeds and from every gait a "
        "controller holds on the map (a held gait is a stride that exists), continues from "
        "each start up and down the grid until a speed without a stride found, and reports "
        "the union of what every start found. At the map's "
        f"{sum(counts.values())} set points: stride {counts['stride']}, none found "
        f"{counts['none_found']}, infeasible {counts['infeasible']} (no slip: stride "
        f"{plain['stride']}, none found {plain['none_found']}, infeasible "
        f"{plain['infeasible']}); of the map's {summary['held_gaits']} held gaits, "
        f"{summary['held_outside']} are at a point without a stride. "
        + _lost_sentence(points) + f" The sweep took {summary['time_s']:.0f} s on "
        f"{summary['workers']} worker processes ("
        f"{'within' if summary['time_s'] < 600 else 'over'} the 10-minute target; the "
        "cores may be shared with other jobs). Failure statuses over the grid: "
        + (", ".join(f"{k} ×{v}" for k, v in sorted(lost.items())) or "none")
        + " (a failure past the boundary is expected; Maximum_Iterations_Exceeded is a solve "
        "stopped at its iteration limit, not a proof that no stride exists).")


def _figure(points: list[dict], out_dir: Path) -> None:
    fig, axes = new_figure(1, len(H_DESES), figsize=(13, 4.5), sharey=True, squeeze=False)
    width = 0.8 / len(MAX_LAMBDAS)
    for c, h in enumerate(H_DESES):
        ax = axes[0, c]
        for j, lam in enumerate(MAX_LAMBDAS):
            for i, k_g in enumerate(K_GS):
                p = next(p for p in points if math.isclose(p["k_g"], k_g)
                         and p["max_lambda"] == lam and p["h_des"] == h)
                x = i - 0.4 + (j + 0.5) * width
                if not p["intervals_mps"]:
                    ax.plot(x, 0.05, "x", color=f"C{j}")
                    continue
                for k, (low, high) in enumerate(p["intervals_mps"]):
                    ax.bar(x, max(high - low, 0.02), width * 0.9, bottom=low, color=f"C{j}",
                           label=f"max λ = {lam:g}" if i == 0 and k == 0 else None)
                for low, high in p["intervals_no_slip_mps"]:
                    ax.plot([x, x], [low, high], color="k", lw=1.0)
        ax.axhline(SET_POINT_MPS, color="0.4", lw=0.8, ls="--")
        ax.axhspan(0, max(MAP_SPEEDS_MPS), color="0.9", zorder=-1)
        ax.set_xticks(range(len(K_GS)), [f"k_g = {k:.3g}" for k in K_GS])
        ax.set_title(f"h_des = {h} m (x: no stride found; black: no slip; grey: the map)",
                     fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("mean forward speed with a periodic stride, |τ| ≤ τ_max (m/s)")
    axes[0, 0].legend(fontsize=8)
    save_figure(fig, out_dir / FIGURE)


def _read_map(out_dir: Path):
    """The map's table beside the envelope's, or None (said once)."""
    import pandas as pd  # only where a table is read

    path = out_dir / MAP_TABLE
    if not path.is_file():
        print(f"no {path}: the envelope starts from its seeds only and held_outside is not "
              "counted (run make reproduce FIGS=map_xmp2 first)", flush=True)
        return None
    return pd.read_parquet(path)


def run(out_dir: Path) -> FigureResult:
    """`make reproduce FIGS=envelope`: the feasibility envelope over the grid, on the sweep
    engine, from its seeds and the map's held gaits; envelope.parquet (the sweep's rows) and
    envelope.png into out_dir.

    Parameters
    ----------
    out_dir : Path
        Where the figure and the table go (and where the map's table is read).

    Returns
    -------
    FigureResult
        The summary (`points`: per node the intervals with slip and without, the per-speed
        verdicts and evidence, the search's details; `map_verdicts`, the verdicts' counts at
        the map's set points; `no_slip`, the same without slip; `held_gaits` and
        `held_outside`; the crude checks), the report rows and the figure.
    """
    map_table = _read_map(out_dir)
    held = held_gaits(map_table) if map_table is not None else {}
    with tempfile.TemporaryDirectory(prefix="envelope-") as folder:
        outcome = run_sweep(study(held), folder, progress=False,
                            log=lambda line: print(line, flush=True))
    outcome.table.to_parquet(out_dir / TABLE, index=False)
    points = _points(outcome.table)
    envelope = Envelope.load(out_dir / TABLE)
    outside = held_outside(map_table, envelope) if map_table is not None else None
    checks = [{"k_g": p["k_g"], "max_lambda": p["max_lambda"], "h_des": p["h_des"], **c}
              for p in points for c in p["crude_checks"]]
    _figure(points, out_dir)
    found = [p for p in points if p["intervals_mps"]]
    solved = sum(c["success"] for c in checks)

    def totals(name):
        return {v: sum(p["map_verdicts"][name][v] for p in points) for v in VERDICTS}

    summary = {"points": points, "time_s": outcome.run_s, "workers": outcome.workers,
               "map_verdicts": totals("slip"),
               "no_slip": {"map_verdicts": totals("no_slip"),
                           "nodes_with_strides": sum(bool(p["intervals_no_slip_mps"])
                                                     for p in points)},
               "held_gaits": sum(len(g) for g in held.values()) if map_table is not None
               else None,
               "held_outside": len(outside) if outside is not None else None,
               "held_outside_points": outside,
               "crude_checks": checks,
               "crude_success_fraction": solved / len(checks) if checks else None,
               "speeds_mps": list(ENVELOPE_SPEEDS_MPS), "resolution_mps": ENVELOPE_RESOLUTION_MPS,
               "max_speed_searched_mps": MAX_SPEED_MPS, "max_lambdas": list(MAX_LAMBDAS),
               "h_deses_m": list(H_DESES), "k_gs": list(K_GS), "table": TABLE,
               "speed_span_mps": float(np.mean([p["xdot_max_mps"] - p["xdot_min_mps"]
                                                for p in found])) if found else None}
    rows = [ReportRow(
        claim="(no paper claim) feasibility envelope: mean speeds with a periodic stride, "
        "|τ| ≤ τ_max, slip allowed",
        ours=f"{len(found)} of {len(points)} nodes have strides; "
        + "; ".join(f"k_g {p['k_g']:.3g}, max λ {p['max_lambda']:g}, h {p['h_des']} m: "
                    + (", ".join(f"{lo:.2f}–{hi:.2f}" for lo, hi in p["intervals_mps"])
                       + " m/s (no slip " + (", ".join(f"{lo:.2f}–{hi:.2f}" for lo, hi
                                                       in p["intervals_no_slip_mps"])
                                             or "none") + ")"
                       + (f", COT min {p['cost_of_transport_min']:.3f}"
                          if p["cost_of_transport_min"] is not None else "")
                       if p["intervals_mps"] else "none found")
                    for p in points),
        comment=f"mean speeds searched in [0, {MAX_SPEED_MPS:g}] m/s on ENVELOPE_SPEEDS_MPS, "
        f"each boundary bisected to {ENVELOPE_RESOLUTION_MPS} m/s; every stride re-simulates "
        f"within the defect tolerance; {sum(p['solves'] for p in points)} solves, the sweep "
        f"(with the crude checks) {outcome.run_s:.0f} s on {outcome.workers} worker "
        "processes"),
        ReportRow(
        claim="(no paper claim) every gait a controller holds on the map is inside the envelope",
        ours=("not counted: no map table" if outside is None else
              f"{summary['held_gaits']} held gaits (accepted, |τ| ≤ τ_max, any controller); "
              f"{len(outside)} at a set point where the envelope has no stride"
              + ("" if not outside else ": " + "; ".join(
                  f"{o['controller']} at k_g {o['kg']:.3g}, max λ {o['max_lambda']:g}, "
                  f"{o['h_des']} m, {o['xdot_des']} m/s ({o['verdict']})" for o in outside))),
        comment="each held gait whose speed had no stride yet starts the search (its last "
        "stride cut at the simulator's events, solved in both transcriptions): "
        f"{sum(p['held_gaits_tried'] for p in points)} such starts, "
        f"{sum(p['held_gaits_solved'] for p in points)} solved"),
        ReportRow(claim="(no paper claim) the crude guess across the envelope",
                  ours=f"{solved} of {len(checks)} no-slip strides found by the envelope "
                  "(the middle of every node's no-slip speeds up to "
                  f"{FINE_UP_TO_MPS:g} m/s) solve from the spring-mass stride alone within the "
                  "crude route's iteration budget",
                  comment="a start far from the optimum: the spring-mass stride of the set "
                  "point, then the crude route's continuations; "
                  + (", ".join(f"{c['xdot_mps']:.2f} m/s at k_g {c['k_g']:.3g}, max λ "
                               f"{c['max_lambda']:g}, h {c['h_des']} m ({c['status']}, "
                               f"{c['time_s']:.0f} s)"
                               for c in checks if not c["success"]) or "no failure"))]
    return FigureResult(key="envelope", summary=summary, rows=rows,
                        discussion=_discussion(points, summary), figures=[FIGURE])
