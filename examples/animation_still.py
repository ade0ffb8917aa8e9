"""
An animation and one of its frames
==================================

`result.animate(path)` draws each frame with the robot to scale, the ground with every
crater the terrain remembers, the ground force at the foot coloured by friction mode (grey
flight, green stick, red slip), a close-up of the ground at the foot in mm and strip
charts with a cursor. Here we animate a short run on permanently deforming ground to a GIF
and show one of its frames.
"""

# %%
import os
import sys
from pathlib import Path

import matplotlib.pyplot as plt
from PIL import Image

from monopod import (
    SOFT,
    TABLE4_ROBOT,
    Targets,
    XMP2RobustController,
    flight_state,
    permanent_deformation,
    simulate,
)

SMALL = os.environ.get("MONOPOD_EXAMPLE_SMALL") == "1" or "--small" in sys.argv
OUT = Path(os.environ.get("MONOPOD_EXAMPLE_OUT", "example_output"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
# A run on clay-like ground
# -------------------------
# Table 3's soft ground with permanent deformation (max λ = 2): every landing leaves a
# crater.

# %%
robot = TABLE4_ROBOT
clay = permanent_deformation(SOFT, max_lambda=2.0)
result = simulate(robot, clay, XMP2RobustController(robot), flight_state(robot, 0.33, 0.8),
                  duration=0.6 if SMALL else 2.0, targets=Targets(h_des=0.33, xdot_des=0.8))
print(f"{len(result.gaits)} gaits, status {result.status}")

# %%
# The animation
# -------------
# At 0.1× speed (the default); 20 frames per second here to keep the file small.

# %%
window = (0.2, 0.45) if SMALL else (1.0, 1.6)      # s
fps, speed = (20, 0.1)                             # frames per s, simulated s per real s
info = result.animate(OUT / "still.gif", t_from=window[0], t_to=window[1], fps=fps,
                      speed=speed, follow=True)
print(f"wrote {info.path}: {info.frames} frames")

# %%
# One frame
# ---------
# The GIF's frames are images, `speed / fps` s of simulated time apart; the one halfway
# through the first stance in the window:

# %%
stance = next(g for g in result.gaits if g.t_td >= window[0])
t_frame = stance.t_td + stance.stance_time / 2                 # s
with Image.open(info.path) as gif:
    gif.seek(min(round((t_frame - window[0]) * fps / speed), gif.n_frames - 1))
    frame = gif.convert("RGB")
fig, ax = plt.subplots(figsize=(8, 5))
ax.imshow(frame)
ax.set_axis_off()
fig.savefig(OUT / "still.png", dpi=100)
