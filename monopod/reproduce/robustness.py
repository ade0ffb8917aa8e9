"""Robustness as a study (not in the paper): the gait controllers at Fig. 10's soft set point
on grounds they are not told, with noisy sensors.

Each of CONTROLLERS runs SAMPLES random draws (a monopod.sweep random study, seed SEED; the
same draws for every controller) from the apex at the set point of Fig. 10's soft segment
(h_des, ẋ_des of schedules.FIG10), for map_xmp2.DURATION_S each, as the map runs its
points. The ground drawn is Table 3's soft ground with k_g ×0.5 to ×2 (log-uniform), μ_s
−30 % to +10 % (uniform; μ_c keeps its ratio to μ_s, so that μ_c <= μ_s) and max λ 1 to 3
(uniform); a controller that is told the terrain (`tracking`) is told the nominal soft
ground (point key told_terrain), the others measure it. Every controller sees its liftoff
and touchdown states through SENSOR_NOISE (monopod.sim.sensors). Per controller: the fall
rate, the acceptance rate (the map's acceptance, studies.segment_errors: settled within
SETTLE_GAITS gaits with the apex within APEX_TOLERANCE_M and the mean forward speed within
SPEED_TOLERANCE_MPS, no fall) and quantiles of the apex and mean-speed errors over the last
TAIL_GAITS gaits of the draws that did not fall.
"""
from __future__ import annotations

import math
import tempfile
from itertools import pairwise
from pathlib import Path

import numpy as np

from monopod import plotting
from monopod.controllers import CONTROLLERS as REGISTRY
from monopod.params import TABLE3_TERRAINS, make_terrain
from monopod.reproduce.common import ACCEPTANCE
from monopod.reproduce.map_xmp2 import DURATION_S
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.reproduce.schedules import FIG10
from monopod.studies import (
    APEX_TOLERANCE_M,
    SPEED_TOLERANCE_MPS,
    TAIL_GAITS,
    closed_loop,
    segment_errors,
)
from monopod.sweep.engine import run_sweep
from monopod.sweep.point import STATUSES, unreachable_tail

CONTROLLERS = ("xmp2", "xmp2_robust", "tracking")
"""The controllers compared (names in monopod.controllers.CONTROLLERS); `run` refuses to
start if one is not registered."""
SAMPLES = 200
"""Random draws per controller."""
SEED = 2018
"""Seed of the study's draws (the ground and each draw's sensor noise)."""
NOMINAL_TERRAIN = "soft"
"""The ground the controllers are designed for and told: Fig. 10's last segment."""
SET_POINT = {"h_des": FIG10.segments[-1].h_des, "xdot_des": FIG10.segments[-1].xdot_des}
"""Fig. 10's set point on the soft ground (m, m/s)."""
GROUND_DRAWS = {
    "kg": {"dist": "loguniform", "factor": [0.5, 2.0]},
    "mu_s": {"dist": "uniform", "factor": [0.7, 1.1]},
    "mu_c": {"scale_with": "mu_s"},
    "max_lambda": {"dist": "uniform", "low": 1.0, "high": 3.0},
}
"""The [random] laws of the ground (monopod.sweep.draws.random_spec), about the soft ground."""
SENSOR_NOISE = {"sensor_length_m": 1e-3, "sensor_speed_mps": 0.01, "sensor_angle_deg": 0.2}
"""σ of the sensor noise (sweep point keys): lengths and positions 1 mm, linear rates
0.01 m/s, the leg angle 0.2°; the leg's rate, the work integrals and the clock are exact."""
QUANTILES = (0.5, 0.9, 0.95)
MAX_LAMBDA_BINS = (1.0, 1.5, 2.0, 3.0)
"""Edges of the max λ bins the summary counts falls and acceptances in."""
KG_FACTOR_BINS = (0.5, 0.8, 1.25, 2.0)
"""Edges of the bins of k_g drawn over the nominal."""
FIGURE = "robustness.png"
TABLE = "robustness.parquet"


def study(controllers: tuple[str, ...] = CONTROLLERS, samples: int = SAMPLES,
          duration: float = DURATION_S) -> dict:
    """The random study: `controllers` × `samples` draws (monopod.sweep.study_from_dict form).

    Parameters
    ----------
    controllers : tuple of str
        Registered controller names.
    samples : int
        Draws per controller.
    duration : float
        Simulated time per draw (s).

    Returns
    -------
    dict
    """
    return {"study": {"name": "robustness", "kind": "simulate", "duration": duration},
            "fixed": {"terrain": NOMINAL_TERRAIN, "told_terrain": NOMINAL_TERRAIN,
                      **SET_POINT, **SENSOR_NOISE},
            "grid": {"controller": list(controllers)},
            "random": {"samples": samples, "seed": SEED, **GROUND_DRAWS}}


def check_registered(controllers: tuple[str, ...]) -> None:
    """ValueError naming every listed controller that monopod.controllers does not
    register."""
    missing = [c for c in controllers if c not in REGISTRY]
    if missing:
        raise ValueError(f"robustness: controller(s) {missing} of "
                         "monopod.reproduce.robustness.CONTROLLERS are not registered in "
                         f"monopod.controllers.CONTROLLERS (registered: {', '.join(REGISTRY)})")


def run(out_dir: Path, controllers: tuple[str, ...] = CONTROLLERS, samples: int = SAMPLES,
        duration: float = DURATION_S) -> FigureResult:
    """`make reproduce FIGS=robustness`: the study into out_dir (robustness.png,
    robustness.parquet).

    Parameters
    ----------
    out_dir : Path
    controllers, samples, duration
        As `study` (defaults: CONTROLLERS, SAMPLES, map_xmp2.DURATION_S).

    Returns
    -------
    FigureResult
        Summary: per controller draws, the counts per status, fall_rate, accepted,
        acceptance_rate, the error quantiles and its nominal_run; the draws, the sensor
        noise, the set point, the wall time (s).
    """
    check_registered(controllers)
    with tempfile.TemporaryDirectory(prefix="robustness-") as folder:
        outcome = run_sweep(study(controllers, samples, duration), folder, progress=False,
                            log=lambda line: print(line, flush=True))
    table = outcome.table
    table.to_parquet(out_dir / TABLE, index=False)
    summary = {name: {**controller_summary(table[table["controller"] == name]),
                      "nominal_run": nominal_run(name, duration)} for name in controllers}
    summary.update(
        controllers=list(controllers), samples=samples, seed=SEED, duration_s=duration,
        set_point={**SET_POINT, "terrain": NOMINAL_TERRAIN}, ground_draws=GROUND_DRAWS,
        sensor_noise=SENSOR_NOISE, acceptance=ACCEPTANCE, wall_s=round(outcome.run_s, 1),
        workers=outcome.workers)
    plot(table, controllers, out_dir / FIGURE)
    return FigureResult(key="robustness", summary=summary, rows=_rows(summary, controllers),
                        figures=[FIGURE], discussion=_discussion(summary, controllers))


def _quantiles(values) -> dict:
    values = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if not values.size:
        return {f"p{round(100 * q)}": None for q in QUANTILES}
    return {f"p{round(100 * q)}": float(np.quantile(values, q)) for q in QUANTILES}


def controller_summary(rows) -> dict:
    """The numbers of one controller's draws.

    Parameters
    ----------
    rows : pandas.DataFrame
        Its sweep rows.

    Returns
    -------
    dict
        draws; per status (point.STATUSES) the count; fall_rate; accepted and
        acceptance_rate; apex_error_m, speed_error_mps (mean forward speed),
        apex_speed_error_mps: quantiles (p50, p90, p95) over the draws that did not fall;
        settle_gaits: the same over the accepted draws; unreachable: draws whose controller
        flagged its set point unreachable (τ_max saturated) in any of the last TAIL_GAITS
        gaits; by_max_lambda, by_kg_factor: draws, fell, accepted per bin
        (MAX_LAMBDA_BINS, KG_FACTOR_BINS of k_g over the nominal); kg_factor_fell: the
        drawn k_g over the nominal at each fall (sorted).
    """
    n = len(rows)
    standing = rows[rows["status"] != "fell"]
    accepted = rows["accepted"].fillna(False).astype(bool)
    out = {"draws": n, **{s: int((rows["status"] == s).sum()) for s in STATUSES}}
    out["fall_rate"] = round(out["fell"] / n, 4) if n else None
    out["accepted"] = int(accepted.sum())
    out["acceptance_rate"] = round(out["accepted"] / n, 4) if n else None
    for column in ("apex_error_m", "speed_error_mps", "apex_speed_error_mps"):
        out[column] = _quantiles(standing[column])
    out["settle_gaits"] = _quantiles(rows.loc[accepted, "settle_gaits"].astype(float))
    out["unreachable"] = int((rows["unreachable_gaits"].fillna(0) > 0).sum())
    nominal_kg = TABLE3_TERRAINS[NOMINAL_TERRAIN].k_g
    out["by_max_lambda"] = _bins(rows, rows["max_lambda"], MAX_LAMBDA_BINS, accepted)
    out["by_kg_factor"] = _bins(rows, rows["kg"] / nominal_kg, KG_FACTOR_BINS, accepted)
    out["kg_factor_fell"] = sorted(round(float(v) / nominal_kg, 3)
                                   for v in rows.loc[rows["status"] == "fell", "kg"])
    return out


def _bins(rows, values, edges: tuple[float, ...], accepted) -> dict:
    """Per bin [edges[i], edges[i + 1]) (the last one closed): draws, fell, accepted."""
    out = {}
    for i, (low, high) in enumerate(pairwise(edges)):
        inside = (values >= low) & ((values < high) if i < len(edges) - 2 else (values <= high))
        out[f"{low:g}-{high:g}"] = {"draws": int(inside.sum()),
                                    "fell": int((inside & (rows["status"] == "fell")).sum()),
                                    "accepted": int((inside & accepted).sum())}
    return out


def plot(table, controllers: tuple[str, ...], path: Path) -> None:
    """Fall and acceptance rates per controller, the distributions (empirical CDFs) of the
    apex and mean-speed errors of the draws that did not fall, and per controller each
    draw's outcome over the drawn k_g and max λ."""
    ncols = max(3, len(controllers))
    fig, axes = plotting.new_figure(2, ncols, figsize=(4.2 * ncols, 8.5), squeeze=False)
    rates, apex, speed = axes[0][:3]
    for ax in axes[0][3:]:
        ax.set_visible(False)
    x = np.arange(len(controllers))
    for offset, label in ((-0.2, "fell"), (0.2, "accepted")):
        values = []
        for name in controllers:
            mine = table[table["controller"] == name]
            hits = ((mine["status"] == "fell") if label == "fell"
                    else mine["accepted"].fillna(False).astype(bool))
            values.append(100.0 * hits.mean() if len(mine) else 0.0)
        bars = rates.bar(x + offset, values, width=0.4, label=label)
        rates.bar_label(bars, fmt="%.0f %%", fontsize=8)
    rates.set_xticks(x, controllers)
    rates.set_ylabel("draws (%)")
    rates.set_ylim(0, 110)
    rates.legend()
    rates.set_title("fall and acceptance rates")
    for name in controllers:
        mine = table[(table["controller"] == name) & (table["status"] != "fell")]
        for ax, column, scale in ((apex, "apex_error_m", 1e3), (speed, "speed_error_mps", 1.0)):
            values = np.sort(mine[column].dropna().to_numpy(float)) * scale
            if values.size:
                ax.step(values, np.arange(1, values.size + 1) / values.size, where="post",
                        label=name)
    apex.axvline(1e3 * APEX_TOLERANCE_M, color="k", ls=":", label="acceptance")
    speed.axvline(SPEED_TOLERANCE_MPS, color="k", ls=":", label="acceptance")
    apex.set_xlabel(f"apex error (mm, mean of the last {TAIL_GAITS} gaits)")
    speed.set_xlabel(f"mean-speed error (m/s, mean of the last {TAIL_GAITS} gaits)")
    for ax in (apex, speed):
        ax.set_xscale("log")
        ax.set_ylabel("fraction of the draws that did not fall")
        ax.legend(fontsize=8)
    nominal_kg = TABLE3_TERRAINS[NOMINAL_TERRAIN].k_g
    for ax, name in zip(axes[1], controllers, strict=False):
        mine = table[table["controller"] == name]
        accepted = mine["accepted"].fillna(False).astype(bool)
        fell = mine["status"] == "fell"
        for mask, colour, what in ((fell, "tab:red", "fell"), (accepted, "tab:green", "accepted"),
                                   (~fell & ~accepted, "tab:orange", "not accepted")):
            ax.scatter(mine.loc[mask, "kg"] / nominal_kg, mine.loc[mask, "max_lambda"], s=12,
                       color=colour, label=f"{what} ({int(mask.sum())})")
        ax.set_xscale("log")
        ax.set_xlabel(f"k_g drawn / the {NOMINAL_TERRAIN} ground's")
        ax.set_ylabel("max λ drawn")
        ax.set_title(f"{name}: each draw's outcome")
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[1][len(controllers):]:
        ax.set_visible(False)
    fig.suptitle(f"Robustness at Fig. 10's soft set point (h_des {SET_POINT['h_des']} m, "
                 f"ẋ_des {SET_POINT['xdot_des']} m/s), {len(table) // len(controllers)} draws "
                 "per controller\nground k_g ×0.5-×2, μ_s −30 %…+10 %, max λ 1-3 (the "
                 "controllers told the soft ground); sensor σ 1 mm, 0.01 m/s, 0.2°",
                 fontsize=10)
    plotting.save_figure(fig, path)


def _fmt(q: dict, scale: float, unit: str) -> str:
    if q["p50"] is None:
        return "none"
    return (f"median {scale * q['p50']:.3g}, p90 {scale * q['p90']:.3g}, "
            f"p95 {scale * q['p95']:.3g} {unit}")


def _rows(summary: dict, controllers: tuple[str, ...]) -> list[ReportRow]:
    rows = []
    for name in controllers:
        s = summary[name]
        rows.append(ReportRow(
            claim=f"(not in the paper) {name} on a ground it is not told, with noisy sensors",
            ours=(f"{s['draws']} draws: fell {s['fell']} ({100 * s['fall_rate']:.1f} %), "
                  f"accepted {s['accepted']} ({100 * s['acceptance_rate']:.1f} %); stopped "
                  f"{s['stopped']}, error {s['error']}; apex error "
                  f"{_fmt(s['apex_error_m'], 1e3, 'mm')}; mean-speed error "
                  f"{_fmt(s['speed_error_mps'], 1.0, 'm/s')} (draws that did not fall)"),
            comment=(f"{s['unreachable']} draws flagged unreachable (τ_max saturated) in the "
                     "last gaits; accepted/draws by max λ: " + ", ".join(
                         f"{k}: {v['accepted']}/{v['draws']}"
                         for k, v in s["by_max_lambda"].items())
                     + "; " + (f"falls at k_g ×{min(s['kg_factor_fell']):g} to "
                               f"×{max(s['kg_factor_fell']):g} of the nominal"
                               if s["kg_factor_fell"] else "no fall")
                     + "; " + _nominal_text(s["nominal_run"]))))
    return rows


def _nominal_text(n: dict) -> str:
    errors = (f"apex error {1e3 * n['apex_error_m']:.2g} mm, mean-speed error "
              f"{n['speed_error_mps']:.2g} m/s" if n["apex_error_m"] is not None else "")
    return (f"on the nominal ground without noise: {'fell' if n['fell'] else 'no fall'}, "
            f"{'accepted' if n['accepted'] else 'not accepted'}"
            + (f" ({errors})" if errors else ""))


def nominal_run(controller: str, duration: float) -> dict:
    """The controller on the nominal ground it is told, without sensor noise (the
    reference of its draws).

    Parameters
    ----------
    controller : str
    duration : float
        Simulated time (s).

    Returns
    -------
    dict
        fell, accepted, apex_error_m (m), speed_error_mps (m/s), settle_gaits,
        unreachable_gaits (point.unreachable_tail).
    """
    terrain = make_terrain(NOMINAL_TERRAIN)
    run = closed_loop(controller, terrain, duration=duration, **SET_POINT,
                      told_terrain=terrain)
    scores = next(iter(segment_errors(run).values()))
    return {"fell": run.fell, "accepted": scores["accepted"],
            **{k: scores[k] for k in ("apex_error_m", "speed_error_mps", "settle_gaits")},
            "unreachable_gaits": unreachable_tail(run)}


def _discussion(summary: dict, controllers: tuple[str, ...]) -> str:
    return (f"{summary['samples']} draws per controller (seed {summary['seed']}, the same "
            f"grounds and sensor seeds for each), {summary['duration_s']:g} s each from the "
            f"apex at h_des {SET_POINT['h_des']} m, ẋ_des {SET_POINT['xdot_des']} m/s, "
            f"designed for and told the {NOMINAL_TERRAIN} ground (k_g 8e4 N/m^1.5, μ_s 0.5, "
            "μ_c 0.4); drawn: k_g ×0.5-×2 (log-uniform), μ_s −30 %…+10 % (uniform, μ_c in "
            "proportion), max λ 1-3 (uniform). Sensor noise on what the controllers are "
            "told at each foot-off (monopod.sim.sensors): σ 1 mm on lengths and positions, "
            "0.01 m/s on linear rates, 0.2° on the leg angle; the leg's rate, the work "
            f"integrals and the clock exact. Acceptance: {ACCEPTANCE}. Wall time "
            f"{summary['wall_s']:g} s on {summary['workers']} worker processes.")
