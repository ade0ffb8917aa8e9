"""Hybrid simulation of the monopod on the generated CasADi functions and SUNDIALS.

One loop (`hybrid.run`) drives every model through the mode protocol
(`hybrid.HybridModel`): the Detailed Model on compliant ground (`dm`, its DAEs in
`dm_dae`), the Simple Model on rigid ground (`sm`) and the vertical drops (`drop`). Event
location and the integrators are in `events`, the gait books in `books`, the inputs in
`options`. docs/ARCHITECTURE.md draws the layout and the contracts.

At every foot-off the controller's `on_foot_off` gets a `StanceMeasurement`
(monopod.controllers.base), filled exactly as documented there, then given the errors of
`SimOptions.sensor_noise` when set (`sensors`: what the controller is told, not the physics).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

from monopod.controllers.base import Controller, Targets
from monopod.params import DetailedModelParams, SimpleModelParams, Terrain, is_real_number
from monopod.results import SimResult, SimulationError
from monopod.sim import hybrid
from monopod.sim.dm import DetailedModel
from monopod.sim.drop import Drop, DropResult, UpperBody
from monopod.sim.events import clear_structure_cache
from monopod.sim.options import DMState, SimOptions, SMState, flight_state
from monopod.sim.sensors import SensorNoise
from monopod.sim.sm import SimpleModel
from monopod.terrain import TerrainSchedule

__all__ = ["simulate", "simulate_drop", "flight_state", "SimOptions", "DMState", "SMState",
           "UpperBody", "DropResult", "SimResult", "SimulationError", "clear_structure_cache",
           "SensorNoise"]


def simulate(robot: DetailedModelParams | SimpleModelParams,
             terrain: Terrain | TerrainSchedule | Sequence[tuple[float, Terrain]],
             controller: Controller, initial: DMState | SMState, duration: float,
             targets: Targets | Sequence[tuple[float, Targets]] | Callable[[float], Targets],
             *, options: SimOptions | None = None) -> SimResult:
    """Simulate `duration` seconds of closed-loop hopping.

    Parameters
    ----------
    robot : DetailedModelParams or SimpleModelParams
        The Detailed Model (Eq. (26), compliant ground) or the Simple Model (Eqs. (1)-(4),
        rigid ground).
    terrain : Terrain, TerrainSchedule or sequence of (float, Terrain)
        The ground, or a schedule of grounds by start time (s).
    controller : Controller
        Called at every foot-off with sensor data only.
    initial : DMState or SMState
        The initial state, e.g. from `flight_state(robot, h0, xdot0)`.
    duration : float
        Simulated time (s).
    targets : Targets, sequence of (float, Targets) or callable
        Set points: constant, by start time (s), or t -> Targets (evaluated at every foot-off
        and at t = 0).
    options : SimOptions, optional
        Numerical settings (defaults: SimOptions()).

    Returns
    -------
    SimResult
        Time series, the events table and per-gait summaries with their energy books.

    Raises
    ------
    SimulationError
        The integrator failed, a contact chattered or the state left the model; carries
        the time, mode, state and the partial result.
    ValueError
        Bad input, naming the parameter.
    """
    opt = options or SimOptions()
    if not (is_real_number(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r} must be a number in (0, inf) s")
    if not isinstance(controller, Controller):
        raise ValueError(f"controller = {controller!r} must be a controllers.base.Controller")
    if isinstance(robot, SimpleModelParams):
        if not isinstance(initial, SMState):
            raise ValueError(f"initial = {initial!r} must be an SMState for the Simple Model")
        return hybrid.run(SimpleModel(robot, terrain, controller, initial, float(duration),
                                      targets, opt))
    if not isinstance(robot, DetailedModelParams):
        raise ValueError(f"robot = {robot!r} must be DetailedModelParams or SimpleModelParams")
    if not isinstance(initial, DMState):
        raise ValueError(f"initial = {initial!r} must be a DMState for the Detailed Model")
    if not 0.0 < initial.q[0]:     # DMState holds 8 finite numbers
        raise ValueError(f"initial l = {initial.q[0]} m must be in (0, inf)")
    return hybrid.run(DetailedModel(robot, terrain, controller, initial, float(duration),
                                    targets, opt))


def simulate_drop(mass: float, height: float, terrain: Terrain, duration: float, *,
                  options: SimOptions | None = None, velocity: float = 0.0,
                  max_liftoffs: int | None = 1, g: float = 9.81,
                  upper: UpperBody | None = None) -> DropResult:
    """Drop a point mass, or the two-body system of Fig. 5, vertically onto compliant ground.

    Parameters
    ----------
    mass : float
        The lower (contact) mass (kg).
    height : float
        Initial height of the contact point above the undeformed ground (m), the spring at rest.
    terrain : Terrain
        Hunt–Crossley or viscoplastic ground.
    duration : float
        Longest simulated time (s).
    options : SimOptions, optional
        Numerical settings (default: SimOptions(dt_contact=2e-5)).
    velocity : float
        Initial vertical velocity (m/s).
    max_liftoffs : int or None
        Stop after this many foot-offs with the CoM moving up (None: run for `duration`).
    g : float
        Gravitational acceleration (m/s²).
    upper : UpperBody, optional
        The upper body on its spring (Fig. 5); None for a single mass (Fig. 4).

    Returns
    -------
    DropResult
        Time series, the events (Table 1: touchdown, max_compression with λ_r by (20) and
        y_e by (22), recompression, foot_off as liftoff or rebound, apex of the CoM) and
        the crater's memory.
    """
    opt = options or SimOptions(dt_contact=2e-5)
    for name, v in (("mass", mass), ("duration", duration), ("g", g)):
        if not (is_real_number(v) and v > 0):
            raise ValueError(f"{name} = {v!r} must be a number in (0, inf)")
    if not is_real_number(velocity):
        raise ValueError(f"velocity = {velocity!r} must be a finite number (m/s)")
    if not (is_real_number(height) and height >= 0.0):
        raise ValueError(f"height = {height!r} must be in [0, inf) m (above the ground)")
    if terrain.model == "rigid":
        raise ValueError("terrain.model = 'rigid' cannot be used for a compliant drop")
    return hybrid.run(Drop(mass, height, terrain, duration, opt, velocity, max_liftoffs, g,
                           upper))
