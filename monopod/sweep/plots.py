"""Maps of a sweep: a metric over two inputs, as heatmaps in a grid of panels.

Each panel is one value of `facet` (columns) and of `hue` (rows); a cell is the mean of the
metric over the points with status ok at that (x, y) (averaging over every input that is
neither an axis, the facet nor the hue). A cell where no point is ok takes the colour of
its most frequent other status (fell, stopped, error); a cell where some but not all points
failed says how many ("2/3 ✗"). Where the rows carry an `envelope_verdict` column (the OCP
feasibility envelope's verdict, monopod.ocp.envelope.VERDICTS), a cell where the envelope
found no stride for any of its points is hatched: '////' none found, 'xxxx' IPOPT reported
local infeasibility from more than one start at every point.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from matplotlib.patches import Patch, Rectangle

from monopod.ocp.feasibility import Envelope
from monopod.sweep.store import RESULTS_FILE

FAILURE_COLOURS = {"fell": "#d62728", "stopped": "#ff7f0e", "error": "#111111"}
"""Cell colours of the points that did not end ok."""
VERDICT_HATCHES = {"none_found": ("////", "no stride found by the OCP envelope"),
                   "infeasible": ("xxxx", "locally infeasible (IPOPT, two starts or more)")}
"""Hatching and legend of the cells where the envelope has no stride, by verdict (a cell
with both takes 'none_found')."""


def plot_results(folder: str | Path, *, x: str, y: str, metric: str, facet: str | None = None,
                 hue: str | None = None, out: str | Path | None = None,
                 envelope: str | Path | None = None) -> Path:
    """Draw a sweep's results as plot_map.

    Parameters
    ----------
    folder : str or Path
        A sweep's output folder (its results.parquet).
    x, y, metric, facet, hue : str
        As plot_map.
    out : str or Path, optional
        The PNG (default folder/map_<metric>_<x>_<y>.png).
    envelope : str or Path, optional
        An OCP feasibility envelope table (envelope.parquet, as `make reproduce
        FIGS=envelope` writes it): the cells where it found no stride are hatched.

    Returns
    -------
    Path
        The PNG's path.
    """
    folder = Path(folder)
    path = folder / RESULTS_FILE
    if not path.exists():
        raise ValueError(f"DIR = {folder}: there is no {RESULTS_FILE} (run the sweep first)")
    out = Path(out) if out is not None else folder / f"map_{metric}_{x}_{y}.png"
    table = pq.read_table(path).to_pandas()
    if envelope is not None:
        table["envelope_verdict"] = envelope_verdicts(table, Envelope.load(envelope))
    plot_map(table, x=x, y=y, metric=metric, facet=facet, hue=hue, out=out)
    return out


def envelope_verdicts(table: pd.DataFrame, envelope: Envelope) -> list:
    """Per sweep row, Envelope.verdict of its terrain and set point (xdot_des judged as the
    stride's mean forward speed).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep rows of kind simulate (kg, max_lambda, h_des, xdot_des, mu_s, mu_c, c_a, n).
    envelope : Envelope
        The OCP feasibility envelope.

    Returns
    -------
    list of str or None
        'stride', 'none_found' or 'infeasible'; None off the envelope's grid.
    """
    needed = ["kg", "max_lambda", "h_des", "xdot_des", "mu_s", "mu_c", "c_a", "n"]
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise ValueError(f"the results lack the columns {missing} that the envelope needs")
    return [envelope.verdict(r.kg, r.max_lambda, r.h_des, r.xdot_des, mu_s=r.mu_s,
                             mu_c=r.mu_c, c_a=r.c_a, n=r.n)
            for r in table[needed].itertuples(index=False)]


def plot_map(table: pd.DataFrame, *, x: str, y: str, metric: str, out: str | Path,
             facet: str | None = None, hue: str | None = None, title: str | None = None,
             label: str | None = None) -> None:
    """Heatmaps of `metric` over the columns x and y, one panel per (hue, facet) value.

    Parameters
    ----------
    table : sweep rows (results.parquet).
    x, y, facet, hue : column names (facet: panel columns, hue: panel rows).
    metric : a numeric result column; its unit is in its name.
    out : the PNG's path; title, label: the figure's title and the colour bar's label.
    """
    for option, column in (("x", x), ("y", y), ("metric", metric), ("facet", facet),
                           ("hue", hue)):
        if column is not None and column not in table.columns:
            raise ValueError(f"--{option} = {column!r} is not a column; columns are "
                             f"{', '.join(table.columns)}")
    if not pd.api.types.is_numeric_dtype(table[metric]) or table[metric].dtype == bool:
        raise ValueError(f"--metric = {metric!r} is not a numeric column")
    if table.empty:
        raise ValueError("the results hold no rows")
    xs, ys = (sorted(table[c].dropna().unique()) for c in (x, y))
    cols = sorted(table[facet].unique()) if facet else [None]
    rows = sorted(table[hue].unique()) if hue else [None]
    ok = table[table["status"] == "ok"][metric].astype(float)
    finite = ok[np.isfinite(ok)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    fig, axes = plt.subplots(len(rows), len(cols), squeeze=False, sharex=True, sharey=True,
                             figsize=(2.0 + 3.2 * len(cols), 1.0 + 2.8 * len(rows)),
                             constrained_layout=True)
    image = None
    for r, row_value in enumerate(rows):
        for c, col_value in enumerate(cols):
            ax = axes[r][c]
            mask = np.ones(len(table), bool)
            if facet:
                mask &= (table[facet] == col_value).to_numpy()
            if hue:
                mask &= (table[hue] == row_value).to_numpy()
            values, colours, notes = _cells(table[mask], x, y, metric, xs, ys)
            image = ax.imshow(values, origin="lower", aspect="auto", cmap="viridis",
                              vmin=vmin, vmax=vmax)
            ax.imshow(colours, origin="lower", aspect="auto")
            for (j, i), verdict in _strideless_cells(table[mask], x, y, xs, ys).items():
                ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1.0, 1.0, fill=False, lw=0.0,
                                       hatch=VERDICT_HATCHES[verdict][0], edgecolor="white"))
            for (j, i), note in notes.items():
                ax.text(i, j, note, ha="center", va="center", fontsize=6, color="white")
            heading = [f"{name} = {v:g}" if isinstance(v, (int, float, np.floating)) else
                       f"{name} = {v}" for name, v in ((hue, row_value), (facet, col_value))
                       if name]
            ax.set_title(", ".join(heading), fontsize=9)
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs], fontsize=7, rotation=45)
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys], fontsize=7)
            if r == len(rows) - 1:
                ax.set_xlabel(x)
            if c == 0:
                ax.set_ylabel(y)
    fig.colorbar(image, ax=axes, label=label or f"{metric} (mean over ok points)", shrink=0.8)
    handles = [Patch(color=col, label=f"no point ok: {status}")
               for status, col in FAILURE_COLOURS.items()]
    if "envelope_verdict" in table.columns:
        handles += [Patch(facecolor="#777777", edgecolor="white", hatch=hatch, label=text)
                    for hatch, text in VERDICT_HATCHES.values()]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    if title:
        fig.suptitle(title)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _cells(panel: pd.DataFrame, x: str, y: str, metric: str, xs: list, ys: list):
    """(values (ny, nx) with NaN where no point is ok, RGBA overlay of the failure colours,
    {(j, i): 'k/n ✗'} where some of the cell's points failed)."""
    values = np.full((len(ys), len(xs)), np.nan)
    colours = np.zeros((len(ys), len(xs), 4))
    notes = {}
    for (xv, yv), cell in panel.groupby([x, y]):
        i, j = xs.index(xv), ys.index(yv)
        ok = cell["status"] == "ok"
        metric_ok = cell.loc[ok, metric].astype(float)
        metric_ok = metric_ok[np.isfinite(metric_ok)]
        failed = int((~ok).sum())
        if len(metric_ok):
            values[j, i] = float(metric_ok.mean())
        if not ok.any():
            status = cell["status"].value_counts().idxmax()
            colours[j, i] = matplotlib.colors.to_rgba(FAILURE_COLOURS[status])
        elif failed:
            notes[(j, i)] = f"{failed}/{len(cell)} ✗"
    return values, colours, notes


def _strideless_cells(panel: pd.DataFrame, x: str, y: str, xs: list, ys: list) -> dict:
    """{(j, i): verdict} of the cells where the envelope has no stride for any point:
    'infeasible' when every point is, else 'none_found' (none without the column; a
    missing verdict, off the grid, is not hatched)."""
    if "envelope_verdict" not in panel.columns:
        return {}
    cells = {}
    for (xv, yv), cell in panel.groupby([x, y]):
        verdicts = cell["envelope_verdict"]
        if verdicts.isin(("none_found", "infeasible")).all():
            cells[(ys.index(yv), xs.index(xv))] = ("infeasible" if verdicts.eq("infeasible").all()
                                                   else "none_found")
    return cells
