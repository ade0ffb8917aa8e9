"""Replay of an optimal stride's torque, open loop, in the hybrid simulator (monopod.sim)."""
from __future__ import annotations

import math

import numpy as np

from monopod.controllers.base import Targets
from monopod.controllers.pd import OpenLoopController
from monopod.ocp.solution import ResimulationFailed, StrideSolution
from monopod.params import DetailedModelParams, Terrain
from monopod.sim import DMState, SimulationError, simulate

STATE_NAMES = ("l", "gamma", "x_ft", "y_ft", "l_dot", "gamma_dot", "x_ft_dot", "y_ft_dot")
EVENT_KINDS = ("touchdown", "max_compression", "recompression", "foot_off",
               "stick_to_slip", "slip_to_stick")


def resimulate(solution: StrideSolution, robot: DetailedModelParams,
               terrain: Terrain) -> tuple[float, dict]:
    """Apply the optimal torque open loop from the stride's apex state for one period.

    Parameters
    ----------
    solution : StrideSolution
        The stride.
    robot : DetailedModelParams
        The simulated robot.
    terrain : Terrain
        The simulated terrain.

    Returns
    -------
    defect : float
        ‖(q, q̇)_sim − (q, q̇)_ocp‖_∞ at the end of the period (SI: m, rad, m/s, rad/s).
    detail : dict
        'defect' per state name, 'events' (counts by kind) and 'result' (the SimResult).

    Raises
    ------
    SimulationError
        The simulator stopped.
    """
    result = simulate(robot, terrain, OpenLoopController(solution.torque_t, solution.torque),
                      DMState(tuple(solution.q[0]), tuple(solution.qdot[0])),
                      solution.period, Targets(robot.L, 0.0))   # targets: unused open loop
    x_sim = np.concatenate([result.q[-1], result.qdot[-1]])
    x_ocp = np.concatenate([solution.q[-1], solution.qdot[-1]])
    defect = x_sim - x_ocp
    kinds = [e.kind for e in result.events]
    detail = {"defect": dict(zip(STATE_NAMES, map(float, defect))),
              "events": {k: kinds.count(k) for k in EVENT_KINDS},
              "result": result}
    return float(np.max(np.abs(defect))), detail


def check_resimulation(solution: StrideSolution, robot: DetailedModelParams,
                       terrain: Terrain, tolerance: float) -> None:
    """Re-simulate `solution` and store its defect and details on it.

    Parameters
    ----------
    solution : StrideSolution
        The stride; its resimulation_defect and resimulation_detail are set.
    robot, terrain : DetailedModelParams, Terrain
        The simulated robot and terrain.
    tolerance : float
        Largest accepted defect max |Δ(q, q̇)| (SI).

    Raises
    ------
    ResimulationFailed
        The replay fails, ends early, or leaves a defect > tolerance.
    """
    try:
        defect, detail = resimulate(solution, robot, terrain)
    except SimulationError as exc:
        raise ResimulationFailed(f"the open-loop re-simulation failed: {exc}", solution,
                                 math.inf, tolerance) from exc
    solution.resimulation_defect = defect
    solution.resimulation_detail = {k: v for k, v in detail.items() if k != "result"}
    status = detail["result"].status
    if status != "complete":
        raise ResimulationFailed(f"the open-loop re-simulation ended early ({status})",
                                 solution, math.inf, tolerance, detail["events"])
    if not defect <= tolerance:
        raise ResimulationFailed(
            f"re-simulation defect {defect:.2e} exceeds max_resimulation_defect "
            f"{tolerance:.1e} (IPOPT {solution.status}, objective {solution.objective} on "
            f"{solution.terrain})", solution, defect, tolerance, detail["events"])
