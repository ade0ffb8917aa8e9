"""Signatures that cannot be misused: options keyword-only, records built by keyword, the
OCP's problem frozen and validated again when a variant is derived."""
import dataclasses
import math

import numpy as np
import pytest

from monopod import FixedPDController, Targets, TorqueProgram, ocp, sim
from monopod.controllers.xmp2_robust import RobustStep
from monopod.params import RIGID, SOFT, TABLE4_ROBOT, make_terrain

PROBLEM = ocp.StrideProblem(TABLE4_ROBOT, SOFT, 0.33, 0.8)


def test_solve_stride_takes_its_options_by_name_only():
    with pytest.raises(TypeError, match="positional argument"):
        ocp.solve_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, "effort")


def test_simulate_takes_its_options_by_name_only():
    with pytest.raises(TypeError, match="positional argument"):
        sim.simulate(TABLE4_ROBOT, SOFT, FixedPDController(0.0),
                     sim.flight_state(TABLE4_ROBOT, 0.33, 0.8), 0.1, Targets(0.33, 0.8),
                     sim.SimOptions())


def test_the_problem_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PROBLEM.xdot_des = 1.0


@pytest.mark.parametrize(("change", "name"), [
    ({"xdot_des": 5.0}, "xdot_des"),
    ({"h_des": 0.2}, "h_des"),
    ({"terrain": RIGID}, "terrain"),
    ({"objective": "speed"}, "objective"),
    ({"recompressions": 99}, "recompressions"),
])
def test_a_derived_problem_is_validated_again(change, name):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(PROBLEM, **change)


def test_a_derived_problem_has_its_own_phases_and_settings():
    slipping = dataclasses.replace(PROBLEM, allow_slip=True, xdot_des=1)
    assert slipping.phases == ocp.SLIP_PHASES and PROBLEM.phases == ocp.PHASES
    assert slipping.xdot_des == 1.0 and isinstance(slipping.xdot_des, float)
    assert PROBLEM.settings == ocp.OcpSettings()           # None stands for the defaults
    ringing = dataclasses.replace(PROBLEM, recompressions=2)
    assert ringing.phases.count("compression") == 1 and "recompression_2" in ringing.phases


def test_in_place_only_on_deforming_ground():
    assert not dataclasses.replace(PROBLEM, in_place=True).in_place   # SOFT keeps no crater
    clay = make_terrain("soft", max_lambda=2)
    crater = ocp.StrideProblem(TABLE4_ROBOT, clay, 0.33, 0.0, recompressions=2, in_place=True)
    assert crater.in_place and crater.recompressions == 0 and crater.phases == ocp.PHASES


def test_the_replay_route_refuses_slip():
    with pytest.raises(ValueError, match="allow_slip"):
        ocp.stride.solve_by_replay(dataclasses.replace(PROBLEM, allow_slip=True))


@pytest.mark.parametrize("record", [RobustStep, TorqueProgram, ocp.StrideGuess,
                                    ocp.OcpSettings, sim.SimOptions])
def test_records_are_built_by_keyword(record):
    fields = [f for f in dataclasses.fields(record) if f.init]
    with pytest.raises(TypeError, match="positional argument"):
        record(*[math.nan] * len(fields))


def test_a_guess_by_keyword_keeps_each_value_in_its_field():
    t = np.linspace(0.0, 0.4, 5)
    guess = ocp.StrideGuess(durations=np.full(4, 0.1), t=t, q=np.zeros((5, 4)),
                            qdot=np.ones((5, 4)), tau=np.zeros(5), F_t=np.zeros(5), y_e=1e-3,
                            source="test")
    assert guess.y_e == 1e-3 and guess.source == "test" and guess.phases == ocp.PHASES
    assert np.all(guess.qdot == 1.0)
