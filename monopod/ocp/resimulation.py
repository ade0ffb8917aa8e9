"""Replay of an optimal stride's torque, open loop, in the hybrid simulator (monopod.sim).

A hop in place in its own crater (StrideSolution.in_place) is the limit of the impact
sequence, λ_c = λ_r = λ_r^∞ around the crater surface y = −y_e; the simulator starts on
fresh ground, so that stride is replayed on the same force law as fresh ground:
(λ_r^∞ k_g + b_g ẏ_g) (y_g − y_e)^n of (18) is Hunt–Crossley ground of stiffness λ_r^∞ k_g
and damping b_g (c_a / λ_r^∞), its surface y_e deeper (the replay's y shifted by y_e).
"""
from __future__ import annotations

import math

import numpy as np

from monopod.controllers.base import Targets
from monopod.controllers.pd import OpenLoopController
from monopod.ocp.problem import IN_PLACE_INSTANCE
from monopod.ocp.solution import ResimulationFailed, StrideSolution
from monopod.params import DetailedModelParams, Terrain
from monopod.sim import DMState, SimulationError, simulate

STATE_NAMES = ("l", "gamma", "x_ft", "y_ft", "l_dot", "gamma_dot", "x_ft_dot", "y_ft_dot")
EVENT_KINDS = ("touchdown", "max_compression", "recompression", "foot_off",
               "stick_to_slip", "slip_to_stick")


def replay_ground(solution: StrideSolution, terrain: Terrain) -> tuple[Terrain, float]:
    """The terrain the replay runs on and the depth (m) of the surface the stride lands on.

    Parameters
    ----------
    solution : StrideSolution
        The stride.
    terrain : Terrain
        Its terrain.

    Returns
    -------
    (Terrain, float)
        `terrain` and 0 for a stride on fresh ground; for a hop in place in its own crater,
        the Hunt–Crossley ground of its force law (the module docstring) and y_e.
    """
    if not solution.in_place:
        return terrain, 0.0
    lam = float(terrain.lambda_r(IN_PLACE_INSTANCE))
    crater = Terrain(f"{terrain.name}, its crater at the limit", mu_s=terrain.mu_s,
                     mu_c=terrain.mu_c, model="hunt_crossley", k_g=lam * terrain.k_g,
                     c_a=terrain.c_a / lam, n=terrain.n, source="crater memory of a hop "
                     "in place")
    return crater, float(solution.y_e)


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
    ground, depth = replay_ground(solution, terrain)
    lift = np.array([0.0, 0.0, 0.0, depth])      # y measured from the landing surface
    result = simulate(robot, ground, OpenLoopController(solution.torque_t, solution.torque),
                      DMState(tuple(solution.q[0] + lift), tuple(solution.qdot[0])),
                      solution.period, Targets(robot.L, 0.0))   # targets: unused open loop
    x_sim = np.concatenate([result.q[-1] - lift, result.qdot[-1]])
    x_ocp = np.concatenate([solution.q[-1], solution.qdot[-1]])
    defect = x_sim - x_ocp
    kinds = [e.kind for e in result.events]
    detail = {"defect": dict(zip(STATE_NAMES, map(float, defect), strict=True)),
              "events": {k: kinds.count(k) for k in EVENT_KINDS},
              "result": result}
    return float(np.max(np.abs(defect))), detail


def check_resimulation(solution: StrideSolution, robot: DetailedModelParams,
                       terrain: Terrain, *, tolerance: float) -> None:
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
