"""Parameter validation: non-physical input raises ValueError naming the parameter."""
import math

import pytest

from monopod import functions
from monopod.params import FIG6_GROUND, SOFT, TABLE4_ROBOT, Terrain, permanent_deformation


@pytest.mark.parametrize("name,value", [("M", -1.0), ("m_l", 0.0), ("k", math.nan),
                                        ("I_l", -1e-3), ("b_l", -0.1), ("tau_max", 0.0)])
def test_robot_rejects_non_physical_values(name, value):
    with pytest.raises(ValueError, match=name):
        TABLE4_ROBOT.with_(**{name: value})


def test_terrain_friction_and_stiffness_have_no_silent_defaults():
    with pytest.raises(TypeError, match="mu_s"):
        Terrain("no friction given")
    with pytest.raises(ValueError, match="k_g is required"):
        Terrain("no stiffness", mu_s=0.5, mu_c=0.4)
    with pytest.raises(ValueError, match="mu_c"):
        SOFT.with_(mu_c=0.6)


def test_lambda_r_follows_eq20_and_never_decreases():
    lam = [FIG6_GROUND.lambda_r(i) for i in (1, 2, 3)]
    assert lam == pytest.approx([1 + 0.5 * (1 - math.exp(-i)) for i in (1, 2, 3)], rel=1e-15)
    with pytest.raises(ValueError, match=r"a\(2\)"):
        SOFT.with_(a=lambda i: 0.5 if i == 1 else -0.5)
    with pytest.raises(ValueError, match=r"lambda_r\(2\).*lambda_c\(2\)"):
        SOFT.with_(a=lambda i: 1.0 / i)          # λ_r^2 < λ_r^1 = λ_c^2, forbidden by (19)
    late = SOFT.with_(a=lambda i: 0.5 if i < 5 else 0.1)   # passes the early checks
    with pytest.raises(ValueError, match=r"lambda_r\(5\)"):
        late.lambda_r(5)


def test_permanent_deformation_preset_of_fig12():
    t = permanent_deformation(SOFT, 2.0)
    assert t.k_g == SOFT.k_g and t.lambda_r(1) == pytest.approx(1 + (1 - math.exp(-1)))
    with pytest.raises(ValueError, match="max_lambda"):
        permanent_deformation(SOFT, 0.9)


def test_dm_parameter_vector_order_matches_the_manifest():
    """vector() feeds the generated functions: its order must be the manifest's."""
    names = functions.param_names("dm_terms")
    assert dict(zip(names, TABLE4_ROBOT.vector(), strict=True)) == {
        name: getattr(TABLE4_ROBOT, name) for name in names}
    assert len(names) == len(TABLE4_ROBOT.vector()) == 8
