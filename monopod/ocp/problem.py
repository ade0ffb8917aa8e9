"""The periodic-stride optimal control problem, described apart from its transcription.

One stride runs apex → apex through four phases with free durations:

    flight_down → compression → restitution → flight_up
         touchdown      max. compression      liftoff        apex (periodic)

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m) as in Eqs. (24)–(26); body (hip) position
x = x_ft − l sin γ, y = y_ft + l cos γ; ground penetration y_g = −y_ft (m, positive down).
Torque τ (Nm) on γ, ground forces F_t (N, horizontal) and F_g (N, vertical, positive up).

The problem (what monopod.ocp.transcription turns into an NLP):

- Dynamics: the implicit Detailed Model H q̈ + V − T = 0 (Eqs. (26), (A.1)–(A.3)).
- Stance: the foot sticks (ẋ_ft = 0 from touchdown to liftoff, one foothold x_ft); F_t is
  bounded by the static friction cone |F_t| ≤ μ_s F_g (Eq. (23), stick branch), and the
  foot touches down with ẋ_ft = 0 (the flight torque swings the leg back to match ground
  speed). With allow_slip a slip phase comes first: Coulomb friction μ_c against one
  sliding direction until the foot stops, then stick.
- Ground force (Eq. (18)): compression with λ_c and y_e^{i−1}, restitution with λ_r and
  y_e^i. A stride that moves forward lands on a fresh terrain point, so i = 1: λ_c = 1,
  y_e^0 = 0 (Eq. (19)), λ_r = λ_r^1 (Eq. (20)). No rebound. On ground with permanent
  deformation (λ_r > λ_c) the branch is enforced (ẏ_g ≥ 0 on the compression branch, ≤ 0
  on the restitution branch) and each recompression is a phase pair of its own
  (stride_phases: unloading_k on instance k's restitution branch, recompression_k on
  instance k+1's compression branch, λ_c^{k+1} = λ_r^k on y_e^k). With λ_r = λ_c (the
  Table-3 grounds, a = 0 in (20)) both branches of (18) are the same Hunt–Crossley law,
  so those sign constraints are dropped and recompressions are admitted: the leg-mass/
  ground oscillation makes them unavoidable on stiff ground (x-MP-II's stride has one
  there).
- Crater memory: on deforming ground a stride that advances less than CONTACT_RADIUS_M
  hops in place and lands in its own crater (the simulator's rule,
  SimOptions.contact_radius); StrideProblem's in_place models it (|x_ft advance| ≤
  CONTACT_RADIUS_M). Its periodic form is the limit of the impact sequence (i → ∞,
  IN_PLACE_INSTANCE): λ_c = λ_r = λ_r^∞, so both branches of (18) are one law around the
  crater surface y_e, and y_e is the crater that this stride's peak depth y_c digs when
  repeated from fresh ground: (21) at every instance gives
  λ_r^i (y_c − y_e^i)^n = λ_r^{i−1} (y_c − y_e^{i−1})^n = … = y_c^n, so
  λ_r^∞ (y_c − y_e)^n = y_c^n, i.e. (22) from fresh ground with λ_r^∞.
- Phase boundaries: touchdown y_ft = 0, ẏ_ft ≤ 0, ẋ_ft = 0 (without slip); maximum
  compression ẏ_g = 0 (Eq. (21)) where y_e^i = residual_depth(y_c,max, y_e^{i−1}, λ_c^i,
  λ_r^i, n) (Eq. (22)); the end of an unloading ẏ_g = 0; liftoff y_g = y_e of the last
  instance (F_g = 0).
- Apex (start of the stride): body ẏ = 0, body y = h_des, body ẋ = ẋ_des (Section 4:
  apex height and forward speed targets); x_ft(0) = 0. Periodicity: the end state equals
  the start state except x_ft, which shifts by the stride length.
- Torque: piecewise constant in time, |τ| ≤ τ_max.
- Design (optional, StrideProblem.design): robot parameters of Table 4 as bounded decision
  variables beside the stride (monopod.ocp.design); τ_max stays a constant bound.

Objectives:
- `effort`: ∫ τ² dt (N² m² s).
- `positive_work`: ∫ max(τ γ̇, 0) dt (J), plus a small regulariser w ∫τ² dt
  (w = OcpSettings.work_regularization) against the singular arcs of a cost linear in τ;
  the reported cost is the unregularised integral.
- `effort_per_m`: ∫ τ² dt over the stride's advance d (N² m s per m of travel: N² m s).
- `cost_of_transport`: ∫ max(τ γ̇, 0) dt / ((M + m_l) g d), the positive hip work per metre
  over the weight (-), regularised as positive_work.
The per-metre objectives need a forward stride (xdot_des > 0). They matter when the robot is
a design variable too (monopod.ocp.design): a design that changes the period changes the
effort per stride and per metre differently.
"""
from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass, field

from monopod.ocp.design import normalise_design
from monopod.params import DetailedModelParams, Terrain, is_real_number

PHASES = ("flight_down", "compression", "restitution", "flight_up")
"""The stride's phases, in order, apex to apex (the foot sticks through the stance)."""
SLIP_PHASES = ("flight_down", "slip", "compression", "restitution", "flight_up")
"""The phases when slip is allowed: the foot slides after touchdown until it sticks."""
FLIGHT_PHASES = ("flight_down", "flight_up")
IN_PLACE_INSTANCE = 50
"""The impact instance that stands for the limit i → ∞ of a hop in place: λ_r^i of (20)
(Fig. 12's β = 1) is then within e^{-50} of its limit."""
MAX_RECOMPRESSIONS = 6
"""Most recompressions a stance may model (each adds an unloading and a recompression). On
stiff deforming ground (k_g 5e5, max λ 2-3) the leg mass rings 4 to 5 times per stance; a
stance modelled with fewer recompressions than its replay shows has no solution."""


def stride_phases(allow_slip: bool = False, recompressions: int = 0) -> tuple[str, ...]:
    """The phase sequence of a stride.

    Parameters
    ----------
    allow_slip : bool
        A slip phase after touchdown.
    recompressions : int
        Recompressions in the stance (0 to MAX_RECOMPRESSIONS): after each maximum
        compression but the last, an unloading_k (restitution branch of impact instance k)
        and a recompression_k (compression branch of instance k + 1), Eqs. (19)-(22).

    Returns
    -------
    tuple of str
    """
    if not 0 <= int(recompressions) <= MAX_RECOMPRESSIONS:
        raise ValueError(f"recompressions = {recompressions!r} must be in [0, "
                         f"{MAX_RECOMPRESSIONS}]")
    middle = tuple(name for k in range(1, int(recompressions) + 1)
                   for name in (f"unloading_{k}", f"recompression_{k}"))
    return (("flight_down",) + (("slip",) if allow_slip else ()) + ("compression",) + middle
            + ("restitution", "flight_up"))


def is_stance(phase: str) -> bool:
    """True for every phase with the foot on the ground."""
    return phase not in FLIGHT_PHASES


def on_compression_branch(phase: str) -> bool:
    """True for stance phases on the compression branch of (18) (λ_c^i, y_e^{i−1}): slip,
    compression, recompression_k; False on the restitution branch (λ_r^i, y_e^i)."""
    return phase in ("slip", "compression") or phase.startswith("recompression")


def impact_instance(phases: tuple[str, ...], phase: str) -> int:
    """The impact instance i (1, 2, ...) of a stance phase within `phases` (Eq. (19))."""
    before = phases[:phases.index(phase) + 1]
    return 1 + sum(name.startswith("recompression") for name in before)


def duration_bounds(phase: str) -> tuple[float, float]:
    """Lower and upper bound of a phase's free duration (s)."""
    return PHASE_DURATION_BOUNDS[phase.split("_")[0] if phase[-1].isdigit() else phase]
OBJECTIVES = ("effort", "positive_work", "effort_per_m", "cost_of_transport")
"""The objectives (the module docstring): ∫τ²dt (N² m² s), ∫max(τγ̇, 0)dt (J), ∫τ²dt per metre
of travel (N² m s), positive work per metre over the weight (-)."""
OBJECTIVE_UNITS = {"effort": "N^2 m^2 s", "positive_work": "J", "effort_per_m": "N^2 m s",
                   "cost_of_transport": "-"}
"""Each objective's unit."""
WORK_OBJECTIVES = ("positive_work", "cost_of_transport")
"""The objectives of positive work (an epigraph slack in the transcription)."""
PER_METRE_OBJECTIVES = ("effort_per_m", "cost_of_transport")
"""The objectives divided by the stride's advance (they need xdot_des > 0)."""
SUCCESS_STATUSES = ("Solve_Succeeded",)
"""IPOPT return statuses that count as a solution."""

PHASE_DURATION_BOUNDS = {"flight_down": (0.01, 0.6), "slip": (1e-4, 0.05),
                         "compression": (0.001, 0.2), "unloading": (1e-4, 0.1),
                         "recompression": (1e-3, 0.2), "restitution": (0.003, 0.2),
                         "flight_up": (0.01, 0.6)}
"""Lower and upper bound of each phase's free duration (s)."""


@dataclass(frozen=True, kw_only=True)
class OcpSettings:
    """Mesh and solver settings.

    Parameters
    ----------
    elements : tuple of 4 int
        Collocation elements per phase (flight_down, compression, restitution, flight_up).
    slip_elements : int
        Collocation elements of the slip phase (when slip is allowed) and of each
        unloading phase (when recompressions are modelled); a recompression has the
        compression's.
    degree : int
        Legendre collocation degree (1 to 9).
    max_iter, tol, max_wall_time_s : int, float, float
        IPOPT's iteration limit, tolerance and wall-time limit (s).
    work_regularization : float
        Weight w of ∫τ² dt in the positive-work objective (J per N² m² s).
    min_penetration : float
        Strict lower bound of y_g − y_e at stance collocation points (m).
    print_level : int
        IPOPT's print level (0: silent).
    max_resimulation_defect : float
        Largest end-of-stride defect max |Δ(q, q̇)| (SI: m, rad, m/s, rad/s) of the
        open-loop re-simulation for which a solution is returned (beyond it:
        ResimulationFailed). 1e-2 is about twice the defect of the coarsest mesh of the
        refinement study, (10, 6, 6, 10) elements: 4.7e-3 on soft ground (the default mesh:
        1.6e-4 to 4.5e-4 on the Table-3 grounds, (40, 24, 24, 40): 1.2e-5;
        reproduction/REPORT.md), so a transcription error of that size passes and a model
        mismatch between OCP and simulator (a 10 % stiffer leg spring leaves far more,
        tests/ocp/test_stride.py) does not.
    """

    elements: tuple[int, int, int, int] = (20, 12, 12, 20)
    slip_elements: int = 6
    degree: int = 3
    max_iter: int = 1000
    tol: float = 1e-8
    max_wall_time_s: float = 120.0
    work_regularization: float = 1e-3
    min_penetration: float = 1e-7
    print_level: int = 0
    max_resimulation_defect: float = 1e-2

    def __post_init__(self) -> None:
        if len(self.elements) != 4 or any(int(n) < 1 for n in self.elements):
            raise ValueError(f"elements = {self.elements!r} must be 4 integers >= 1")
        if int(self.slip_elements) < 1:
            raise ValueError(f"slip_elements = {self.slip_elements!r} must be >= 1")
        if not 1 <= self.degree <= 9:
            raise ValueError(f"degree = {self.degree!r} is outside its valid range [1, 9]")
        if self.max_iter < 1:
            raise ValueError(f"max_iter = {self.max_iter!r} must be >= 1")
        if not (self.tol > 0 and self.max_wall_time_s > 0):
            raise ValueError("tol and max_wall_time_s must be > 0")
        if not self.work_regularization >= 0:
            raise ValueError(f"work_regularization = {self.work_regularization!r} must be >= 0")
        if not (math.isfinite(self.max_resimulation_defect)
                and self.max_resimulation_defect > 0):
            raise ValueError(f"max_resimulation_defect = {self.max_resimulation_defect!r} "
                             "must be in (0, inf) (SI)")


def validate(robot: DetailedModelParams, terrain: Terrain, h_des: float, xdot_des: float,
             objective: str) -> None:
    """Raise ValueError naming the first parameter of the problem that is out of range.

    Parameters
    ----------
    robot : DetailedModelParams
        The Detailed Model's parameters (Table 4).
    terrain : Terrain
        A compliant terrain (model 'hunt_crossley' or 'viscoplastic').
    h_des : float
        Apex height target (m), in (L, L + 0.5].
    xdot_des : float
        Forward speed target at the apex (m/s), in [0, 3].
    objective : str
        One of OBJECTIVES.
    """
    if not isinstance(robot, DetailedModelParams):
        raise ValueError(f"robot = {robot!r} must be a DetailedModelParams (the DM)")
    if not isinstance(terrain, Terrain) or terrain.model not in ("hunt_crossley", "viscoplastic"):
        raise ValueError(f"terrain = {terrain!r} must be a compliant Terrain "
                         "(model 'hunt_crossley' or 'viscoplastic')")
    if not (isinstance(h_des, (int, float)) and math.isfinite(h_des)
            and robot.L < h_des <= robot.L + 0.5):
        raise ValueError(f"h_des = {h_des!r} m is outside its valid range "
                         f"({robot.L}, {robot.L + 0.5}] (apex above the leg length L)")
    if not (isinstance(xdot_des, (int, float)) and math.isfinite(xdot_des)
            and 0.0 <= xdot_des <= 3.0):
        raise ValueError(f"xdot_des = {xdot_des!r} m/s is outside its valid range [0, 3]")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective = {objective!r} must be one of {OBJECTIVES}")
    if objective in PER_METRE_OBJECTIVES and not xdot_des > 0:
        raise ValueError(f"objective = {objective!r} is per metre of travel: xdot_des = "
                         f"{xdot_des!r} m/s must be > 0")


@dataclass(frozen=True)
class StrideProblem:
    """One periodic-stride OCP: robot, terrain, targets, objective and mesh settings.

    Frozen: a variant is `dataclasses.replace(problem, terrain=..., xdot_des=...)`, which
    validates it again.

    Parameters
    ----------
    robot : DetailedModelParams
        The Detailed Model's parameters (Table 4).
    terrain : Terrain
        A compliant terrain (Hunt–Crossley or viscoplastic, Eqs. (16)–(22)).
    h_des : float
        Apex height target (m).
    xdot_des : float
        Forward speed target (m/s), as `speed` says.
    objective : str
        One of OBJECTIVES (the module docstring): 'effort' (∫τ² dt, N² m² s),
        'positive_work' (∫max(τγ̇, 0) dt, J), 'effort_per_m' (N² m s), 'cost_of_transport'
        (-).
    speed : str
        'mean' (the default): xdot_des is the stride's mean forward speed, its apex-to-apex
        distance over its period, the speed the closed-loop acceptance judges (the apex
        speed is then free); 'apex': the body's forward speed at the apex (the paper's
        ẋ_des, what the controllers aim at). SPEEDS.
    settings : OcpSettings, optional
        Mesh and solver settings (default OcpSettings()).
    allow_slip : bool
        Let the foot slide after touchdown (Coulomb μ_c, one sliding direction, a free
        duration) until it sticks for the rest of the stance (|F_t| ≤ μ_s F_g); phases
        SLIP_PHASES instead of PHASES.
    recompressions : int
        Recompressions modelled in the stance (stride_phases); 0 in place.
    in_place : bool
        On deforming ground: a hop in place in its own crater at the limit of the impact
        sequence (the module docstring), the foothold's advance within CONTACT_RADIUS_M.
        False on ground without permanent deformation.
    design : dict or tuple, optional
        Robot parameters optimised with the stride (monopod.ocp.design): name → (lo, hi)
        in SI units; stored as design.normalise_design's (name, lo, hi) triples. Default
        none: the robot is fixed.
    design_regularization : float
        Weight of the pull of the design towards `robot` (design.RobotDesign.regularisation;
        the objective's units per squared fraction of the bound range); 0, the default, is
        none.
    design_start : dict, optional
        Where the design variables start, name → SI value (default: `robot`'s values,
        clipped into the bounds); not part of the NLP's structure.

    Attributes
    ----------
    phases : tuple of str
        The stride's phase sequence (stride_phases).

    Raises
    ------
    ValueError
        A parameter is out of range (the message names it).
    """

    robot: DetailedModelParams
    terrain: Terrain
    h_des: float
    xdot_des: float
    _: KW_ONLY
    objective: str = "effort"
    speed: str = "mean"
    settings: OcpSettings | None = None
    allow_slip: bool = False
    recompressions: int = 0
    in_place: bool = False
    design: tuple[tuple[str, float, float], ...] = ()
    design_regularization: float = 0.0
    design_start: dict = field(default_factory=dict, compare=False)
    phases: tuple[str, ...] = field(init=False)

    lambda_c = 1.0
    """λ_c of the stance's compression (Eq. (19), first impact on a fresh point)."""
    y_e_previous = 0.0
    """Residual depth y_e^0 before the stance (m): fresh ground."""

    def __post_init__(self) -> None:
        validate(self.robot, self.terrain, self.h_des, self.xdot_des, self.objective)
        if self.speed not in SPEEDS:
            raise ValueError(f"speed = {self.speed!r} must be one of {SPEEDS}")
        design = (normalise_design(dict((n, (lo, hi)) for n, lo, hi in self.design))
                  if isinstance(self.design, tuple) else normalise_design(self.design))
        lengths = [hi for name, _, hi in design if name == "L"]
        if lengths and not self.h_des > lengths[0]:
            raise ValueError(f"h_des = {self.h_des!r} m must exceed the design's largest leg "
                             f"length L = {lengths[0]:g} m")
        if not (is_real_number(self.design_regularization)
                and self.design_regularization >= 0):
            raise ValueError(f"design_regularization = {self.design_regularization!r} must "
                             "be >= 0")
        in_place = bool(self.in_place) and float(self.terrain.lambda_r(1)) > self.lambda_c
        if in_place and self.objective in PER_METRE_OBJECTIVES:
            raise ValueError(f"objective = {self.objective!r} is per metre of travel: a hop "
                             "in place (in_place) has none")
        # one force law in the crater: recompressions need no phases
        recompressions = 0 if in_place else self.recompressions
        normalised = {"h_des": float(self.h_des), "xdot_des": float(self.xdot_des),
                      "settings": self.settings or OcpSettings(),
                      "allow_slip": bool(self.allow_slip), "in_place": in_place,
                      "phases": stride_phases(bool(self.allow_slip), recompressions),
                      "recompressions": int(recompressions), "design": design,
                      "design_regularization": float(self.design_regularization)}
        for name, value in normalised.items():
            object.__setattr__(self, name, value)

    @property
    def impacts(self) -> int:
        """Impact instances in the stance (1 + recompressions)."""
        return 1 + self.recompressions

    @property
    def lambda_r(self) -> float:
        """λ_r^1 of the restitution (Eq. (20), first impact)."""
        return float(self.terrain.lambda_r(1))

    @property
    def lambdas_r(self) -> list[float]:
        """λ_r^i of every impact instance of the stance (Eq. (20)); in place, λ_r^∞
        (IN_PLACE_INSTANCE)."""
        if self.in_place:
            return [float(self.terrain.lambda_r(IN_PLACE_INSTANCE))]
        return [float(self.terrain.lambda_r(i)) for i in range(1, self.impacts + 1)]

    @property
    def plastic(self) -> bool:
        """True when the ground deforms permanently (λ_r > λ_c): the branch of (18) then
        matters and a single impact instance per stance is enforced. With λ_r = λ_c both
        branches are one force law (Hunt–Crossley, y_e = 0): the sign of ẏ_g needs no
        constraint and recompressions inside the stance are admitted. So too in place
        (in_place: λ_c = λ_r = λ_r^∞ around the crater's surface)."""
        return self.lambda_r > self.lambda_c and not self.in_place

    @property
    def weight(self) -> float:
        """The robot's weight (M + m_l) g (N), the scale of the force residuals."""
        r = self.robot
        return (r.M + r.m_l) * r.g


SPEEDS = ("apex", "mean")
"""What xdot_des holds a stride to: the body's forward speed at the apex (the paper's ẋ_des),
or the stride's mean forward speed (apex-to-apex distance over the period)."""
