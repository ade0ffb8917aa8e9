"""
A first simulation
==================

x-MP-II (the paper's Table 2 controller) hops the Table 4 robot on Table 3's soft ground,
starting at an apex of 0.32 m at 1.0 m/s and asked for 0.33 m at 0.8 m/s. We print the
apex of every gait, draw the run's figure and animate it.

Run small (short run, few frames): `MONOPOD_EXAMPLE_SMALL=1 python first_simulation.py`
or `python first_simulation.py --small`. Files go to `$MONOPOD_EXAMPLE_OUT`
(default `example_output/`).
"""

# %%
import os
import sys
from pathlib import Path

from monopod import SOFT, TABLE4_ROBOT, Targets, XMP2Controller, flight_state, simulate

SMALL = os.environ.get("MONOPOD_EXAMPLE_SMALL") == "1" or "--small" in sys.argv
OUT = Path(os.environ.get("MONOPOD_EXAMPLE_OUT", "example_output"))
OUT.mkdir(parents=True, exist_ok=True)
DURATION = 0.8 if SMALL else 3.0      # s of simulated time

# %%
# Simulate
# --------
# `flight_state` puts the robot at an apex (body height in m, forward speed in m/s);
# `Targets` are the set points (apex height h_des in m, speed xdot_des in m/s).

# %%
robot = TABLE4_ROBOT
result = simulate(robot, SOFT, XMP2Controller(robot), flight_state(robot, 0.32, 1.0),
                  duration=DURATION, targets=Targets(h_des=0.33, xdot_des=0.8))
print(f"{len(result.gaits)} gaits, status {result.status}")
for gait in result.gaits[1:]:      # gait 0 starts at the initial apex: no apex of its own
    print(f"gait {gait.index}: apex {gait.apex_height:.4f} m at {gait.apex_speed:.3f} m/s, "
          f"stance {gait.stance_time:.4f} s")

# %%
# The run's figure
# ----------------
# `result.plot()` returns a matplotlib Figure: apex height and speed per gait, hip torque
# and leg angle over time.

# %%
fig = result.plot()
fig.savefig(OUT / "first_run.png", dpi=100)

# %%
# Animate
# -------
# At 0.1x speed (a stance lasts ~0.1 s) with the camera following the body. The extension
# picks the format: .gif, .mp4 or .html (one file that plays offline).

# %%
window = (0.0, 0.4) if SMALL else (1.0, 2.5)   # s
info = result.animate(OUT / "first_run.gif", t_from=window[0], t_to=window[1],
                      fps=5 if SMALL else 30, follow=True)
print(f"wrote {info.path}: {info.frames} frames")
