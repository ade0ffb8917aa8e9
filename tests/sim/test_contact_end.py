"""Fig. 6's reading of the paper's 'remaining compression' at a force threshold."""
from itertools import pairwise

import pytest

from monopod.reproduce import fig6


def test_penetration_at_a_vanishing_contact_end_force_is_the_residual_depth():
    """As the threshold force → 0 the restitution ends on the crater floor y_e of (22); a
    larger threshold ends it higher up the restitution branch, F = λ k_g (y_g − y_e)^n."""
    r, nums = fig6.drop()
    y_e = nums["residual_depth_m"]
    assert fig6.penetration_at_force(r, 1e-3) == pytest.approx(y_e, abs=2e-6)
    depths = [fig6.penetration_at_force(r, f) for f in (1.0, 2.0, 5.0, 10.0)]
    assert all(a < b for a, b in pairwise(depths))
    assert fig6.force_at_penetration(r, depths[2]) == pytest.approx(5.0, rel=0.05)
