"""Named state layouts of the stride's phases and their map to the Detailed Model's (q, q̇).

A flight phase's state is the DM's own, z = (l, γ, x_ft, y_ft, l̇, γ̇, ẋ_ft, ẏ_ft). A stance
phase measures the foot height from the current equilibrium surface, y_rel = y_ft + surface
(m; ≤ 0 in contact), ẏ_rel = ẏ_ft. When the foot sticks at the foothold (x_ft constant,
ẋ_ft = 0) the state drops x_ft: z = (l, γ, y_rel, l̇, γ̇, ẏ_rel); while it slides it keeps
it: z = (l, γ, x_ft, y_rel, l̇, γ̇, ẋ_ft, ẏ_rel). Each layout also carries the nominal
scale of every state (SI units): the transcription's decision variables are z / scale.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from monopod.ocp.problem import FLIGHT_PHASES, SLIP_PHASES


@dataclass(frozen=True)
class StateLayout:
    """The state vector of one phase: its coordinates, then their rates (name + '_dot').

    Parameters
    ----------
    coordinates : tuple of str
        Names of the generalised coordinates, in order (m or rad).
    scales : tuple of float
        Nominal scale of each state, coordinates then rates (m, rad, m/s, rad/s).
    """

    coordinates: tuple[str, ...]
    scales: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.scales) != 2 * len(self.coordinates):
            raise ValueError(f"scales = {self.scales!r} needs one value per state "
                             f"({2 * len(self.coordinates)})")

    @property
    def names(self) -> tuple[str, ...]:
        """Every state's name: the coordinates, then their rates."""
        return self.coordinates + tuple(f"{name}_dot" for name in self.coordinates)

    @property
    def size(self) -> int:
        """Number of states."""
        return 2 * len(self.coordinates)

    @property
    def scale(self) -> np.ndarray:
        """The nominal scales as an array (SI units)."""
        return np.array(self.scales, dtype=float)

    @property
    def positions(self) -> slice:
        """Index range of the coordinates."""
        return slice(0, len(self.coordinates))

    @property
    def rates(self) -> slice:
        """Index range of the rates."""
        return slice(len(self.coordinates), self.size)

    def index(self, name: str) -> int:
        """Index of the state called `name`."""
        return self.names.index(name)

    def indices(self, *names: str) -> list[int]:
        """Indices of the named states, in the order given."""
        return [self.names.index(name) for name in names]

    def named(self, vector) -> dict:
        """The elements of a state vector (CasADi or numpy) by name."""
        return {name: vector[i] for i, name in enumerate(self.names)}


FLIGHT = StateLayout(("l", "gamma", "x_ft", "y_ft"), (0.1, 0.5, 0.5, 0.05, 1.0, 5.0, 1.0, 1.0))
"""Flight: the DM's (q, q̇)."""
STANCE = StateLayout(("l", "gamma", "y_rel"), (0.1, 0.5, 0.01, 1.0, 5.0, 1.0))
"""Stance, foot stuck at the foothold: its height y_rel from the equilibrium surface."""
SLIDING = StateLayout(("l", "gamma", "x_ft", "y_rel"), (0.1, 0.5, 0.5, 0.01, 1.0, 5.0, 1.0, 1.0))
"""Stance, foot sliding: x_ft kept, the height y_rel from the equilibrium surface."""


def layout_of(phase: str) -> StateLayout:
    """The layout of a phase: FLIGHT in flight, SLIDING in the slip, STANCE otherwise."""
    return FLIGHT if phase in FLIGHT_PHASES else SLIDING if phase == "slip" else STANCE


LAYOUTS = {name: layout_of(name) for name in SLIP_PHASES}
"""The layout of each phase of SLIP_PHASES (layout_of for any phase)."""
DM_COORDINATES = ("l", "gamma", "x_ft", "y_ft")


def dm_state(phase: str, z: np.ndarray, x_foot: float,
             surface: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) of the DM from one state vector of a phase.

    Parameters
    ----------
    phase : str
        A phase name (problem.stride_phases).
    z : numpy.ndarray
        The phase's state (its layout, physical units).
    x_foot : float
        The foothold x_ft (m) where the layout has no x_ft (the foot sticks).
    surface : float
        Depth of the equilibrium surface (m) where the layout has y_rel.

    Returns
    -------
    q, qdot : numpy.ndarray
        (l, γ, x_ft, y_ft) in m, rad, m, m and their rates.
    """
    s = layout_of(phase).named(z)
    s.setdefault("x_ft", x_foot)
    s.setdefault("x_ft_dot", 0.0)
    if "y_rel" in s:
        s["y_ft"], s["y_ft_dot"] = s["y_rel"] - surface, s["y_rel_dot"]
    return (np.array([s[k] for k in DM_COORDINATES]),
            np.array([s[f"{k}_dot"] for k in DM_COORDINATES]))


def phase_state(phase: str, q: np.ndarray, qdot: np.ndarray, surface: float) -> np.ndarray:
    """A phase's states from samples of the DM's (q, q̇).

    Parameters
    ----------
    phase : str
        A phase name (problem.stride_phases).
    q, qdot : numpy.ndarray
        Samples (n × 4) of (l, γ, x_ft, y_ft) (m, rad, m, m) and their rates.
    surface : float
        Depth of the equilibrium surface (m) where the layout has y_rel.

    Returns
    -------
    numpy.ndarray
        n × layout.size, the phase's states in physical units.
    """
    columns = {k: q[:, i] for i, k in enumerate(DM_COORDINATES)}
    columns.update({f"{k}_dot": qdot[:, i] for i, k in enumerate(DM_COORDINATES)})
    columns["y_rel"], columns["y_rel_dot"] = columns["y_ft"] + surface, columns["y_ft_dot"]
    return np.column_stack([columns[name] for name in layout_of(phase).names])
