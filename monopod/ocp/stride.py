"""The study entry point: solve the periodic-stride OCP and check it in the simulator."""
from __future__ import annotations

import casadi as ca

from monopod.ocp.guesses import crude_guess, xmp2_stride
from monopod.ocp.problem import OcpSettings, StrideProblem
from monopod.ocp.resimulation import check_resimulation
from monopod.ocp.solution import StrideGuess, StrideSolution
from monopod.ocp.transcription import DirectCollocation
from monopod.params import DetailedModelParams, Terrain


def solve_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float, xdot_des: float,
                 objective: str = "effort", guess: str | StrideGuess = "xmp2",
                 settings: OcpSettings | None = None, resimulate_check: bool = True,
                 functions: dict[str, ca.Function] | None = None) -> StrideSolution:
    """Solve the periodic-stride OCP and re-simulate the result open loop.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (Table 4).
    terrain : Terrain
        A compliant terrain.
    h_des : float
        Apex height target (m).
    xdot_des : float
        Forward speed target at the apex (m/s).
    objective : str
        'effort' (∫τ² dt, N² m² s) or 'positive_work' (∫max(τγ̇, 0) dt, J).
    guess : str or StrideGuess
        'xmp2' (x-MP-II's simulated steady stride), 'crude' (crude_guess) or a StrideGuess.
    settings : OcpSettings, optional
        Mesh and solver settings.
    resimulate_check : bool
        Replay the optimal torque in the simulator and reject a stride it does not
        reproduce within settings.max_resimulation_defect.
    functions : dict, optional
        The generated Functions (transcription.load_functions()), to reuse across solves.

    Returns
    -------
    StrideSolution
        The optimum, with resimulation_defect (SI) when checked.

    Raises
    ------
    OcpFailed
        IPOPT did not succeed (its status is attached).
    ResimulationFailed
        An OcpFailed: the replay misses the stride by more than the tolerance.
    WarmStartError
        guess='xmp2' and x-MP-II has no steady stride at the targets.
    ValueError
        A parameter is out of range (the message names it).
    """
    problem = StrideProblem(robot, terrain, h_des, xdot_des, objective, settings)
    nlp = DirectCollocation(problem, functions)
    if isinstance(guess, str):
        if guess == "xmp2":
            guess = xmp2_stride(robot, terrain, h_des, xdot_des).guess
        elif guess == "crude":
            guess = crude_guess(robot, h_des, xdot_des)
        else:
            raise ValueError(f"guess = {guess!r} must be 'xmp2', 'crude' or a StrideGuess")
    elif not isinstance(guess, StrideGuess):
        raise ValueError(f"guess = {guess!r} must be 'xmp2', 'crude' or a StrideGuess")
    solution = nlp.solve(guess)
    if resimulate_check:
        check_resimulation(solution, robot, terrain, problem.settings.max_resimulation_defect)
    return solution
