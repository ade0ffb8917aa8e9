"""The stance-torque bounds are the same for every controller: one rule
(controllers.base.check_torque, |τ| <= the robot's τ_max) refuses a stance or slip torque
beyond it, naming the parameter and the controller, and the simulator never applies
|τ| > τ_max."""
import numpy as np
import pytest

from monopod import cli
from monopod import sim as S
from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.controllers.pd import FixedPDController, OpenLoopController
from monopod.params import FIG2_ROBOT, MODERATE, RIGID, SOFT, TABLE4_ROBOT

TAU_MAX = TABLE4_ROBOT.tau_max   # 4 Nm, Table 4
SET_POINTS = Targets(0.33, 0.8)


@pytest.mark.parametrize("controller", ["pd", "raibert"])
@pytest.mark.parametrize("torque", [50.0, -4.5])
def test_the_cli_refuses_a_stance_torque_beyond_tau_max(controller, torque, capsys):
    code = cli.main(["simulate", "--controller", controller, f"--stance-torque={torque}",
                     "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"controller {controller}: stance_torque = {torque}" in err and "[-4, 4] Nm" in err


@pytest.mark.parametrize("controller", ["pd", "raibert"])
def test_a_stance_torque_at_tau_max_is_accepted(controller, capsys):
    assert cli.main(["simulate", "--controller", controller, f"--stance-torque={-TAU_MAX}",
                     "--duration", "0.1"]) in (0, 1)


@pytest.mark.parametrize("controller", ["pd", "raibert"])
def test_the_registry_bounds_the_torque_by_the_robot(controller):
    with pytest.raises(ValueError, match=f"controller {controller}: stance_torque"):
        make_controller(controller, TABLE4_ROBOT, SET_POINTS, stance_torque=4.01)
    # the Simple Model has no torque limit
    make_controller(controller, FIG2_ROBOT, SET_POINTS, stance_torque=50.0)


@pytest.mark.parametrize("program", [dict(stance_torque=50.0),
                                     dict(slip_torque=-5.0, slip_duration=0.01)],
                         ids=["stance_torque", "slip_torque"])
def test_the_simulator_refuses_a_program_beyond_tau_max_before_the_run(program):
    """A FixedPDController built without the robot: the simulator checks it."""
    parameter = next(iter(program))
    with pytest.raises(ValueError, match=f"controller pd \\(FixedPDController\\): {parameter}"):
        S.simulate(TABLE4_ROBOT, SOFT, FixedPDController(gamma_td=0.1, **program),
                   S.flight_state(TABLE4_ROBOT, 0.33, 0.8), 0.5, SET_POINTS)


def test_the_simple_model_has_no_torque_limit():
    r = S.simulate(FIG2_ROBOT, RIGID, FixedPDController(gamma_td=0.1, stance_torque=-5.0),
                   S.flight_state(FIG2_ROBOT, 0.33, 0.8), 0.3, SET_POINTS)
    assert np.abs(r.tau).max() == 5.0


class _Greedy(Controller):
    """A controller that asks for 10 Nm at its first foot-off."""

    name = "greedy"

    def initial_program(self, targets):
        return TorqueProgram(gamma_td=0.1)

    def on_foot_off(self, m, targets):
        return TorqueProgram(gamma_td=0.1, stance_torque=10.0)


def test_a_program_beyond_tau_max_returned_at_a_foot_off_is_refused_naming_the_controller():
    with pytest.raises(ValueError, match=r"controller greedy \(_Greedy\): stance_torque = 10.0"):
        S.simulate(TABLE4_ROBOT, MODERATE, _Greedy(), S.flight_state(TABLE4_ROBOT, 0.33, 0.8),
                   1.0, SET_POINTS)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_no_controller_makes_the_simulator_apply_more_than_tau_max(name):
    """Every registered controller on a hard set point (0.42 m, 1.5 m/s: the paper's
    controllers ask for more than τ_max) runs through the simulator's check of every
    program and applies at most τ_max, reaching it where they saturate. tracking, which
    holds a stride only where one exists, at the Fig. 10 set point on that ground."""
    targets = Targets(0.42, 1.5) if name != "tracking" else Targets(0.33, 0.8)
    controller = make_controller(name, TABLE4_ROBOT, targets, terrain=SOFT)
    result = S.simulate(TABLE4_ROBOT, SOFT, controller, S.flight_state(TABLE4_ROBOT, 0.36, 1.2),
                        1.0, targets)
    assert np.abs(result.tau).max() <= TAU_MAX
    if name in ("mp", "xmp2", "xmp2_full"):
        assert np.abs(result.tau).max() == TAU_MAX     # saturated, not exceeded


def test_an_open_loop_torque_beyond_tau_max_is_saturated():
    """The open-loop replay of an optimal control solution is saturated, not refused (the
    solution lies on ±τ_max up to IPOPT's bound relaxation)."""
    result = S.simulate(TABLE4_ROBOT, SOFT, OpenLoopController([0.0, 0.05], [50.0, -50.0]),
                        S.flight_state(TABLE4_ROBOT, 0.33, 0.0), 0.1, Targets(0.33, 0.0))
    assert result.tau.max() == TAU_MAX and result.tau.min() == -TAU_MAX
