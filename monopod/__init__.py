"""monopod: monopod hopping on compliant terrains (Vasilopoulos, Paraskevas, Papadopoulos,
Robotics and Autonomous Systems 102, 2018), as a simulation and optimal-control toolkit.

Everything a user needs comes from this one import::

    from monopod import (simulate, flight_state, Targets, XMP2Controller,
                         TABLE4_ROBOT, SOFT)

    result = simulate(TABLE4_ROBOT, SOFT, XMP2Controller(TABLE4_ROBOT),
                      flight_state(TABLE4_ROBOT, 0.32, 1.0), duration=3.0,
                      targets=Targets(h_des=0.33, xdot_des=0.8))

The runtime never imports SymPy: the models come from the generated CasADi functions
(``make derive`` rewrites them from ``derive/``). All units are SI.
"""
from monopod.comparison import Comparison, compare
from monopod.controllers import CONTROLLERS, make_controller
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.mp import MPController
from monopod.controllers.pd import FixedPDController, OpenLoopController
from monopod.controllers.profiles import PiecewisePolynomial
from monopod.controllers.raibert import RaibertController
from monopod.controllers.symmetry import MirroredBackward
from monopod.controllers.xmp2 import XMP2Controller
from monopod.controllers.xmp2_robust import XMP2RobustController
from monopod.ocp import Envelope, StrideSolution, solve_stride, stride_exists, xmp2_stride
from monopod.params import (
    FIG2_ROBOT,
    MODERATE,
    RIGID,
    SOFT,
    STIFF,
    TABLE3_TERRAINS,
    TABLE4_ROBOT,
    DetailedModelParams,
    SimpleModelParams,
    Terrain,
    permanent_deformation,
)
from monopod.results import Event, GaitSummary, SimResult, SimulationError, SimulationInterrupted
from monopod.sim import (
    DMState,
    DropResult,
    SensorNoise,
    SimOptions,
    SMState,
    UpperBody,
    flight_state,
    simulate,
    simulate_drop,
)
from monopod.sweep import sweep
from monopod.terrain import TerrainSchedule
from monopod.version import __version__

_LAZY = {"animate_run": "monopod.animate", "animate_stride": "monopod.animate"}
"""Names loaded on first use: monopod.animate imports matplotlib, pillow and imageio-ffmpeg,
which would more than double the time of `import monopod` (and of every CLI command)."""


def __getattr__(name: str):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'monopod' has no attribute {name!r}")


__all__ = [
    # simulation
    "simulate", "simulate_drop", "flight_state", "SimOptions", "SimResult", "SimulationError",
    "SimulationInterrupted", "DMState", "SMState", "UpperBody", "DropResult", "Event",
    "GaitSummary", "SensorNoise",
    # controllers
    "Controller", "Targets", "TorqueProgram", "PiecewisePolynomial", "StanceMeasurement",
    "XMP2Controller",
    "XMP2RobustController", "MPController", "RaibertController", "FixedPDController",
    "OpenLoopController", "MirroredBackward", "CONTROLLERS", "make_controller",
    # robot and terrain
    "DetailedModelParams", "SimpleModelParams", "Terrain", "TerrainSchedule", "TABLE4_ROBOT",
    "FIG2_ROBOT", "SOFT", "MODERATE", "STIFF", "RIGID", "TABLE3_TERRAINS",
    "permanent_deformation",
    # optimal control
    "solve_stride", "StrideSolution", "xmp2_stride", "Envelope", "stride_exists",
    # animations (GIF, MP4, HTML)
    "animate_run", "animate_stride",
    # studies: the optimum beside the controllers, at scale
    "compare", "Comparison", "sweep",
    "__version__",
]
