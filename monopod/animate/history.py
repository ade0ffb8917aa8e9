"""What a frame of an animation shows, computed from a result: the frame times, the friction
mode, the terrain memory's craters replayed from the events, the controller's phase, and the
Track (positions, forces, craters per frame) that the views of monopod.animate.scene draw.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m); the body (hip) is at
(x_ft − l sin γ, y_ft + l cos γ), Eq. (24); the ground surface is y = 0 and a crater's
floor y = −y_e. Times in s, forces in N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

DEFAULT_SPEED = 0.1    # slow-motion factor: video seconds per simulated second is 1 / speed
DEFAULT_FPS = 30.0     # frames per video second


def friction_mode(name: str) -> str:
    """'flight', 'stick' or 'slip' of a SimResult mode name (monopod.results.MODES; the
    Simple Model's revolute foot, 'sm_stance', does not slip: 'stick')."""
    if name == "flight":
        return "flight"
    return "slip" if name.endswith("_slip") else "stick"


def frame_times(t_from: float, t_to: float, *, speed: float = DEFAULT_SPEED,
                fps: float = DEFAULT_FPS) -> np.ndarray:
    """Simulated times (s) of the frames of the window [t_from, t_to).

    The video lasts (t_to − t_from) / speed seconds at `fps` frames per second, so it has
    floor((t_to − t_from) / speed · fps) frames (at least 1), spaced speed / fps apart.

    Parameters
    ----------
    t_from, t_to : float
        The window (s), t_to > t_from.
    speed : float
        Slow-motion factor (simulated seconds per video second), > 0.
    fps : float
        Frames per video second, > 0.

    Returns
    -------
    numpy.ndarray of the frame times (s).
    """
    for name, value in (("speed", speed), ("fps", fps)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} must be in (0, inf)")
    if not (math.isfinite(t_from) and math.isfinite(t_to) and t_to > t_from):
        raise ValueError(f"the time window [{t_from!r}, {t_to!r}] s must have t_to > t_from")
    n = max(1, math.floor((t_to - t_from) / speed * fps + 1e-9))
    return t_from + np.arange(n) * (speed / fps)


# --- the terrain memory, replayed from the events -------------------------------------------

@dataclass(kw_only=True)
class Crater:
    """One terrain point of the memory over time (monopod.terrain.TerrainPoint): x (m) of
    its first impact, created at t_start (s), forgotten at t_end (s; inf if the memory in
    force at the end of the run still holds it). From times[k] (s) on it has residual depth
    depths[k] (y_e, m) and impacts[k] impact instances (i)."""

    x: float
    t_start: float
    t_end: float = math.inf
    times: list = field(default_factory=list)
    depths: list = field(default_factory=list)
    impacts: list = field(default_factory=list)

    def step(self, t: float, *, y_e: float | None = None, i: int | None = None) -> None:
        """From time t (s) on: residual depth y_e (m) and/or impact count i (unchanged if None)."""
        self.times.append(t)
        self.depths.append(self.depths[-1] if y_e is None else float(y_e))
        self.impacts.append(self.impacts[-1] if i is None else int(i))

    def _index(self, t: float) -> int:
        return int(np.searchsorted(self.times, t, side="right")) - 1

    def depth_at(self, t: float) -> float:
        """Residual depth y_e (m) at time t (s); 0 outside [t_start, t_end)."""
        k = self._index(t)
        return self.depths[k] if (k >= 0 and t < self.t_end) else 0.0

    def impacts_at(self, t: float) -> int:
        """Impact instances i so far at time t (s); 0 before the first."""
        k = self._index(t)
        return self.impacts[k] if k >= 0 else 0

    def held_at(self, t: float) -> bool:
        """True while the terrain memory holds this crater."""
        return self.t_start <= t < self.t_end


def crater_history(result) -> list[Crater]:
    """Every crater of a Detailed-Model run with its depth over time, from the events.

    It replays the simulator's memory rules (monopod/terrain.py): a touchdown with impact
    instance i = 1 makes a crater at the touchdown's x; i > 1 continues the crater the foot
    is in the hole of, else the nearest crater with i − 1 impacts; a recompression starts
    instance i; a maximum compression sets y_e (Eq. (22)). A terrain change replaces the
    memory at once in flight outside a hole, else at the next foot-off or touchdown (as the
    simulator does): the old craters end there.

    Parameters
    ----------
    result : monopod.results.SimResult

    Returns
    -------
    list of Crater, in the order they were made.
    """
    craters: list[Crater] = []
    memory: list[Crater] = []
    current = hole = None
    in_contact = pending_reset = False

    def reset(t: float) -> None:
        nonlocal memory, pending_reset
        for crater in memory:
            crater.t_end = t
        memory, pending_reset = [], False

    for e in result.events:
        if e.kind == "terrain_change":
            if not in_contact and hole is None:
                reset(e.t)
            else:
                pending_reset = True
        elif e.kind == "touchdown" and "i" in e.info:
            if pending_reset:
                reset(e.t)
            i, x = int(e.info["i"]), float(e.info["x"])
            if i == 1:
                current = Crater(x=x, t_start=e.t, times=[e.t], depths=[0.0], impacts=[0])
                craters.append(current)
                memory.append(current)
            elif hole is not None:
                current = hole
            else:
                candidates = [c for c in memory if c.impacts[-1] == i - 1] or memory
                current = min(candidates, key=lambda c: abs(c.x - x))
            current.step(e.t, i=i)
            hole, in_contact = None, True
        elif e.kind == "recompression" and current is not None:
            current.step(e.t, i=int(e.info["i"]))
        elif e.kind == "max_compression" and current is not None:
            current.step(e.t, y_e=float(e.info["y_e"]))
        elif e.kind == "foot_off" and current is not None:
            in_contact = False
            if pending_reset:
                reset(e.t)
            hole = current if e.q[3] < 0.0 else None
        elif e.kind == "hole_cleared":
            hole = None
    return craters


# --- the controller's phase and the gait number ---------------------------------------------

PHASE_LABELS = {
    "flight_pd": "flight: PD (5) to the touchdown angle",
    "slip_torque": "stance: slip-compensation torque",
    "stance_torque": "stance: constant torque τ_s",
    "rebound": "rebound flight: stance torque held",
}


def controller_phases(result) -> tuple[np.ndarray, list[str]]:
    """The controller's phase over time, from the events: (start times (s), PHASE_LABELS
    keys). Flight PD from t = 0 and from every liftoff to the next touchdown; the
    slip-compensation torque from that touchdown to the program switch (if the program
    has one); then the stance torque; after a rebound (a foot-off with the CoM moving
    down) the stance torque stays on. A liftoff is taken as accepted by the controller:
    the events do not record a rejection."""
    times, keys = [0.0], ["flight_pd"]
    events = result.events
    for k, e in enumerate(events):
        if e.kind == "touchdown" and keys[-1] == "flight_pd":
            nxt = [f.kind for f in events[k + 1:] if f.kind in ("program_switch", "foot_off")]
            times.append(e.t)
            keys.append("slip_torque" if nxt[:1] == ["program_switch"] else "stance_torque")
        elif e.kind == "program_switch":
            times.append(e.t)
            keys.append("stance_torque")
        elif e.kind == "foot_off":
            times.append(e.t)
            keys.append("flight_pd" if e.info.get("liftoff", True) else "rebound")
    return np.array(times), keys


# --- what the views draw, per frame -----------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Track:
    """What the robot views draw, per frame: t (s), body (n, 2) and foot (n, 2) positions
    (m), friction mode names, ground force (n, 2) = (F_t, F_g) (N, NaN
    where unknown), craters: t (s) -> array (k, 4) of (x (m), radius (m), y_e (m), impact
    instances i) of the craters the terrain memory holds at t."""

    t: np.ndarray
    body: np.ndarray
    foot: np.ndarray
    friction: list
    force: np.ndarray
    craters: object


def interpolate(times: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of the columns of values at times (np.interp per column).

    Parameters
    ----------
    times : numpy.ndarray
        Where to interpolate (s), shape (m,).
    t : numpy.ndarray
        The sample times (s), increasing, shape (n,).
    values : numpy.ndarray
        The samples, shape (n,) or (n, k), in any unit.

    Returns
    -------
    numpy.ndarray of shape (m,) or (m, k), in the unit of values.
    """
    if values.ndim == 1:
        return np.interp(times, t, values)
    return np.column_stack([np.interp(times, t, values[:, j]) for j in range(values.shape[1])])


def stride_track(t: np.ndarray, q: np.ndarray, durations: np.ndarray, y_e: float,
                 times: np.ndarray, force: np.ndarray | None, radius: float) -> Track:
    """A Track of one apex-to-apex stride (frames past its end hold the final apex).

    Phases from durations (flight down, compression, restitution, flight up): the foot
    sticks in stance. The crater of depth y_e appears at the end of the compression.

    Parameters
    ----------
    t : numpy.ndarray
        The stride's sample times from its apex (s), shape (n,).
    q : numpy.ndarray
        The state [l, γ, x_ft, y_ft] at t (m, rad, m, m), shape (n, 4).
    durations : numpy.ndarray
        The four phase durations (s).
    y_e : float
        The crater's residual depth (m), Eq. (22).
    times : numpy.ndarray
        The frame times from the apex (s).
    force : numpy.ndarray or None
        The ground force (F_t, F_g) at t (N), shape (n, 2), NaN rows skipped; None if
        unknown (NaN in the Track).
    radius : float
        Half the width (m) drawn for the crater.

    Returns
    -------
    Track
    """
    tt = np.minimum(times, t[-1])
    qq = interpolate(tt, t, q)
    body = np.column_stack([qq[:, 2] - qq[:, 0] * np.sin(qq[:, 1]),
                            qq[:, 3] + qq[:, 0] * np.cos(qq[:, 1])])   # Eq. (24)
    edges = np.cumsum(durations)
    stance = (tt >= edges[0]) & (tt < edges[2])
    friction = ["stick" if s else "flight" for s in stance]
    if force is None:
        f = np.full((len(times), 2), np.nan)
    else:
        ok = np.all(np.isfinite(force), axis=1)
        f = interpolate(tt, t[ok], force[ok])
    f[~stance] = 0.0
    x_hold = float(np.interp(edges[0] + 0.5 * durations[1], t, q[:, 2]))

    def craters_at(when: float) -> np.ndarray:
        if min(when, t[-1]) < edges[1]:
            return np.zeros((0, 4))
        return np.array([[x_hold, radius, max(y_e, 0.0), 1.0]])

    return Track(t=times, body=body, foot=qq[:, 2:4], friction=friction, force=f,
                 craters=craters_at)
