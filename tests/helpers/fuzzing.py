"""The simulator's fuzzing inputs and properties (hypothesis), shared by
tests/sim/test_fuzz.py (the property on a fixed sample), tests/sim/test_tight_tolerances.py
and tests/fuzz_report.py (`make fuzz`). The properties are described in test_fuzz.py."""
from __future__ import annotations

import math
import os
import traceback
from collections import Counter
from dataclasses import dataclass, fields

import numpy as np
from hypothesis import note, settings
from hypothesis import strategies as st

from monopod import cli, sim, studies
from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Targets
from monopod.params import G
from monopod.results import GaitSummary, SimResult, SimulationError

settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True,
                          database=None, print_blob=True)
settings.register_profile("fuzz", max_examples=int(os.environ.get("MONOPOD_FUZZ_EXAMPLES",
                                                                  10_000)),
                          deadline=None, database=None, print_blob=True)
PROFILE = os.environ.get("MONOPOD_FUZZ_PROFILE", "ci")

# IDAS keeps every step's local error within rtol |y_i| + atol per state component y_i
# (weighted RMS norm) and the books are IDAS quadratures of the same steps, so a gait's
# residual is the global integration error of E(q, q̇) (no modelling floor: test_energy
# shows it falling with rtol). A state error δy moves E by about Σ |∂E/∂y_i| δy_i: rtol
# relative to the energy that flows in the gait (stride_energy), plus atol times the forces
# (∂E/∂q: ground force, weight) and momenta (∂E/∂q̇) in the gait. The global error of a
# variable-step BDF run over a gait's few hundred steps is commonly 1-100 times its local
# tolerance: GLOBAL_ERROR_FACTOR.
OPTIONS = sim.SimOptions()
GLOBAL_ERROR_FACTOR = 100.0


def books_tolerance(result: SimResult, gait: GaitSummary, robot) -> float:
    """The integration tolerance (J) of one gait's energy books (see above)."""
    inside = (result.t >= gait.t_start) & (result.t <= gait.t_lo)
    mass = robot.M + robot.m_l
    force = (np.abs(result.F_g[inside]).max(initial=0.0)
             + np.abs(result.F_t[inside]).max(initial=0.0) + mass * G)
    momentum = mass * np.linalg.norm(result.body_vel[inside], axis=1).max(initial=0.0)
    return GLOBAL_ERROR_FACTOR * (OPTIONS.rtol * gait.stride_energy
                                  + OPTIONS.atol * (force + momentum))


APEX_FIELDS = ("t_apex", "apex_height", "apex_speed")
OUTCOMES = ("ok", "fell", "stopped", "bad input")
outcomes: Counter = Counter()
"""Outcomes of every example this process ran (tests/fuzz_report.py prints them)."""


@dataclass(frozen=True)
class Case:
    """One fuzzing input, in the units of `monopod simulate`'s options."""

    controller: str
    k_g: float          # N/m^n
    mu_s: float         # -
    mu_c: float         # -, <= mu_s
    c_a: float          # s/m
    n: float            # -
    max_lambda: float   # -, 1: no permanent deformation
    h_des: float        # m
    xdot_des: float     # m/s
    h0: float           # m
    xdot0: float        # m/s
    duration: float     # s

    def terrain_text(self) -> str:
        """The --terrain argument (repr: the floats round-trip exactly)."""
        return (f"kg={self.k_g!r},mu_s={self.mu_s!r},mu_c={self.mu_c!r},c_a={self.c_a!r},"
                f"n={self.n!r},max_lambda={self.max_lambda!r}")

    def cli_args(self) -> list[str]:
        """`monopod simulate` with these inputs (options as --opt=value: negative numbers)."""
        return ["simulate", f"--controller={self.controller}",
                f"--terrain={self.terrain_text()}", f"--h-des={self.h_des!r}",
                f"--xdot-des={self.xdot_des!r}", f"--h0={self.h0!r}",
                f"--xdot0={self.xdot0!r}", f"--duration={self.duration!r}"]


def _float(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def cases(draw) -> Case:
    """Terrains around Table 3's (k_g 10^4.5-10^6.5 N/m^n, with or without damping and
    permanent deformation), set points and initial apexes around the paper's (some below
    the leg length L = 0.3 m or with the foot in the ground: bad input)."""
    mu_s = draw(_float(0.1, 1.2))
    max_lambda = draw(st.one_of(st.just(1.0), _float(1.0, 4.0)))
    return Case(controller=draw(st.sampled_from(sorted(CONTROLLERS))),
                k_g=10.0 ** draw(_float(4.5, 6.5)), mu_s=mu_s,
                mu_c=mu_s * draw(_float(0.0, 1.0)), c_a=draw(_float(0.0, 0.6)),
                n=draw(_float(1.0, 2.0)), max_lambda=max_lambda,
                h_des=draw(_float(0.29, 0.42)), xdot_des=draw(_float(-0.3, 1.5)),
                h0=draw(_float(0.3, 0.42)), xdot0=draw(_float(-0.3, 1.5)),
                duration=draw(_float(1.0, 1.5)))


@dataclass
class Run:
    """What one Case gave: the outcome (OUTCOMES), the result (None for bad input), the
    error's message, the robot (None if the terrain was refused)."""

    outcome: str
    result: SimResult | None
    message: str
    robot: object


def _raised_while_advancing(exc: BaseException) -> bool:
    """Whether exc came out of the hybrid loop's step (sim.hybrid._advance), i.e. after the
    input was accepted and the run had started."""
    return any(frame.name == "_advance" and frame.filename.endswith(os.path.join("sim",
                                                                                 "hybrid.py"))
               for frame in traceback.extract_tb(exc.__traceback__))


def simulate_case(case: Case) -> Run:
    """Run `case` as `monopod simulate` does (the same terrain parser, robot, controller
    and initial apex) through `monopod.sim.simulate`, letting undocumented errors through.
    """
    robot = None
    try:
        terrain = cli.parse_terrain(case.terrain_text())
        robot = studies.robot_for(terrain)
        targets = Targets(case.h_des, case.xdot_des)
        controller = make_controller(case.controller, robot, targets)
        initial = sim.flight_state(robot, case.h0, case.xdot0)
        result = sim.simulate(robot, terrain, controller, initial, case.duration, targets)
    except ValueError as exc:
        if _raised_while_advancing(exc):
            raise AssertionError(f"a ValueError from inside the run: {exc}") from exc
        return Run("bad input", None, str(exc), robot)
    except SimulationError as exc:
        assert exc.result is not None, "a SimulationError without its partial result"
        # a failure after a fall counts as the fall (studies.run_study, monopod simulate)
        fell = studies.fall_time(exc.result, robot.L) is not None
        return Run("fell" if fell else "stopped", exc.result, str(exc), robot)
    fell = studies.fall_time(result, robot.L) is not None
    if result.status.startswith("fell"):
        assert fell, f"status {result.status!r} but studies.fall_time sees no fall"
    return Run("fell" if fell else "ok", result, result.status, robot)


def problems_of(result: SimResult, robot, event_tol: float = OPTIONS.event_tol) -> list[str]:
    """What is wrong with a result of `robot` (module docstring): NaN, books that do not
    close, ground that creates energy, a touchdown below the surface it lands on; [] if
    nothing."""
    found = [f"non-finite values in {name}" for name in SimResult.ARRAYS
             if not np.all(np.isfinite(getattr(result, name)))]
    for e in result.events_of("crater_edge"):
        if e.q[3] < 0.0 and not e.info["in_hole"]:
            found.append(f"{CRATER_EDGE_BUG} at t = {e.t:.6f} s, x_ft = {e.q[2]:.9f} m, "
                         f"y_ft = {e.q[3]:.3e} m")
    for e in result.events_of("touchdown"):
        # the terrain's rule: every touchdown starts at zero penetration of its surface
        # (y = -y_e); an event located to event_tol (s) is that close in time to it
        depth = -e.q[3] - e.info["y_e"]
        if abs(depth) > 10 * event_tol * abs(e.qdot[3]) + 1e-12:
            found.append(f"touchdown at t = {e.t:.6f} s, x_ft = {e.q[2]:.6f} m, "
                         f"{depth:.3e} m below the surface y = -{e.info['y_e']:.3e} m "
                         "it lands on")
    for g in result.gaits:
        undefined = [f.name for f in fields(GaitSummary) if f.name not in APEX_FIELDS
                     and not math.isfinite(getattr(g, f.name))]
        if undefined:
            found.append(f"gait {g.index}: {undefined} undefined")
        apex = [math.isfinite(getattr(g, name)) for name in APEX_FIELDS]
        if any(apex) and not all(apex):
            found.append(f"gait {g.index}: apex only partly defined")
        tolerance = books_tolerance(result, g, robot)
        if not abs(g.balance_residual) <= tolerance:
            found.append(f"gait {g.index}: books off by {g.balance_residual:.3e} J "
                         f"(tolerance {tolerance:.3e} J; the stride energy "
                         f"{g.stride_energy:.3e} J)")
        ground = g.ground_work_normal + g.ground_work_tangential
        if not ground <= tolerance:
            found.append(f"gait {g.index}: the ground did {ground:.3e} J of net work "
                         f"(created energy; tolerance {tolerance:.3e} J)")
    return found


# The crater-hole rule of monopod/terrain.py: a foot in flight below y = 0 that leaves a
# crater stays in its hole (a regression: the simulator once put it on the undeformed
# ground instead, where it flew under the surface; test_a_foot_crossing_...).
CRATER_EDGE_BUG = "a crater edge crossed below y = 0 with no hole"

findings: list[tuple[Case, str, list[str]]] = []
"""(case, outcome, problems) of every example with problems, when COLLECT is set."""
COLLECT = False
"""tests/fuzz_report.py sets it: problems are collected in `findings` instead of failing."""


def check_case(case: Case) -> None:
    """The property of one example (the test module's docstring): documented errors only,
    no NaN, closed books, a ground that creates no energy. With COLLECT set, problems
    are appended to `findings` instead of failing."""
    note(f"case {case}\nmonopod {' '.join(case.cli_args())}")
    try:
        run = simulate_case(case)
    except Exception as exc:    # an undocumented error: the property's first failure
        if not COLLECT:
            raise
        outcomes["undocumented error"] += 1
        findings.append((case, "undocumented error", [f"{type(exc).__name__}: {exc}"]))
        return
    outcomes[run.outcome] += 1
    note(f"outcome {run.outcome}: {run.message}")
    problems = [] if run.result is None else problems_of(run.result, run.robot)
    if COLLECT and problems:
        findings.append((case, run.outcome, problems))
        return
    assert not problems, "\n".join(problems)


