"""The OCP's building blocks: the named state layouts and the collocation scheme."""
import numpy as np
import pytest

from monopod.ocp.layout import FLIGHT, LAYOUTS, STANCE, dm_state, phase_state
from monopod.ocp.problem import PHASES
from monopod.ocp.transcription import CollocationScheme


def test_layouts_name_every_state():
    assert FLIGHT.names == ("l", "gamma", "x_ft", "y_ft", "l_dot", "gamma_dot", "x_ft_dot",
                            "y_ft_dot")
    assert STANCE.names == ("l", "gamma", "y_rel", "l_dot", "gamma_dot", "y_rel_dot")
    assert [LAYOUTS[p] for p in PHASES] == [FLIGHT, STANCE, STANCE, FLIGHT]
    assert FLIGHT.indices("y_ft", "l") == [3, 0]
    assert STANCE.positions == slice(0, 3) and STANCE.rates == slice(3, 6)


@pytest.mark.parametrize("phase", PHASES)
def test_phase_state_round_trip(phase):
    """A stance state keeps l, γ and y_ft − surface; the foot sticks at the foothold."""
    x_foot, surface = 0.12, 0.004
    q = np.array([[0.29, -0.2, x_foot, -0.01]])
    qdot = np.array([[-0.5, 1.5, 0.0, 0.3]])
    z = phase_state(phase, q, qdot, surface)
    assert z.shape == (1, LAYOUTS[phase].size)
    q2, qdot2 = dm_state(phase, z[0], x_foot, surface)
    assert np.allclose(q2, q[0]) and np.allclose(qdot2, qdot[0])
    if LAYOUTS[phase] is STANCE:
        assert STANCE.named(z[0])["y_rel"] == pytest.approx(-0.01 + surface)


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_collocation_scheme_is_exact_on_polynomials(degree):
    """h·dP/dt at the points is exact for polynomials of degree ≤ d, the end value too, and
    Gauss–Legendre quadrature for degree ≤ 2d − 1 (closed forms of t^k on [0, 1])."""
    scheme = CollocationScheme.legendre(degree)
    nodes = np.append(0.0, scheme.points)
    C = np.asarray(scheme.derivative, dtype=float)
    D = np.asarray(scheme.end, dtype=float).ravel()
    B = np.asarray(scheme.weights, dtype=float).ravel()
    for k in range(1, degree + 1):
        values = nodes ** k
        assert values @ C == pytest.approx(k * scheme.points ** (k - 1), abs=1e-12)
        assert float(values @ D) == pytest.approx(1.0, abs=1e-12)
    assert np.ones(degree + 1) @ C == pytest.approx(np.zeros(degree), abs=1e-12)
    for k in range(2 * degree):
        assert float(scheme.points ** k @ B) == pytest.approx(1.0 / (k + 1), abs=1e-12)
