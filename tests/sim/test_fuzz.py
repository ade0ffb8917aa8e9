"""Property-based fuzzing of the closed-loop simulator (hypothesis).

Random compliant terrains (k_g, mu_s >= mu_c, c_a, n, max_lambda, as `monopod simulate
--terrain` takes them), set points (h_des, xdot_des), initial apexes (h0, xdot0) and every
controller of `monopod.controllers.CONTROLLERS`, for 1-1.5 s of simulated time at the
default SimOptions. The ranges reach past where the paper's controllers work (many runs
fall) and past where the input is valid (apexes below the leg length: bad input).

Properties of every example:

- `monopod.sim.simulate` raises nothing but the documented errors: ValueError for bad input
  (before the run advances: a ValueError from inside the loop is not bad input) and
  `monopod.results.SimulationError` for a stopped run, which carries the partial result;
- no NaN (or inf) in any array of the result, complete or partial, nor in any field of a
  finished gait, except the apex (time, height, speed), NaN together when the gait's flight
  has no apex;
- the energy books close: per gait |balance_residual| within the integration tolerance
  `books_tolerance` (from the integrator's rtol and atol, see there);
- the terrain never creates energy: per gait, the ground's net work (normal + tangential)
  is at most that same integration tolerance above zero (the normal force of (16)-(22) gives
  back at most what it took: with y_e from (22) the restitution work is the compression
  work times (y_max - y_e) / y_max; friction only dissipates);
- every touchdown starts at zero penetration of the surface it lands on (monopod/terrain.py:
  the crater-hole rule), within what locating the event to event_tol allows;
- a run the simulator ended as 'fell at ...' is a fall by `studies.fall_time`.

The exit codes of `monopod simulate` (0 ok, 1 fell, 2 bad input, 3 simulator stopped) are
checked against the outcome of the same inputs on a few examples (`test_exit_codes...`).

Profiles: "ci" (default: 200 examples, derandomized, so every CI run draws the same ones),
"fuzz" (10 000 fresh random examples, `make fuzz`, which runs tests/fuzz_report.py and
prints the counts by outcome). MONOPOD_FUZZ_PROFILE selects one for pytest.
"""
from __future__ import annotations

import contextlib
import io

import pytest
from hypothesis import example, given, note, settings

from monopod import cli
from tests.helpers.fuzzing import (
    CRATER_EDGE_BUG,
    PROFILE,
    Case,
    cases,
    check_case,
    problems_of,
    simulate_case,
)


@pytest.mark.slow
@settings(settings.get_profile(PROFILE))
@given(cases())
def test_random_runs_end_as_documented_with_closed_books(case):
    check_case(case)


EXIT_CODES = {"ok": 0, "fell": 1, "bad input": 2, "stopped": 3}
"""The documented exit status of `monopod simulate` for each outcome."""


def _exit_code(args: list[str]) -> int:
    """cli.main(args), its printing swallowed; argparse's own exit status counts too."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            return cli.main(args)
        except SystemExit as exc:
            return int(exc.code)


# One input per documented outcome, so that every exit code is exercised on every run.
OUTCOME_EXAMPLES = {
    "ok": Case("xmp2", k_g=2.0e5, mu_s=0.6, mu_c=0.5, c_a=0.2, n=1.5, max_lambda=1.0,
               h_des=0.33, xdot_des=0.8, h0=0.33, xdot0=0.8, duration=1.0),   # Table 3 moderate
    "fell": Case("pd", k_g=8.1e5, mu_s=0.6, mu_c=0.5, c_a=0.02, n=1.8, max_lambda=2.8,
                 h_des=0.42, xdot_des=0.86, h0=0.40, xdot0=1.5, duration=1.0),
    # a tensile release: heavy ground damping pulls the foot out faster than the force law
    # can follow (c_a = 5 s/m)
    "stopped": Case("xmp2", k_g=2.0e5, mu_s=0.6, mu_c=0.5, c_a=5.0, n=1.5, max_lambda=1.0,
                    h_des=0.33, xdot_des=0.8, h0=0.33, xdot0=0.8, duration=1.0),
    "bad input": Case("raibert", k_g=2.0e5, mu_s=0.6, mu_c=0.5, c_a=0.2, n=1.5,
                      max_lambda=1.0, h_des=0.33, xdot_des=0.8, h0=0.29, xdot0=0.8,
                      duration=1.0),                   # h0 < L: the foot starts in the ground
}


def test_the_outcome_examples_have_their_outcomes():
    assert {name: simulate_case(case).outcome for name, case in OUTCOME_EXAMPLES.items()} == {
        name: name for name in OUTCOME_EXAMPLES}


def _with_outcome_examples(test):
    for name, case in OUTCOME_EXAMPLES.items():
        test = example(case).via(name)(test)
    return test


@settings(settings.get_profile(PROFILE), max_examples=8)
@given(cases())
@_with_outcome_examples
def test_exit_codes_of_monopod_simulate_match_the_outcome(case):
    run = simulate_case(case)
    note(f"outcome {run.outcome}: {run.message}")
    assert _exit_code(case.cli_args()) == EXIT_CODES[run.outcome]


def test_a_foot_crossing_a_crater_edge_below_the_surface_does_not_tunnel():
    """Found by the fuzzing property (shrunk): the located edge lay past the crater's
    radius by more than the old 1e-12 m look-back, so the foot lost its hole and flew 0.1 m
    under the surface, landing with a 14 kN force step (the ground created 684 J)."""
    case = Case("pd", k_g=100000.0, mu_s=1.0, mu_c=0.0, c_a=0.0, n=1.0, max_lambda=1.5,
                h_des=0.375, xdot_des=0.0, h0=0.375, xdot0=1.0, duration=1.0)
    run = simulate_case(case)
    problems = problems_of(run.result, run.robot)
    assert not any(p.startswith(CRATER_EDGE_BUG) for p in problems), problems
