"""Terrain functions: (22) makes the force continuous at maximum compression (21), the force
vanishes out of contact with finite derivatives, HC is the λ = 1, y_e = 0 case."""
from __future__ import annotations

import numpy as np
import pytest

from monopod import functions

K_G, C_A, N = 2.0e5, 0.2, 1.5
TERRAIN = [K_G, 1.5 * C_A * K_G, N]  # b_g of Eq. (17)


def test_residual_depth_makes_force_continuous_at_max_compression():
    force, depth = functions.load("viscoplastic_force"), functions.load("residual_depth")
    rng = np.random.default_rng(6)
    for _ in range(20):
        y_e_prev = rng.uniform(0, 1e-3)
        y_cmax = y_e_prev + rng.uniform(1e-4, 5e-3)
        lambda_c = rng.uniform(1, 2)
        lambda_r = lambda_c * rng.uniform(1, 3)
        y_e = float(depth(y_cmax, y_e_prev, lambda_c, lambda_r, N))
        assert y_e_prev <= y_e < y_cmax
        f_c = float(force(y_cmax, 0.0, y_e_prev, lambda_c, TERRAIN))  # Eq. (18), compression
        f_r = float(force(y_cmax, 0.0, y_e, lambda_r, TERRAIN))  # Eq. (18), restitution
        assert f_r == pytest.approx(f_c, rel=1e-12)  # Eq. (21)


def test_equal_lambdas_leave_no_new_deformation():
    depth = functions.load("residual_depth")
    assert float(depth(3e-3, 1e-3, 1.4, 1.4, N)) == pytest.approx(1e-3, rel=1e-14)


def test_hunt_crossley_special_case_eq_16():
    force = functions.load("viscoplastic_force")
    y, yd = 2e-3, -0.3
    expected = K_G * y**N + TERRAIN[1] * yd * y**N
    assert float(force(y, yd, 0.0, 1.0, TERRAIN)) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("y_g", [-1e-3, 0.0, 5e-4])
def test_no_force_and_finite_jacobian_out_of_contact(y_g):
    force = functions.load("viscoplastic_force")
    y_e = 5e-4
    assert float(force(y_g, 0.2, y_e, 1.3, TERRAIN)) == 0.0
    jac = force.jacobian()
    blocks = jac(y_g, 0.2, y_e, 1.3, TERRAIN, 0.0)
    assert all(np.isfinite(b.full()).all() for b in blocks)
