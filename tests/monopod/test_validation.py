"""Bad input: a clear error naming the parameter, before anything runs."""
import math

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.params import MODERATE, TABLE4_ROBOT


@pytest.mark.parametrize("h_des, xdot_des, named", [
    (math.nan, 0.8, "h_des = nan"), (0.33, 1e300, "xdot_des = 1e+300"),
    (True, 0.8, "h_des = True"), (0.33, math.inf, "xdot_des = inf"), (-0.1, 0.8, "h_des")])
def test_targets_are_named_as_themselves(h_des, xdot_des, named):
    with pytest.raises(ValueError, match=named.replace("+", r"\+")):
        Targets(h_des, xdot_des)


def test_numpy_scalars_are_accepted_and_stored_as_floats():
    tg = Targets(np.float32(0.33), np.int64(1))
    assert type(tg.h_des) is float and tg.xdot_des == 1.0
    opt = S.SimOptions(rtol=np.float32(1e-6), n_grid=np.int64(50), max_gaits=np.int32(3))
    assert type(opt.rtol) is float and type(opt.n_grid) is int and opt.max_gaits == 3


@pytest.mark.parametrize("field, value", [
    ("fall_height_fraction", -1.0), ("fall_height_fraction", math.nan),
    ("fall_height_fraction", 2.0), ("n_grid", True), ("rtol", True), ("atol", "1e-9"),
    ("count_steps", 1), ("record", "sometimes"), ("record_every", 0),
    ("contact_end_force", math.inf), ("max_gaits", 2.5), ("record_budget_mb", 0.0)])
def test_every_sim_option_is_validated(field, value):
    with pytest.raises(ValueError, match=f"SimOptions.{field}"):
        S.SimOptions(**{field: value})


class _Broken(Controller):
    name = "broken"

    def initial_program(self, targets):
        return TorqueProgram(gamma_td=0.05)

    def on_foot_off(self, m, targets):
        return 0.5          # not a program


def test_a_controller_that_returns_no_program_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="_Broken"):
        S.simulate(TABLE4_ROBOT, MODERATE, _Broken(), S.flight_state(TABLE4_ROBOT, 0.33, 0.8),
                   1.0, Targets(0.33, 0.8))


@pytest.mark.parametrize("text", ["kg=2e5,kg=3e5,mu_s=0.6,mu_c=0.5",
                                  "kg=2e5,k_g=3e5,mu_s=0.6,mu_c=0.5"])
def test_a_terrain_parameter_given_twice_is_refused(text):
    from monopod.params import parse_terrain
    with pytest.raises(ValueError, match="repeats"):
        parse_terrain(text)


def test_terrain_numbers_take_numpy_scalars_and_refuse_booleans():
    from monopod.params import Terrain
    assert Terrain("x", k_g=np.float32(2e5), mu_s=0.5, mu_c=0.4).k_g == pytest.approx(2e5)
    with pytest.raises(ValueError, match="k_g = True"):
        Terrain("x", k_g=True, mu_s=0.5, mu_c=0.4)
