"""Tight tolerances work: IDAS at atol 1e-12 (rtol 1e-8 to 1e-10) integrates drops and hops
from t = 0, and its events converge to an independent reference as rtol falls.

The cause of the former IDA_CONV_FAIL at t = 0 (docs/CASADI_NOTES.md): the corrector's
convergence test weighed the algebraic accelerations that are 0 in a vertical drop by
1/atol, below what their residual can be evaluated to; the algebraic variables now have
their own absolute tolerance (monopod.sim.events.ALGEBRAIC_ATOL_FLOOR).
"""
import contextlib
import io

import pytest

from monopod import cli, sim, studies
from monopod.controllers import make_controller
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import SOFT, TABLE4_ROBOT, permanent_deformation
from monopod.results import SimulationError
from tests.helpers.dm_vertical_reference import vertical_hops
from tests.helpers.fuzzing import Case, problems_of

KINDS = ("touchdown", "max_compression", "foot_off", "apex")
BODY_HEIGHT_M = 0.40
# the largest event-time (s) and residual-depth (m) errors against the scipy reference at
# each rtol (atol 1e-12); measured: 1.7e-9 and 3.9e-9 s at rtol 1e-8, 1.2e-10 and 1.5e-10 s
# at rtol 1e-10 (the reference itself at rtol 1e-10); y_e within 2.2e-11 m
BOUNDS = {1e-8: (2e-8, 1e-10), 1e-10: (1e-9, 1e-10)}


def _vertical_run(terrain, rtol: float, atol: float = 1e-12):
    """A vertical drop from rest (γ ≡ 0, τ ≡ 0) through two contacts and a hop."""
    return sim.simulate(TABLE4_ROBOT, terrain, FixedPDController(gamma_td=0.0, stance_torque=0.0),
                        sim.flight_state(TABLE4_ROBOT, BODY_HEIGHT_M, 0.0), 0.62,
                        Targets(0.33, 0.0), options=sim.SimOptions(rtol=rtol, atol=atol,
                                                                   event_tol=1e-10))


def _errors(result, reference) -> tuple[float, float]:
    """The largest |Δt| (s) over the reference's events and |Δy_e| (m) over its maximum
    compressions, after checking that the events come in the reference's order."""
    ours = [e for e in result.events if e.kind in KINDS][:len(reference)]
    assert [e.kind for e in ours] == [kind for _, kind, _ in reference]
    dt = max(abs(e.t - t) for e, (t, _, _) in zip(ours, reference, strict=True))
    dy = max(abs(e.info["y_e"] - value) for e, (_, kind, value) in zip(ours, reference, strict=True)
             if kind == "max_compression")
    return dt, dy


@pytest.mark.parametrize("max_lambda", [1.0, 2.0], ids=["hunt_crossley", "deforming"])
def test_vertical_drops_converge_to_the_reference_at_atol_1e_12(max_lambda, capfd):
    terrain = SOFT if max_lambda == 1.0 else permanent_deformation(SOFT, max_lambda)
    reference = vertical_hops(TABLE4_ROBOT, terrain.k_g, terrain.b_g, terrain.n,
                              max_lambda - 1.0, 1.0, BODY_HEIGHT_M, contacts=2)
    errors = {}
    for rtol, (dt_bound, dy_bound) in BOUNDS.items():
        result = _vertical_run(terrain, rtol)
        assert result.status == "complete"
        errors[rtol] = _errors(result, reference)
        assert errors[rtol][0] < dt_bound and errors[rtol][1] < dy_bound, (rtol, errors[rtol])
    assert errors[1e-10][0] < errors[1e-8][0]          # the error falls with rtol
    # a run that succeeded prints nothing (IDAS wrote its corrector failures to stderr)
    assert capfd.readouterr().err == ""


def test_forward_hops_at_atol_1e_12_agree_with_cvodes():
    """A hop with forward speed on deforming ground (slip, stick, a leg that swings):
    IDAS on the DAE at atol 1e-12 and CVODES on its explicit ODE form (no algebraic
    variables), both at rtol 1e-10, give the same events to 1e-8 s; IDAS at rtol 1e-8
    agrees with them to 1e-6 s."""
    terrain = permanent_deformation(SOFT, 2.0)

    def run(rtol, solver):
        result = sim.simulate(TABLE4_ROBOT, terrain, make_controller("xmp2", TABLE4_ROBOT),
                              sim.flight_state(TABLE4_ROBOT, 0.33, 0.8), 0.8,
                              Targets(0.33, 0.8),
                              options=sim.SimOptions(rtol=rtol, atol=1e-12, solver=solver))
        assert result.status == "complete"
        return [(e.kind, e.t) for e in result.events]

    fine, other_solver, coarse = run(1e-10, "idas"), run(1e-10, "cvodes"), run(1e-8, "idas")
    assert [k for k, _ in fine] == [k for k, _ in other_solver] == [k for k, _ in coarse]
    assert "slip_to_stick" in dict(fine) and len(fine) > 15
    assert max(abs(a - b) for (_, a), (_, b) in zip(fine, other_solver, strict=True)) < 1e-8
    assert max(abs(a - b) for (_, a), (_, b) in zip(fine, coarse, strict=True)) < 1e-6


# Fuzzing inputs (tests/sim/test_fuzz.py) that stopped with IDA_CONV_FAIL at t = 0 at
# rtol 1e-9, atol 1e-12 even after the former retry with a larger first step (18 of the
# CI profile's 200 examples did): one starting in flight, one starting in stick.
TIGHT_CASES = [
    Case("mp", k_g=272707.7389073577, mu_s=1.0, mu_c=0.294849964457836, c_a=1e-05, n=1.0,
         max_lambda=1.0, h_des=0.4120664671842285, xdot_des=3.8282639464018946e-148,
         h0=0.4120664671842285, xdot0=0.4120664671842285, duration=1.0),
    Case("xmp2", k_g=31622.776601683792, mu_s=0.3, mu_c=0.0, c_a=0.5030382397345553,
         n=1.3316320564973587, max_lambda=1.0, h_des=0.4146197225081175,
         xdot_des=-2.6203974637896047e-14, h0=0.3, xdot0=-5.6077749209256876e-275,
         duration=1.0),
]


@pytest.mark.parametrize("case", TIGHT_CASES, ids=["flight_start", "stick_start"])
def test_fuzzing_cases_that_failed_at_t0_run_at_tight_tolerances(case):
    terrain = cli.parse_terrain(case.terrain_text())
    robot = studies.robot_for(terrain)
    targets = Targets(case.h_des, case.xdot_des)
    options = sim.SimOptions(rtol=1e-9, atol=1e-12)
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        result = sim.simulate(robot, terrain, make_controller(case.controller, robot, targets),
                              sim.flight_state(robot, case.h0, case.xdot0), case.duration,
                              targets, options=options)
    assert result.status == "complete" or result.status.startswith("fell")
    assert result.t[-1] > 0.5
    assert problems_of(result, robot, options.event_tol) == []
    assert stderr.getvalue() == ""


def test_an_integrator_failure_carries_sundials_message_and_prints_nothing(capfd):
    """CasADi writes SUNDIALS' reason to stderr; the simulator puts it into the error."""
    with pytest.raises(SimulationError, match=r"IDA_TOO_MUCH_WORK.*mxstep steps taken"):
        sim.simulate(TABLE4_ROBOT, SOFT, FixedPDController(gamma_td=0.1),
                     sim.flight_state(TABLE4_ROBOT, 0.4, 0.5), 0.3, Targets(0.33, 0.5),
                     options=sim.SimOptions(max_num_steps=3))
    assert capfd.readouterr().err == ""
