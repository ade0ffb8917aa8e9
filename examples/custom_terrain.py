"""
A terrain of your own, with permanent deformation
=================================================

A clay-like ground: Hunt–Crossley stiffness and damping (Eqs. (16)–(18)) and a
restitution ratio that rises with every impact on the same spot (Eq. (20),
λ_r^i = 1 + a (1 − exp(−i β))), so each landing leaves a crater of depth y_e (Eq. (22))
that deepens when the foot lands in it again. Four controllers hop on it; we compare
how well they hold the set points and how deep the craters get, and animate one run.

Run small: `MONOPOD_EXAMPLE_SMALL=1 python custom_terrain.py` (or `--small`).
"""

# %%
import os
import sys
from pathlib import Path

from monopod import (
    TABLE4_ROBOT,
    MPController,
    RaibertController,
    SimulationError,
    Targets,
    Terrain,
    XMP2Controller,
    flight_state,
    simulate,
)

SMALL = os.environ.get("MONOPOD_EXAMPLE_SMALL") == "1" or "--small" in sys.argv
OUT = Path(os.environ.get("MONOPOD_EXAMPLE_OUT", "example_output"))
OUT.mkdir(parents=True, exist_ok=True)
DURATION = 0.8 if SMALL else 4.0   # s

# %%
# The terrain
# -----------
# k_g in N/m^n (n = 1.5), friction coefficients μ_s ≥ μ_c, damping factor c_a in s/m;
# a(i) and β(i) are functions of the impact instance i ≥ 1.

# %%
clay = Terrain("clay", k_g=150_000.0, mu_s=0.6, mu_c=0.5, c_a=0.2, n=1.5,
               a=lambda i: 1.5, beta=lambda i: 0.8)
print([round(clay.lambda_r(i), 3) for i in range(1, 6)], "λ_r of the first five impacts")

# %%
# Four controllers on it
# ----------------------

# %%
robot = TABLE4_ROBOT
targets = Targets(h_des=0.33, xdot_des=0.8)
controllers = {"x-MP-II (Table 2)": XMP2Controller(robot),
               "x-MP-II, full energies": XMP2Controller(robot, energy_model="full"),
               "MultiPart": MPController(robot),
               "Raibert": RaibertController(robot)}
results = {}
for name, controller in controllers.items():
    try:
        results[name] = simulate(robot, clay, controller, flight_state(robot, 0.33, 0.8),
                                 DURATION, targets)
    except SimulationError as exc:          # the partial run is kept
        print(f"{name}: simulator stopped: {exc}")
        results[name] = exc.result

print(f"{'controller':<24} {'gaits':>5} {'apex err mm':>11} {'speed err m/s':>13} "
      f"{'deepest crater mm':>17}")
for name, result in results.items():
    last = [g for g in result.gaits if g.apex_height == g.apex_height][-3:]   # not NaN
    apex = sum(abs(g.apex_height - targets.h_des) for g in last) / max(len(last), 1)
    speed = sum(abs(g.apex_speed - targets.xdot_des) for g in last) / max(len(last), 1)
    deepest = max((p["y_e"] for p in result.stats["terrain_points"]), default=0.0)
    print(f"{name:<24} {len(result.gaits):>5} {1e3 * apex:>11.2f} {speed:>13.3f} "
          f"{1e3 * deepest:>17.2f}")

# %%
# Apex heights side by side, and one run animated
# -----------------------------------------------

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(7, 4))
for name, result in results.items():
    ax.plot([g.t_apex for g in result.gaits], [g.apex_height for g in result.gaits], ".-",
            label=name)
ax.axhline(targets.h_des, color="k", ls="--", lw=1)
ax.set_xlabel("time (s)")
ax.set_ylabel("apex height (m)")
ax.legend(fontsize=8)
fig.savefig(OUT / "custom_terrain.png", dpi=100)

info = results["x-MP-II, full energies"].animate(
    OUT / "custom_terrain.gif", t_from=0.0, t_to=0.3 if SMALL else 2.0,
    fps=5 if SMALL else 30, follow=True)
print(f"wrote {info.path}: {info.frames} frames")
