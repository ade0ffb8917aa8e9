"""Optimal periodic stride of the Detailed Model, multi-stride transitions and the
feasibility envelope: CasADi Opti + IPOPT.

The problem's description (monopod.ocp.problem: phases, bounds, objectives, settings) is
apart from its transcription (monopod.ocp.transcription: direct collocation, one parametric
NLP per structure) and its solution (monopod.ocp.solver: guess onto the mesh, IPOPT,
extraction); the named state layout of each phase is in monopod.ocp.layout; initial guesses
(the spring-mass stride of the set point, simulated strides, saved strides) in
monopod.ocp.guesses; the open-loop replay in the simulator in monopod.ocp.resimulation;
figures in monopod.ocp.plots; robot parameters as design variables (co-design) in
monopod.ocp.design; `solve_stride` (monopod.ocp.stride) ties them together;
monopod.ocp.transition joins strides into transitions; monopod.ocp.envelope searches the
mean speeds with a stride, monopod.ocp.feasibility answers for a set point
(Envelope.load(...).verdict(...) on the envelope's grid: 'stride', 'none_found' or
'infeasible'; stride_exists anywhere)::

    from monopod.ocp import solve_stride
    from monopod.params import SOFT, TABLE4_ROBOT

    stride = solve_stride(TABLE4_ROBOT, SOFT, h_des=0.33, xdot_des=0.8, objective="effort",
                          guess="crude", allow_slip=True)
    print(stride.cost, stride.peak_torque, stride.slip_interval, stride.resimulation_defect)
"""
from monopod.ocp.envelope import (
                                 EnvelopePoint,
                                 HeldGait,
                                 cost_of_transport,
                                 crude_checks,
                                 envelope,
                                 speed_range,
)
from monopod.ocp.feasibility import Envelope, StrideExistence, stride_exists
from monopod.ocp.guesses import (
                                 SimulatedStride,
                                 guess_from_solution,
                                 held_gait_guess,
                                 load_guess,
                                 slip_guess,
                                 stride_from_simulation,
                                 xmp2_stride,
)
from monopod.ocp.layout import FLIGHT, LAYOUTS, SLIDING, STANCE, StateLayout
from monopod.ocp.plots import draw_optimal, draw_simulated, plot_comparison, stride_figure
from monopod.ocp.problem import (
                                 OBJECTIVES,
                                 PHASES,
                                 SLIP_PHASES,
                                 SUCCESS_STATUSES,
                                 OcpSettings,
                                 StrideProblem,
)
from monopod.ocp.reference import NoReference, planned_stride
from monopod.ocp.reference import plan as plan_tracking
from monopod.ocp.resimulation import check_resimulation, resimulate
from monopod.ocp.solution import (
                                 OcpFailed,
                                 ResimulationFailed,
                                 StrideGuess,
                                 StrideSolution,
                                 WarmStartError,
)
from monopod.ocp.solver import DirectCollocation
from monopod.ocp.stride import GUESSES, continuation_terrains, solve_by_continuation, solve_stride
from monopod.ocp.transcription import load_functions
from monopod.ocp.transition import (
                                 TransitionSolution,
                                 check_transition,
                                 solve_hop_in_place,
                                 solve_start,
                                 solve_transition,
)

__all__ = [
    "solve_stride", "StrideProblem", "OcpSettings", "DirectCollocation", "StrideSolution",
    "StrideGuess", "SimulatedStride", "OcpFailed", "ResimulationFailed", "WarmStartError",
    "slip_guess", "xmp2_stride", "held_gait_guess", "guess_from_solution", "load_guess", "GUESSES",
    "solve_by_continuation", "continuation_terrains", "stride_from_simulation", "resimulate",
    "check_resimulation", "plot_comparison", "stride_figure", "draw_optimal", "draw_simulated",
    "load_functions", "StateLayout", "FLIGHT", "STANCE", "SLIDING", "LAYOUTS", "PHASES",
    "SLIP_PHASES", "OBJECTIVES", "SUCCESS_STATUSES", "solve_transition", "solve_hop_in_place",
    "solve_start", "TransitionSolution", "check_transition", "EnvelopePoint", "speed_range",
    "envelope", "cost_of_transport", "Envelope", "StrideExistence", "stride_exists", "crude_checks",
    "HeldGait", "NoReference", "plan_tracking", "planned_stride",
]
