"""
An optimal stride against x-MP-II
=================================

The minimum-effort periodic stride (∫τ² dt over one apex-to-apex stride) of the Detailed
Model on Table 3's soft ground, solved by direct collocation with CasADi and IPOPT from
x-MP-II's own steady stride, and the two strides animated side by side.

Run small: `MONOPOD_EXAMPLE_SMALL=1 python optimal_stride.py` (or `--small`).
"""

# %%
import os
import sys
from pathlib import Path

from monopod import SOFT, TABLE4_ROBOT, animate_stride, solve_stride, xmp2_stride

SMALL = os.environ.get("MONOPOD_EXAMPLE_SMALL") == "1" or "--small" in sys.argv
OUT = Path(os.environ.get("MONOPOD_EXAMPLE_OUT", "example_output"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
# x-MP-II's stride and the optimum
# --------------------------------
# `xmp2_stride` simulates x-MP-II at the set points and cuts its last complete stride;
# its states warm-start the optimisation. The optimum is held to the mean forward speed
# ẋ_des (apex-to-apex distance over the period). The stride is returned even where x-MP-II
# fell or missed the set point: its `verdict`, by the same speed, says whether the costs can
# be compared.

# %%
robot, h_des, xdot_des = TABLE4_ROBOT, 0.33, 0.8     # m, m/s
reference = xmp2_stride(robot, SOFT, h_des, xdot_des)
solution = solve_stride(robot, SOFT, h_des, xdot_des, objective="effort",
                        guess=reference.guess)
print(f"IPOPT {solution.status} in {solution.solve_time_s:.2f} s")
if reference.verdict(h_des, xdot_des) == "comparable":
    print(f"effort ∫τ² dt: optimal {solution.effort:.4g} N²m²s, x-MP-II "
          f"{reference.effort:.4g} N²m²s (ratio {reference.effort / solution.effort:.2f})")
else:
    print(f"effort ∫τ² dt: optimal {solution.effort:.4g} N²m²s; "
          f"{reference.describe(h_des, xdot_des)}")
print(f"stance {solution.stance_time:.4f} s (x-MP-II {reference.stance_time:.4f} s), "
      f"peak torque {solution.peak_torque:.2f} Nm (x-MP-II {reference.peak_torque:.2f} Nm)")

# %%
# Side by side
# ------------
# Each panel pair shows one stride to scale and the ground at its foot; the torque and the
# body height below share a cursor. The shorter stride holds its final apex.

# %%
info = animate_stride(solution, reference, OUT / "stride.gif", speed=0.5 if SMALL else 0.1,
                      fps=4 if SMALL else 30)
print(f"wrote {info.path}: {info.frames} frames")
