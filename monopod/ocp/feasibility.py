"""What is possible at a set point: the envelope's table of nodes and its verdict on a set
point at a node of its grid (Envelope, from monopod.ocp.envelope's search), and one set point
solved on any terrain (stride_exists). Speeds are the stride's mean forward speed (m/s).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from monopod.ocp.envelope import TRANSCRIPTIONS
from monopod.ocp.problem import OcpSettings
from monopod.ocp.solution import OcpFailed, StrideSolution
from monopod.ocp.stride import solve_stride
from monopod.params import MODERATE, DetailedModelParams, Terrain

NODE_FIELDS = ("k_g", "max_lambda", "h_des", "mu_s", "mu_c", "c_a", "n")
"""The parameters that name a node of the envelope's grid."""
NODE_REL_TOL = 1e-6
"""Two values name the same node when they agree to this relative tolerance."""
SPEED_TOL_MPS = 1e-9
"""A set point this close (m/s) to an end of a node's speed range is inside it."""
LIST_FIELDS = ("intervals_mps", "intervals_no_slip_mps", "speeds")
"""A node's fields that are lists (JSON text in the Parquet table)."""


class Envelope:
    """A table of envelope nodes and the verdict on a set point at a node of its grid.

    Parameters
    ----------
    points : list of dict
        Per node (speed_range's results): NODE_FIELDS, allow_slip (default True; False for
        a no-slip search), intervals_mps and intervals_no_slip_mps ([low, high] runs of mean
        speeds with a stride, m/s), speeds (the per-speed records, with verdict and
        verdict_no_slip); each list may be given as its JSON text (as the Parquet table
        stores it). Further keys are kept.
    """

    def __init__(self, points: list[dict]):
        self.points = []
        for i, p in enumerate(points):
            missing = [k for k in (*NODE_FIELDS, *LIST_FIELDS) if k not in p]
            if missing:
                raise ValueError(f"envelope point {i + 1} lacks {missing}")
            p = {"allow_slip": True, **p}
            p["allow_slip"] = bool(p["allow_slip"])
            for key in LIST_FIELDS:
                if isinstance(p[key], str):
                    p[key] = json.loads(p[key])
            self.points.append(p)

    @classmethod
    def load(cls, path: str | Path) -> Envelope:
        """The envelope table written by `make reproduce FIGS=envelope`.

        Parameters
        ----------
        path : str or Path
            envelope.parquet (reproduction/, beside summary.json).

        Returns
        -------
        Envelope

        Raises
        ------
        ValueError
            The file does not exist or is not an envelope table.
        """
        import pandas as pd  # pandas and pyarrow only when a table is read

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"envelope = {str(path)!r} must be an existing envelope.parquet "
                             "(make reproduce FIGS=envelope writes reproduction/envelope.parquet)")
        try:
            table = pd.read_parquet(path)
        except (OSError, ValueError) as exc:
            raise ValueError(f"envelope = {str(path)!r} is not a readable Parquet file: "
                             f"{exc}") from None
        table = table.rename(columns={"kg": "k_g"})
        return cls(table.to_dict("records"))

    def node(self, k_g: float, max_lambda: float, h_des: float, mu_s: float, mu_c: float,
             c_a: float, n: float, *, allow_slip: bool = True) -> dict | None:
        """The search of the grid node with these parameters (SI as EnvelopePoint), or None
        when the table has none: with allow_slip a search with slip; without it any search
        (each holds the no-slip search)."""
        wanted = dict(zip(NODE_FIELDS, (k_g, max_lambda, h_des, mu_s, mu_c, c_a, n), strict=True))
        for p in sorted(self.points, key=lambda q: not q["allow_slip"]):
            if (p["allow_slip"] or not allow_slip) and all(
                    math.isclose(float(p[k]), float(v), rel_tol=NODE_REL_TOL, abs_tol=1e-12)
                    for k, v in wanted.items()):
                return p
        return None

    def verdict(self, k_g: float, max_lambda: float, h_des: float, xdot_des: float, *,
                mu_s: float = MODERATE.mu_s, mu_c: float = MODERATE.mu_c,
                c_a: float = MODERATE.c_a, n: float = MODERATE.n,
                allow_slip: bool = True) -> str | None:
        """What the envelope says of a set point at a node of its grid (VERDICTS).

        Parameters
        ----------
        k_g : float
            Ground stiffness (N/m^n).
        max_lambda : float
            Largest λ_r (-).
        h_des : float
            Apex height (m).
        xdot_des : float
            Mean forward speed over the stride (m/s).
        mu_s, mu_c, c_a, n : float
            Friction (-), damping factor (s/m) and exponent (-) of the terrain (default
            Table 3's moderate ground, as the sweeps' custom terrains).
        allow_slip : bool
            The envelope with slip (the default); False: the no-slip envelope.

        Returns
        -------
        str or None
            'stride' when xdot_des lies in one of the node's intervals (a stride solved
            there, or between two speeds solved in a row); else 'infeasible' when IPOPT
            reported local infeasibility at that speed from more than one start; else
            'none_found'. None when (k_g, max λ, h_des, friction, damping, exponent) is not
            a node of the grid (for that allow_slip).
        """
        p = self.node(k_g, max_lambda, h_des, mu_s, mu_c, c_a, n, allow_slip=allow_slip)
        if p is None:
            return None
        runs, key = (("intervals_mps", "verdict") if allow_slip else
                     ("intervals_no_slip_mps", "verdict_no_slip"))
        if any(low - SPEED_TOL_MPS <= float(xdot_des) <= high + SPEED_TOL_MPS
               for low, high in p[runs]):
            return "stride"
        record = next((r for r in p["speeds"]
                       if abs(r["xdot_mps"] - float(xdot_des)) <= SPEED_TOL_MPS), None)
        return "infeasible" if record is not None and record[key] == "infeasible" \
            else "none_found"


@dataclass(frozen=True, kw_only=True)
class StrideExistence:
    """Whether a periodic stride with |τ| ≤ τ_max exists at a set point.

    Attributes
    ----------
    exists : bool
        solve_stride (route 'auto') returned a stride that re-simulates.
    status : str
        IPOPT's return status of the route that succeeded, or of the last route tried.
    solve_time_s : float
        IPOPT's wall time (s).
    solution : StrideSolution or None
        The stride, when it exists.
    """

    exists: bool
    status: str
    solve_time_s: float
    solution: StrideSolution | None = None

    def __bool__(self) -> bool:
        return self.exists


def stride_exists(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                  xdot_des: float, *, settings: OcpSettings | None = None,
                  allow_slip: bool = True) -> StrideExistence:
    """Solve the periodic minimum-effort stride at one set point (route 'auto'), as the
    envelope does: without slip first, then, with allow_slip, with the foot sliding after
    touchdown.

    Parameters
    ----------
    robot : DetailedModelParams
        The robot (its τ_max bounds the torque).
    terrain : Terrain
        Any compliant terrain.
    h_des : float
        Apex height (m).
    xdot_des : float
        Mean forward speed over the stride (m/s).
    settings : OcpSettings, optional
        Mesh and solver settings.
    allow_slip : bool
        Strides may slip (TRANSCRIPTIONS, in order); False: no-slip strides only.

    Returns
    -------
    StrideExistence
        Truthy when a stride exists; IPOPT's status either way (the last solve's), the
        solve time summed over the transcriptions tried. A failed solve is "no stride
        found" within the solver's limits, not a proof that none exists.

    Raises
    ------
    ValueError
        A parameter is out of range (the message names it).
    """
    spent, status = 0.0, None
    for kind in TRANSCRIPTIONS if allow_slip else TRANSCRIPTIONS[:1]:
        try:
            solution = solve_stride(robot, terrain, h_des, xdot_des, objective="effort",
                                    speed="mean", guess="auto", settings=settings,
                                    allow_slip=kind == "slip")
        except OcpFailed as exc:
            spent, status = spent + exc.solve_time_s, exc.status
            continue
        return StrideExistence(exists=True, status=solution.status,
                               solve_time_s=spent + solution.solve_time_s, solution=solution)
    return StrideExistence(exists=False, status=status, solve_time_s=spent)
