"""Every number of the paper's closed-loop studies that the paper does not print, in one place.

Open point 5 of docs/OPEN_POINTS.md: the paper shows Figs. 2, 10, 12 and 13 as plots only;
the timing of the set-point and terrain changes, Fig. 12's max λ values and Fig. 2's set
points are our choices. Each schedule is a `monopod.studies.Study`, a list of `Segment`s,
each a stretch of time on one terrain with one pair of set points; a change (of terrain, set
point or both) happens at the segment's start time. At the paper's
set points a gait lasts about 0.23 s, so a 5 s segment holds about 20 gaits.
Raibert's gain and torques, with the criterion that chose them, are in
monopod/controllers/raibert.py (RAIBERT_KX, RAIBERT_STANCE_TORQUE_SM, RAIBERT_STANCE_TORQUE_DM).
"""
from __future__ import annotations

from monopod.params import MODERATE, RIGID, SOFT, STIFF, permanent_deformation
from monopod.studies import Segment, Study

# Fig. 2 (SM on rigid ground, Raibert vs MP): the paper's set points are not printed. The
# SM starts as Fig. 10's DM does and is asked for the Fig. 10 speed and a 1 cm higher apex.
FIG2 = Study(h0=0.32, xdot0=1.0, segments=(Segment("rigid", RIGID, 5.0, 0.33, 0.8),))

# Fig. 10: h0 = 0.32 m, ẋ0 = 1.0 m/s, ẋ_des = 0.8 m/s (paper); h_des steps 0.32 → 0.33 →
# 0.34 m (paper) at the terrain changes stiff → moderate → soft (our timing: 5 s ≈ 20 gaits
# each, so 8 gaits to settle leave the last 5 clear of the transient).
FIG10 = Study(h0=0.32, xdot0=1.0, segments=(
    Segment("stiff", STIFF, 5.0, 0.32, 0.8),
    Segment("moderate", MODERATE, 5.0, 0.33, 0.8),
    Segment("soft", SOFT, 5.0, 0.34, 0.8),
))

# Fig. 12: (20) with a(i) = max λ − 1, β = 1 (paper) for these max λ (ours), h0 = 0.33 m,
# ẋ0 = 1.0 m/s (paper). Set points and terrains change in alternate segments (ours), so
# each kind of change is seen alone: a speed-and-height step on stiff ground, the switch
# to moderate ground, a step down, the switch to soft ground.
FIG12_MAX_LAMBDAS = (1.0, 1.5, 2.0, 3.0)


def fig12_study(max_lambda: float) -> Study:
    """The Fig. 12 run on deformable versions of the Table-3 grounds for one max λ."""
    stiff, moderate, soft = (permanent_deformation(t, max_lambda) for t in (STIFF, MODERATE, SOFT))
    return Study(h0=0.33, xdot0=1.0, segments=(
        Segment("stiff_0.33m_0.8mps", stiff, 4.0, 0.33, 0.8),
        Segment("stiff_0.34m_1.0mps", stiff, 4.0, 0.34, 1.0),
        Segment("moderate_0.34m_1.0mps", moderate, 4.0, 0.34, 1.0),
        Segment("moderate_0.32m_0.7mps", moderate, 4.0, 0.32, 0.7),
        Segment("soft_0.32m_0.7mps", soft, 4.0, 0.32, 0.7),
    ))
