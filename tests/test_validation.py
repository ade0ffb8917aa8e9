"""Bad input: a clear error naming the parameter (as the value given), before anything runs;
numpy scalars accepted as the numbers they are."""
import math
from dataclasses import fields

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers import make_controller
from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.controllers.pd import FixedPDController
from monopod.controllers.raibert import RaibertController
from monopod.params import MODERATE, SOFT, TABLE4_ROBOT, Terrain

SET_POINTS = Targets(0.33, 0.8)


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


@pytest.mark.parametrize("field", [f.name for f in fields(S.SimOptions)])
@pytest.mark.parametrize("bad", [math.nan, True, "1"], ids=["nan", "bool", "str"])
def test_every_sim_option_refuses_nan_booleans_and_text(field, bad):
    if field == "count_steps" and bad is True:
        return                          # the one boolean option
    with pytest.raises(ValueError, match=f"SimOptions.{field} = "):
        S.SimOptions(**{field: bad})


@pytest.mark.parametrize("make, named", [
    (lambda: S.flight_state(TABLE4_ROBOT, True, 0.8), "body_height = True"),
    (lambda: S.flight_state(TABLE4_ROBOT, 0.33, 0.8, gamma=np.bool_(True)), "gamma = "),
    (lambda: S.DMState((True, 0.0, 0.0, 0.0), (0.0,) * 4), "DMState.q = "),
    (lambda: S.DMState((0.3, 0.0, 0.0, 0.0), (0.0, math.nan, 0.0, 0.0)), "DMState.qdot = "),
    (lambda: S.SMState((0.0, 0.33, 0.8)), "SMState.state = "),
    (lambda: FixedPDController(gamma_td=True), "controller pd: gamma_td = True"),
    (lambda: FixedPDController(gamma_td=0.1, kd=True), "controller pd: kd = True"),
    (lambda: FixedPDController(gamma_td="0.1"), "controller pd: gamma_td = '0.1'"),
    (lambda: RaibertController(TABLE4_ROBOT, k_x=True), "controller raibert: k_x = True"),
    (lambda: RaibertController(TABLE4_ROBOT, stance_torque=np.bool_(False)),
     "controller raibert: stance_torque = "),
    (lambda: TABLE4_ROBOT.with_(M=True), "M = True"),
    (lambda: Terrain("t", k_g=2e5, mu_s=True, mu_c=0.5), "mu_s = True"),
    (lambda: S.simulate(TABLE4_ROBOT, MODERATE, FixedPDController(gamma_td=0.1),
                        S.flight_state(TABLE4_ROBOT, 0.33, 0.8), True, SET_POINTS),
     "duration = True"),
    (lambda: S.simulate_drop(1.0, 0.1, SOFT, 0.5, velocity=math.nan), "velocity = nan"),
], ids=["flight_height", "flight_gamma", "dm_q", "dm_qdot", "sm_state", "pd_gamma", "pd_kd",
        "pd_text", "raibert_kx", "raibert_torque", "robot", "terrain", "duration", "drop"])
def test_booleans_nan_and_text_are_refused_where_numbers_are_expected(make, named):
    with pytest.raises(ValueError, match=named.replace("(", r"\(")):
        make()


def test_numpy_scalars_are_accepted_as_the_numbers_they_are():
    robot = TABLE4_ROBOT.with_(M=np.float32(4), tau_max=np.int64(4))
    assert type(robot.M) is float and robot == TABLE4_ROBOT
    assert type(Terrain("t", k_g=np.float32(2e5), mu_s=0.6, mu_c=0.5).k_g) is float
    raibert = make_controller("raibert", TABLE4_ROBOT, stance_torque=np.float32(4))
    assert type(raibert.stance_torque) is float and raibert.stance_torque == 4.0
    pd = make_controller("pd", TABLE4_ROBOT, SET_POINTS, gamma_td=np.float32(0.1),
                         stance_torque=np.float32(-4))
    assert pd.program.stance_torque == -4.0
    initial = S.flight_state(TABLE4_ROBOT, np.float64(0.33), np.float32(0.8))
    assert all(type(v) is float for v in (*initial.q, *initial.qdot))
    result = S.simulate(TABLE4_ROBOT, MODERATE, pd, initial, np.float32(0.05), SET_POINTS)
    assert result.status == "complete" and result.t[-1] == pytest.approx(0.05)


class _NoProgramAtStart(Controller):
    name = "no_program"

    def initial_program(self, targets):
        return {"gamma_td": 0.1}         # a dict, not a TorqueProgram

    def on_foot_off(self, m, targets):
        return TorqueProgram(gamma_td=0.1)


def test_a_controller_returning_no_program_at_the_start_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match=r"controller no_program \(_NoProgramAtStart\) returned"):
        S.simulate(TABLE4_ROBOT, MODERATE, _NoProgramAtStart(),
                   S.flight_state(TABLE4_ROBOT, 0.33, 0.8), 0.2, SET_POINTS)
