"""Co-design: robot parameters of Table 4 as bounded decision variables of the stride OCP.

The generated functions (dm_residual, dm_points) take the Detailed Model's parameter vector
(M, m_l, I_l, L, k, b_l, b_h, g) as an input, so any of its entries except g can be a
decision variable of the transcription instead of a constant: the stride and the robot are
optimised together. τ_max is not among them: it bounds the torque and stays the user's.

Coupling: when the leg mass m_l or the leg length L is a design variable and the leg
inertia I_l is not, I_l follows them as a rod of the same shape does, I_l = I_l⁰ (m_l / m_l⁰)
(L / L⁰)² (a uniform rod has I_l = m_l L² / 12; Table 4's leg is the nominal I_l⁰, m_l⁰,
L⁰). No other parameter implies another.

Design regularisation (off by default): w Σ ((p − p⁰) / (p_hi − p_lo))² added to the
objective, in the objective's units per squared fraction of the bound range.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import numpy as np

from monopod.params import DetailedModelParams, is_real_number

PARAMETER_ORDER = ("M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g")
"""The generated functions' parameter vector (DetailedModelParams.vector())."""
DESIGN_PARAMETERS = {"M": "body mass (kg)", "m_l": "leg mass (kg)",
                     "I_l": "leg inertia about its centre of mass (kg m²)",
                     "L": "leg free length (m)", "k": "leg spring (N/m)",
                     "b_l": "leg damping (Ns/m)", "b_h": "hip damping (Nms/rad)"}
"""The Table-4 parameters that may be design variables, with their units (τ_max bounds the
torque and is not one; g is not the robot's)."""
NONNEGATIVE = ("b_l", "b_h")
"""Design parameters whose lower bound may be 0 (the others must stay > 0)."""


def normalise_design(design: Mapping | None) -> tuple[tuple[str, float, float], ...]:
    """The design as (name, lo, hi) triples in PARAMETER_ORDER; () for none.

    Parameters
    ----------
    design : mapping of str to (float, float), optional
        Parameter name (DESIGN_PARAMETERS) → (lower, upper) bound in its SI unit, lower <
        upper.

    Returns
    -------
    tuple of (str, float, float)

    Raises
    ------
    ValueError
        An unknown name, a bound that is not a pair of finite numbers, lower ≥ upper, or a
        bound outside the parameter's physical range (the message names the parameter).
    """
    if design is None:
        return ()
    if not isinstance(design, Mapping):
        raise ValueError(f"design = {design!r} must be a dict of parameter name → (lo, hi)")
    unknown = sorted(set(design) - set(DESIGN_PARAMETERS))
    if unknown:
        raise ValueError(f"design parameter(s) {unknown} cannot be designed; design "
                         f"parameters are {sorted(DESIGN_PARAMETERS)} (tau_max is a bound "
                         "the user sets)")
    out = []
    for name in PARAMETER_ORDER:
        if name not in design:
            continue
        bounds = design[name]
        if not (isinstance(bounds, (tuple, list)) and len(bounds) == 2
                and all(is_real_number(b) for b in bounds)):
            raise ValueError(f"design {name} = {bounds!r} must be a pair (lo, hi) of finite "
                             f"numbers ({DESIGN_PARAMETERS[name]})")
        lo, hi = float(bounds[0]), float(bounds[1])
        if not lo < hi:
            raise ValueError(f"design {name} = ({lo:g}, {hi:g}): lo must be < hi")
        if lo < 0 or (lo == 0 and name not in NONNEGATIVE):
            floor = ">= 0" if name in NONNEGATIVE else "> 0"
            raise ValueError(f"design {name} = ({lo:g}, {hi:g}): lo must be {floor} "
                             f"({DESIGN_PARAMETERS[name]})")
        out.append((name, lo, hi))
    return tuple(out)


def parse_design(text: str) -> tuple[str, tuple[float, float]]:
    """One command-line design item 'name=lo:hi' (e.g. 'k=2000:20000') as (name, (lo, hi)).

    Raises
    ------
    ValueError
        Not of that form, or not numbers (the message names the item).
    """
    name, sep, bounds = str(text).partition("=")
    lo, colon, hi = bounds.partition(":")
    if not (sep and colon):
        raise ValueError(f"design = {text!r} must be name=lo:hi, e.g. k=2000:20000")
    try:
        values = (float(lo), float(hi))
    except ValueError:
        raise ValueError(f"design = {text!r}: lo and hi must be numbers") from None
    return name.strip(), values


def inertia_follows(design: tuple[tuple[str, float, float], ...]) -> bool:
    """Whether I_l follows m_l and L (the module docstring): either is designed, I_l not."""
    names = {name for name, _, _ in design}
    return bool(names & {"m_l", "L"}) and "I_l" not in names


class RobotDesign:
    """The design variables of one NLP and the robot's parameter vector they make.

    Parameters
    ----------
    opti : casadi.Opti
        The NLP.
    robot : DetailedModelParams
        The nominal robot: the value of every parameter not designed, the regularisation's
        centre and the start of the design variables (clipped into their bounds).
    design : tuple of (str, float, float)
        normalise_design's output (not empty).

    Attributes
    ----------
    variables : dict
        Name → scaled decision variable (physical = upper bound × variable).
    vector : casadi.MX
        The 8 × 1 parameter vector (PARAMETER_ORDER) of the generated functions.
    """

    def __init__(self, opti: ca.Opti, robot: DetailedModelParams,
                 design: tuple[tuple[str, float, float], ...]):
        self.robot, self.design = robot, design
        self.variables, self.physical = {}, {}
        for name, lo, hi in design:
            var = opti.variable()
            opti.subject_to(opti.bounded(lo / hi, var, 1.0))
            self.variables[name], self.physical[name] = var, hi * var
        nominal = dict(zip(PARAMETER_ORDER, robot.vector(), strict=True))
        entries = {name: self.physical.get(name, nominal[name]) for name in PARAMETER_ORDER}
        if inertia_follows(design):   # a rod of the same shape (the module docstring)
            entries["I_l"] = (robot.I_l * (entries["m_l"] / robot.m_l)
                              * (entries["L"] / robot.L) ** 2)
        self.vector = ca.vertcat(*(entries[name] for name in PARAMETER_ORDER))
        self.weight = (entries["M"] + entries["m_l"]) * entries["g"]

    def start_values(self, start: Mapping | None = None) -> dict[str, float]:
        """Scaled initial values: `start`'s (name → SI value) where given, else the nominal
        robot's, clipped into the bounds."""
        start = start or {}
        return {name: float(np.clip(start.get(name, getattr(self.robot, name)), lo, hi)) / hi
                for name, lo, hi in self.design}

    def set_initial(self, opti: ca.Opti, start: Mapping | None = None) -> None:
        """Start every design variable at start_values(start)."""
        for name, value in self.start_values(start).items():
            opti.set_initial(self.variables[name], value)

    def regularisation(self, weight: float) -> ca.MX | float:
        """The regularisation weight Σ ((p − p⁰) / (hi − lo))² (the module docstring)."""
        if weight == 0:
            return 0.0
        return weight * sum(((self.physical[name] - getattr(self.robot, name)) / (hi - lo)) ** 2
                            for name, lo, hi in self.design)

    def robot_at(self, value) -> DetailedModelParams:
        """The designed robot at an iterate (`value` evaluates an expression there), each
        value clipped into its bounds (IPOPT may end a hair outside: bound_relax_factor)."""
        values = {name: float(np.clip(float(value(self.physical[name])), lo, hi))
                  for name, lo, hi in self.design}
        if inertia_follows(self.design):
            m_l, length = values.get("m_l", self.robot.m_l), values.get("L", self.robot.L)
            values["I_l"] = self.robot.I_l * (m_l / self.robot.m_l) * (length / self.robot.L) ** 2
        return self.robot.with_(source=f"co-designed from {self.robot.source}", **values)


def regularisation_value(robot: DetailedModelParams, nominal: DetailedModelParams,
                         design: tuple[tuple[str, float, float], ...], weight: float) -> float:
    """RobotDesign.regularisation's value for a designed robot (the objective's units)."""
    return weight * sum(((getattr(robot, name) - getattr(nominal, name)) / (hi - lo)) ** 2
                        for name, lo, hi in design)


def design_starts(design: tuple[tuple[str, float, float], ...], count: int) -> list[dict]:
    """`count` starts of a design, spread over its bounds: the i-th start puts every
    parameter at the fraction i / (count − 1) of its range, geometrically where the lower
    bound is > 0, linearly from 0 otherwise.

    Returns
    -------
    list of dict
        Name → SI value per start ([{}] for count 1: the robot's own values).
    """
    if count == 1:
        return [{}]
    starts = []
    for i in range(count):
        s = i / (count - 1)
        starts.append({name: (lo * (hi / lo) ** s if lo > 0 else lo + s * (hi - lo))
                       for name, lo, hi in design})
    return starts


def on_bounds(robot: DetailedModelParams, design: tuple[tuple[str, float, float], ...],
              *, tolerance: float = 1e-3) -> dict[str, str]:
    """Which designed parameters sit on a bound: name → 'lower' or 'upper' (within
    `tolerance` of the bound range)."""
    out = {}
    for name, lo, hi in design:
        value, span = getattr(robot, name), hi - lo
        if math.isclose(value, lo, abs_tol=tolerance * span):
            out[name] = "lower"
        elif math.isclose(value, hi, abs_tol=tolerance * span):
            out[name] = "upper"
    return out


def stride_family(phases, in_place: bool = False) -> str:
    """The stride family of a stride, as the transcription tells strides apart: a hop in
    place in its own crater ('in place'), the foot sliding after touchdown ('slip'), or
    the foot sticking with its number of recompressions in the stance ('no slip, n
    recompressions'). IPOPT moves within one family; a co-design is started once per
    family (best_per_family).

    Parameters
    ----------
    phases : sequence of str
        The stride's phases (StrideSolution.phases, or as a saved stride stores them).
    in_place : bool
        The stride hops in place (StrideSolution.in_place).
    """
    names = [str(p) for p in phases]
    if in_place:
        return "in place"
    if "slip" in names:
        return "slip"
    count = sum(name.startswith("recompression") for name in names)
    return f"no slip, {count} recompression{'' if count == 1 else 's'}"


def best_per_family(strides) -> dict:
    """The least-cost stride of each family.

    Parameters
    ----------
    strides : iterable of (family, cost, item)
        Each stride's stride_family, its cost and anything that stands for it.

    Returns
    -------
    dict
        family → the item of least cost, families in order of that cost.
    """
    best: dict = {}
    for family, cost, item in strides:
        if family not in best or cost < best[family][0]:
            best[family] = (cost, item)
    return {family: item for family, (_, item) in sorted(best.items(), key=lambda e: e[1][0])}
