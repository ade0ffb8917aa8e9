"""floquet_multipliers(gaits=k) as its docstring says: the k-gait map's eigenvalues, max_abs
per gait, and the per-gait value depends on k (the numbers the docstring quotes)."""
import numpy as np
import pytest

from monopod import stability
from monopod.params import SOFT


@pytest.fixture(scope="module")
def one_and_two():
    return [stability.floquet_multipliers("xmp2_robust", SOFT, 0.33, 0.8, gaits=k)
            for k in (1, 2)]


def test_the_k_gait_map_s_max_abs_is_per_gait(one_and_two):
    for result in one_and_two:
        assert result.max_abs == pytest.approx(
            float(np.max(np.abs(result.multipliers))) ** (1.0 / result.gaits), rel=1e-12)


def test_one_and_two_gaits_differ_as_the_docstring_says(one_and_two):
    one, two = one_and_two
    doc = " ".join(stability.floquet_multipliers.__doc__.split())
    quoted = f"{one.max_abs:.2f}, {two.max_abs:.2f}"
    assert quoted in doc and "for xmp2_robust" in doc.split(quoted, 1)[1][:40]
    assert abs(two.max_abs - one.max_abs) > 0.005   # not equal: the docstring must not say so
    assert "agree" not in doc
