"""PiecewisePolynomial: its validation, its interpolants and its evaluation (held outside
the breakpoints), and the TorqueProgram fields that carry it."""
import math

import numpy as np
import pytest

from monopod import PiecewisePolynomial, TorqueProgram
from monopod.sim.options import check_program

PP = PiecewisePolynomial


@pytest.mark.parametrize(("breakpoints", "coefficients", "name"), [
    ((0.0, 0.1, 0.1), ((1.0,), (2.0,)), "breakpoints"),           # not strictly increasing
    ((0.1, 0.0), ((1.0,),), "breakpoints"),                       # decreasing
    ((0.0, math.inf), ((1.0,),), "breakpoints"),                  # not finite
    ((0.0, math.nan), ((1.0,),), "breakpoints"),
    ((0.0,), (), "breakpoints"),                                  # no piece
    ((0.0, True), ((1.0,),), "breakpoints"),                      # a boolean is no time
    ((0.0, 0.1), ((1.0,), (2.0,)), "coefficients"),               # one row per piece
    ((0.0, 0.1), ((1.0, 2.0, 3.0, 4.0, 5.0),), "coefficients"),   # beyond cubic
    ((0.0, 0.1), ((),), "coefficients"),
    ((0.0, 0.1), ((1.0, math.nan),), "coefficients"),
    ((0.0, 0.1), "1", "coefficients"),
])
def test_bad_profiles_are_refused_naming_the_parameter(breakpoints, coefficients, name):
    with pytest.raises(ValueError, match=f"PiecewisePolynomial.{name}"):
        PP(breakpoints=breakpoints, coefficients=coefficients)


def test_pieces_are_evaluated_from_their_start_and_held_outside():
    f = PP(breakpoints=(0.1, 0.2, 0.4), coefficients=((1.0, 2.0), (0.5, 0.0, -3.0, 10.0)))
    assert f.coefficients == ((1.0, 2.0, 0.0, 0.0), (0.5, 0.0, -3.0, 10.0))
    assert f(0.15) == pytest.approx(1.0 + 2.0 * 0.05, rel=1e-15)
    s = 0.3 - 0.2
    assert f(0.3) == pytest.approx(0.5 - 3.0 * s ** 2 + 10.0 * s ** 3, rel=1e-15)
    assert f.rate(0.3) == pytest.approx(-6.0 * s + 30.0 * s ** 2, rel=1e-14)
    assert f(0.2) == 0.5                                   # a breakpoint starts its piece
    assert f(0.0) == 1.0 and f.rate(0.0) == 0.0            # before: the first value, held
    end = 0.5 - 3.0 * 0.2 ** 2 + 10.0 * 0.2 ** 3
    assert f(0.4) == f(5.0) == pytest.approx(end, rel=1e-15) == f.end_value()
    assert f.rate(0.4) == 0.0
    assert np.allclose(f(np.array([0.0, 0.15, 5.0])), [1.0, 1.1, end], rtol=1e-15)


def test_interpolants_pass_through_their_samples():
    t, v, r = [0.0, 0.05, 0.12, 0.2], [0.0, 0.1, -0.05, 0.2], [0.0, 1.0, -2.0, 0.5]
    lin = PP.linear(t, v)
    cubic = PP.hermite(t, v, r)
    for k in range(len(t) - 1):
        assert lin(t[k]) == pytest.approx(v[k], abs=1e-15)
        assert cubic(t[k]) == pytest.approx(v[k], abs=1e-15)
        assert cubic.rate(t[k]) == pytest.approx(r[k], abs=1e-12)
        # continuous across each breakpoint, with its rate (C1)
        end = t[k + 1] - 1e-9
        assert cubic(end) == pytest.approx(v[k + 1], abs=1e-8)
        assert cubic.rate(end) == pytest.approx(r[k + 1], abs=1e-6)
    assert lin(0.085) == pytest.approx(0.1 + (0.085 - 0.05) / 0.07 * -0.15, rel=1e-12)
    assert lin.end_value() == pytest.approx(0.2, abs=1e-15)
    assert PP.constant(0.3)(-1.0) == PP.constant(0.3)(7.0) == 0.3
    with pytest.raises(ValueError, match="one each"):
        PP.hermite(t, v, r[:-1])
    with pytest.raises(ValueError, match="strictly increasing"):
        PP.linear([0.0, 0.0], [1.0, 2.0])


def test_program_fields_are_checked():
    ok = TorqueProgram(gamma_td=0.1, gamma_ref=PP.constant(0.1))
    check_program(ok, "test", 4.0)
    assert ok.varies_in_time and not TorqueProgram(gamma_td=0.1).varies_in_time
    with pytest.raises(ValueError, match=r"TorqueProgram.gamma_ref .* PiecewisePolynomial"):
        check_program(TorqueProgram(gamma_td=0.1, gamma_ref=0.1), "test", 4.0)
    with pytest.raises(ValueError, match="stance_gamma_ref"):
        check_program(TorqueProgram(gamma_td=0.1, stance_kp=10.0), "test", 4.0)
    with pytest.raises(ValueError, match=r"TorqueProgram.stance_kd .* >= 0"):
        check_program(TorqueProgram(gamma_td=0.1, stance_kd=-1.0,
                                    stance_gamma_ref=PP.constant(0.0)), "test", 4.0)
    with pytest.raises(ValueError, match=r"TorqueProgram.stance_torque_ff .* Detailed Model"):
        check_program(TorqueProgram(gamma_td=0.1, stance_torque_ff=PP.constant(0.0)), "test",
                      math.inf, constant_only=True)
