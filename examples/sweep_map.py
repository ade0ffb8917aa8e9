"""
A sweep's map
=============

Where does x-MP-II hold its set point? `make reproduce FIGS=map_xmp2` ran every gait
controller over a grid of grounds and set points with `monopod sweep` and committed its
table, `reproduction/map_xmp2.parquet` (one row per point: its inputs, `status`,
`accepted`, the errors; the studies guide lists every column). Here we read that table
and draw, for one ground model, which points each controller held, missed or fell at.

A sweep of your own writes the same table (`DIR/results.parquet`), and
`monopod sweep plot DIR --x xdot_des --y kg --metric speed_error_mps` maps it.
"""

# %%
import os
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

SMALL = os.environ.get("MONOPOD_EXAMPLE_SMALL") == "1" or "--small" in sys.argv
OUT = Path(os.environ.get("MONOPOD_EXAMPLE_OUT", "example_output"))
OUT.mkdir(parents=True, exist_ok=True)
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()  # examples/
TABLE = HERE.parent / "reproduction" / "map_xmp2.parquet"

# %%
# The table
# ---------
# One row per point and controller.

# %%
table = pd.read_parquet(TABLE)
print(f"{len(table)} rows; controllers {sorted(table.controller.unique())}")
print(table.groupby("controller")[["accepted"]].sum().join(
    table[table.status == "fell"].groupby("controller").size().rename("fell")))

# %%
# The map
# -------
# One panel per controller at h_des = 0.335 m on ground that does not deform (max λ = 1):
# green where the acceptance was met, yellow where the robot hopped on but missed it, red
# where it fell; white where the controller was not run (`tracking`, forward set points
# inside the envelope only).

# %%
h_des, max_lambda = 0.335, 1.0
part = table[np.isclose(table.h_des, h_des) & np.isclose(table.max_lambda, max_lambda)]
controllers = sorted(part.controller.unique())
speeds, grounds = sorted(part.xdot_des.unique()), sorted(part.kg.unique())
fig, axes = plt.subplots(1, len(controllers), figsize=(3.2 * len(controllers), 2.6),
                         sharey=True, constrained_layout=True)
for ax, controller in zip(np.atleast_1d(axes), controllers, strict=True):
    rows = part[part.controller == controller]
    grid = np.full((len(grounds), len(speeds)), np.nan)
    for _, row in rows.iterrows():
        outcome = 0.0 if row.status == "fell" else (2.0 if row.accepted else 1.0)
        grid[grounds.index(row.kg), speeds.index(row.xdot_des)] = outcome
    ax.imshow(grid, origin="lower", aspect="auto", cmap="RdYlGn", vmin=0, vmax=2,
              extent=(speeds[0] - 0.05, speeds[-1] + 0.05, -0.5, len(grounds) - 0.5))
    ax.set_title(controller)
    ax.set_xlabel("ẋ_des (m/s)")
    ax.set_yticks(range(len(grounds)), [f"{kg:.3g}" for kg in grounds])
np.atleast_1d(axes)[0].set_ylabel("k_g (N/m^1.5)")
fig.savefig(OUT / "sweep_map.png", dpi=100)
