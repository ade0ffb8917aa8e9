"""The paper's controllers and the one registry that names them.

`CONTROLLERS` maps each controller name (the CLI's ``--controller`` choices, the names the
studies and reproductions use) to a `RegisteredController`: the class, a one-line
description, the constructor options a user may set, and how to build it for a robot and
its first set points. `make_controller(name, robot, set_points, **options)` builds one;
`DEFAULT_CONTROLLER` names the one every command and study runs unless told otherwise.

A new controller is one entry::

    "xmp2_robust": RegisteredController(XMP2RobustController, "x-MP-II with ..."),

(with its import above). This package never imports the simulator: the simulator imports
the controllers. An entry built in a higher layer (`tracking`, whose reference is an
optimal stride) names no factory here: the layer that can build it registers its builder
with `register_builder` on import (monopod.ocp.reference, imported by monopod.ocp and so
by `import monopod`). An entry with `told_terrain` is also handed the terrain the caller
runs it on (make_controller's `terrain`): it knows the terrain model; the others are not.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from monopod.controllers.base import Controller, Targets
from monopod.controllers.gait import RobotConstants
from monopod.controllers.mp import MPController
from monopod.controllers.pd import FixedPDController, steady_gait_defaults
from monopod.controllers.raibert import (
    RAIBERT_KX,
    RAIBERT_STANCE_TORQUE_DM,
    RAIBERT_STANCE_TORQUE_SM,
    RaibertController,
)
from monopod.controllers.symmetry import MirroredBackward
from monopod.controllers.tracking import TrackingController
from monopod.controllers.xmp2 import XMP2Controller
from monopod.controllers.xmp2_robust import XMP2RobustController
from monopod.params import DetailedModelParams, SimpleModelParams

Robot = DetailedModelParams | SimpleModelParams


@dataclass(frozen=True)
class RegisteredController:
    """One entry of the registry.

    Parameters
    ----------
    cls : type
        The `Controller` subclass.
    description : str
        One line for the CLI's help (cites the paper's equations).
    options : tuple of str
        Constructor keywords a user may set (``monopod simulate --gamma-td`` etc.);
        `make_controller` refuses any other keyword with a ValueError.
    fixed : mapping
        Constructor keywords this entry always passes (e.g. ``energy_model="full"``).
    factory : callable, optional
        ``factory(robot, set_points, **options) -> Controller`` for a controller that is not
        built as ``cls(robot, **fixed, **options)``.
    mirrored_backward : bool
        The controller is written for forward hopping: wrap it in
        `symmetry.MirroredBackward`, so that it hops backwards for ẋ_des < 0.
    told_terrain : bool
        The controller knows the terrain model: `make_controller`'s `terrain` (a Terrain or
        a TerrainSchedule) is passed to its builder as the keyword `terrain`.
    registered : bool
        Built by the builder a higher layer registers under its name (`register_builder`),
        not by `factory` or `cls`.
    """

    cls: type[Controller]
    description: str
    options: tuple[str, ...] = ()
    fixed: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))
    factory: Callable[..., Controller] | None = None
    mirrored_backward: bool = False
    told_terrain: bool = False
    registered: bool = False

    def build(self, robot: Robot, set_points: Targets | None = None,
              **options) -> Controller:
        """The controller for `robot`.

        Parameters
        ----------
        robot : DetailedModelParams or SimpleModelParams
            The nominal robot the controller is designed for.
        set_points : Targets, optional
            The first set points (h_des in m, xdot_des in m/s); used only by entries whose
            defaults depend on them (pd).
        **options
            Constructor options, a subset of `options` (`make_controller` checks that).

        Returns
        -------
        Controller
        """
        if self.registered:
            name = next(n for n, e in CONTROLLERS.items() if e is self)
            if name not in _BUILDERS:
                raise RuntimeError(f"controller {name}: no builder registered (import monopod, "
                                   "whose optimal-control layer registers it)")
            controller = _BUILDERS[name](robot, set_points, **options)
        elif self.factory is not None:
            controller = self.factory(robot, set_points, **options)
        else:
            controller = self.cls(robot, **self.fixed, **options)
        return MirroredBackward(controller) if self.mirrored_backward else controller


def _build_pd(robot: Robot, set_points: Targets | None, **options) -> FixedPDController:
    """The fixed PD controller, its torques bounded by the robot's τ_max; unset gamma_td,
    stance_torque default to steady_gait_defaults(robot, set_points)."""
    missing = [k for k in ("gamma_td", "stance_torque") if options.get(k) is None]
    if missing:
        if set_points is None:
            raise ValueError(f"pd controller: set_points are needed for the defaults of {missing}")
        defaults = steady_gait_defaults(robot, set_points)
        options = {**options, **{k: defaults[k] for k in missing}}
    return FixedPDController(gamma_td=options["gamma_td"], stance_torque=options["stance_torque"],
                             tau_max=RobotConstants.of(robot).tau_max)


CONTROLLERS: Mapping[str, RegisteredController] = MappingProxyType({
    "pd": RegisteredController(
        FixedPDController,
        "fixed flight PD (5) to a constant touchdown angle --gamma-td and a constant stance "
        "torque --stance-torque; no feedback from gait to gait, so its speed drifts",
        options=("gamma_td", "stance_torque"), factory=_build_pd),
    "raibert": RegisteredController(
        RaibertController,
        f"Raibert (6)-(9): foot placement for speed (k_x = {RAIBERT_KX} s) and a constant "
        f"stance torque (default {RAIBERT_STANCE_TORQUE_DM} Nm on the DM, "
        f"{RAIBERT_STANCE_TORQUE_SM} Nm on the SM; --stance-torque sets it); no apex-height "
        "feedback",
        options=("k_x", "stance_torque")),
    "mp": RegisteredController(
        MPController,
        "MultiPart (10)-(15): touchdown angle for the apex height and constant stance torque "
        "for the speed from the nominal rigid-ground model; below 0.1 m/s the low-speed guard "
        "(controllers/low_speed.py)", mirrored_backward=True),
    "xmp2": RegisteredController(
        XMP2Controller,
        "x-MP-II per Table 2: equivalent k', b' measured each stance, touchdown angle (42), "
        "energy-based stance torque (43)-(50) with the energies (45), (46), slip "
        "compensation, rebound rejection (51); below 0.1 m/s the low-speed guard "
        "(controllers/low_speed.py)",
        fixed=MappingProxyType({"energy_model": "approximate"}),
        options=("low_speed_guards",), mirrored_backward=True),
    "xmp2_full": RegisteredController(
        XMP2Controller, "x-MP-II with the full energies (43), (44) that count the leg mass; "
        "below 0.1 m/s the low-speed guard",
        fixed=MappingProxyType({"energy_model": "full"}), options=("low_speed_guards",),
        mirrored_backward=True),
    "xmp2_robust": RegisteredController(
        XMP2RobustController,
        "robust x-MP-II (the default): Table 2's energies (45), (46) aimed at the apex, the exact "
        "root of (41) with the stance torque's work, gait-to-gait correction, guards where "
        "(50)'s sweep vanishes or (41) has no root, targets shaped and flagged unreachable "
        "when τ_max saturates; DM and SM",
        options=("parts",),
        mirrored_backward=True),
    "tracking": RegisteredController(
        TrackingController,
        "stride tracking: told the terrain, it holds the effort-optimal stride of the set "
        "point (monopod.ocp.solve_stride, cached): its leg trajectory and stance torque "
        "profile as feed-forward, PD on the reference in flight, a discrete LQR from apex "
        "to apex on the touchdown angle and the stance torque's level; re-plans when the "
        "terrain or the set point changes; DM, ẋ_des >= 0",
        told_terrain=True, registered=True),
})
"""Every controller by name, in the order the CLI lists them."""

DEFAULT_CONTROLLER = "xmp2_robust"
"""The controller of every command and study that runs one unless told otherwise
(`monopod simulate`, `monopod stability`, a simulate study's points without `controller`)."""


_BUILDERS: dict[str, Callable[..., Controller]] = {}


def register_builder(name: str, builder: Callable[..., Controller]) -> None:
    """Register how the entry `name` (one with `registered`) is built:
    ``builder(robot, set_points, **options) -> Controller``, options including `terrain`
    for an entry `told_terrain`. Called by the higher layer that can build it, on import.

    Raises
    ------
    ValueError
        `name` is not an entry with `registered`.
    """
    if name not in CONTROLLERS or not CONTROLLERS[name].registered:
        raise ValueError(f"name = {name!r} must be a registered entry of CONTROLLERS "
                         f"({', '.join(n for n, e in CONTROLLERS.items() if e.registered)})")
    _BUILDERS[name] = builder


def make_controller(name: str, robot: Robot, set_points: Targets | None = None, *,
                    terrain=None, **options) -> Controller:
    """The registered controller `name` for `robot`.

    Parameters
    ----------
    name : str
        A key of CONTROLLERS.
    robot : DetailedModelParams or SimpleModelParams
        The nominal robot.
    set_points : Targets, optional
        The first set points (m, m/s); the pd controller's unset options default to the
        steady gait at them (`monopod.controllers.pd.steady_gait_defaults`).
    terrain : Terrain or TerrainSchedule, optional
        The ground the controller will run on: handed to entries that know the terrain
        model (`told_terrain`: tracking, which needs it), ignored by the others.
    **options
        Constructor options the entry accepts: raibert's k_x (s) and stance_torque (Nm),
        pd's gamma_td (rad) and stance_torque (Nm).

    Returns
    -------
    Controller
    """
    if name not in CONTROLLERS:
        raise ValueError(f"controller = {name!r} must be one of {', '.join(CONTROLLERS)}")
    entry = CONTROLLERS[name]
    unknown = sorted(set(options) - set(entry.options))
    if unknown:
        raise ValueError(f"controller options {unknown} are not accepted by {name}; "
                         + (f"it takes {', '.join(entry.options)}" if entry.options
                            else "it takes none"))
    if entry.told_terrain:
        options = {**options, "terrain": terrain}
    return entry.build(robot, set_points, **options)
