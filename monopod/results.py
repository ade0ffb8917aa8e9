"""Simulation results: time series, events table, per-gait summaries, energy books.

Notation: q = [l, γ, x_ft, y_ft] (m, rad, m, m), qdot its rates; body = the hip mass M at
(x, y) of Eqs. (24)-(25) (for the Simple Model, the body mass m_b). Forces in N, torque in
Nm, energies in J, times in s.

Energy books (columns of `SimResult.energy`, cumulative from t = 0, from IDAS quadratures):
  actuator           ∫ τ γ̇ dt                       (work done by the hip motor)
  ground_normal      ∫ F_g ẏ_ft dt                  (work of the ground normal force, (32))
  ground_tangential  ∫ F_t ẋ_ft dt + stick impulses (work of friction, (32))
  leg_damping        ∫ b_l l̇² dt                    (loss, ≥ 0, (33))
  hip_damping        ∫ b_h γ̇² dt                    (loss, ≥ 0, (33))
The balance  E(t) − E(0) − (actuator + ground_normal + ground_tangential − leg_damping −
hip_damping)  is `SimResult.balance_residual()`; E = kinetic + potential (dm_energy).
"""
from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

BOOKS = ("actuator", "ground_normal", "ground_tangential", "leg_damping", "hip_damping")


def net_work(Q: np.ndarray) -> np.ndarray:
    """Actuator and ground works minus the damping losses.

    Parameters
    ----------
    Q : array_like, shape (..., len(BOOKS))
        Book values (J) in the order of BOOKS.

    Returns
    -------
    ndarray, shape (...)
        The net work (J).
    """
    Q = np.asarray(Q)
    return Q[..., 0] + Q[..., 1] + Q[..., 2] - Q[..., 3] - Q[..., 4]

# Mode codes of SimResult.mode.
MODES = ("flight", "compression_slip", "compression_stick", "restitution_slip",
         "restitution_stick", "sm_stance")
MODE_CODE = {name: k for k, name in enumerate(MODES)}

# Kinds in the events table.
EVENT_KINDS = ("start", "touchdown", "max_compression", "recompression", "foot_off",
               "liftoff", "rebound", "slip_to_stick", "stick_to_slip", "apex",
               "lowest_body", "program_switch", "terrain_change", "crater_edge", "hole_cleared",
               "fall", "end")


@dataclass
class Event:
    """One located event.

    Parameters
    ----------
    t : float
        Time (s).
    kind : str
        One of EVENT_KINDS.
    q, qdot : ndarray, shape (4,)
        The state [l, γ, x_ft, y_ft] (m, rad, m, m) and its rates right before the event's
        reset.
    info : dict
        Kind-specific numbers (impact instance i, y_e in m, λ, F_g in N, ...).
    """

    t: float
    kind: str
    q: np.ndarray
    qdot: np.ndarray
    info: dict = field(default_factory=dict)


@dataclass
class GaitSummary:
    """One gait, from one liftoff (t_start; 0 for the first) to the next (t_lo).

    A stance ends as Section 3 defines it: the foot leaves the ground with the system CoM
    moving up; foot-offs with the CoM moving down are rebounds inside the stance.
    Energies are the books over the gait (J); balance_residual = E_end − E_start − (sum of
    works − losses) (J). The books close relative to `stride_energy` (J), the sum of the
    absolute values of the gait's works and losses: a scale of the energy that flows in the
    gait, independent of the potential-energy datum (unlike energy_start).

    Parameters
    ----------
    index : int
        The gait's number j (gait 0 starts at t = 0).
    t_start, t_td, t_lo : float
        Its start (the previous liftoff), touchdown and liftoff (s).
    stance_time : float
        t_lo − t_td (s).
    t_apex, apex_height, apex_speed : float
        The body's highest point in the gait's flight: time (s), height (m), forward speed
        (m/s); NaN if the flight has none.
    slip_duration : float
        Time after touchdown before the foot first sticks (s).
    rebounds, recompressions : int
        Foot-offs inside the stance treated as rebounds; recompressions in the stance.
    energy_start, energy_end : float
        Mechanical energy at the gait's ends (J).
    actuator_work_flight, actuator_work_stance, ground_work_normal, ground_work_tangential
        Works over the gait (J, signed).
    leg_damping, hip_damping : float
        Losses over the gait (J, ≥ 0).
    balance_residual : float
        energy_end − energy_start − (works − losses) (J).
    """

    index: int
    t_start: float
    t_td: float = float("nan")
    t_lo: float = float("nan")
    stance_time: float = float("nan")
    t_apex: float = float("nan")
    apex_height: float = float("nan")
    apex_speed: float = float("nan")
    slip_duration: float = float("nan")
    rebounds: int = 0
    recompressions: int = 0
    energy_start: float = float("nan")
    energy_end: float = float("nan")
    actuator_work_flight: float = 0.0
    actuator_work_stance: float = 0.0
    ground_work_normal: float = 0.0
    ground_work_tangential: float = 0.0
    leg_damping: float = 0.0
    hip_damping: float = 0.0
    balance_residual: float = float("nan")

    @property
    def stride_energy(self) -> float:
        """|actuator work (flight)| + |actuator work (stance)| + |ground works| + damping
        losses over the gait (J): the datum-free scale the balance residual is judged by."""
        return (abs(self.actuator_work_flight) + abs(self.actuator_work_stance)
                + abs(self.ground_work_normal) + abs(self.ground_work_tangential)
                + abs(self.leg_damping) + abs(self.hip_damping))


@dataclass
class SimResult:
    """Everything one run produced. Arrays are sampled on the output grid plus every event.

    For the SM: q = [l, γ, x_ft, y_ft] from the geometry (flight: l = L, γ = γ_td), qddot
    zeros (not tracked), tau 0 in flight (massless leg), F_g, F_t the leg force on the body.

    Parameters
    ----------
    model : {"DM", "SM"}
    t : ndarray, shape (N,)
        Sample times (s).
    q, qdot, qddot : ndarray, shape (N, 4)
        [l, γ, x_ft, y_ft] (m, rad, m, m) and their first and second rates.
    body_pos, body_vel : ndarray, shape (N, 2)
        The body's [x, y] (m) and [ẋ, ẏ] (m/s).
    tau, F_g, F_t : ndarray, shape (N,)
        Hip torque (Nm), normal and tangential ground force (N).
    mode : ndarray, shape (N,)
        Codes into MODES.
    energy : ndarray, shape (N, len(BOOKS))
        Cumulative energy books (J), in the order of BOOKS.
    mechanical_energy : ndarray, shape (N,)
        Kinetic + potential energy (J).
    events : list of Event
    gaits : list of GaitSummary
    status : str
        "complete" or the error message.
    stats : dict
        Wall time, integrator calls, steps.
    """

    model: str
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    body_pos: np.ndarray
    body_vel: np.ndarray
    tau: np.ndarray
    F_g: np.ndarray
    F_t: np.ndarray
    mode: np.ndarray
    energy: np.ndarray
    mechanical_energy: np.ndarray
    events: list[Event] = field(default_factory=list)
    gaits: list[GaitSummary] = field(default_factory=list)
    status: str = "complete"
    stats: dict = field(default_factory=dict)

    ARRAYS = ("t", "q", "qdot", "qddot", "body_pos", "body_vel", "tau", "F_g", "F_t",
              "mode", "energy", "mechanical_energy")

    # --- queries ----------------------------------------------------------------------
    def events_of(self, kind: str) -> list[Event]:
        """The events of one kind (EVENT_KINDS), in time order."""
        return [e for e in self.events if e.kind == kind]

    def event_times(self, kind: str) -> np.ndarray:
        """The times (s) of the events of one kind (EVENT_KINDS)."""
        return np.array([e.t for e in self.events if e.kind == kind])

    def book(self, name: str) -> np.ndarray:
        """Cumulative energy book `name` (one of BOOKS), J."""
        return self.energy[:, BOOKS.index(name)]

    def balance_residual(self) -> np.ndarray:
        """E(t) − E(0) − (actuator + ground works − damping losses), J, per sample."""
        return self.mechanical_energy - self.mechanical_energy[0] - net_work(self.energy)

    def mode_names(self) -> list[str]:
        """The mode of every sample by name (MODES)."""
        return [MODES[int(k)] for k in self.mode]

    # --- figures ----------------------------------------------------------------------
    def plot(self):
        """The run's figure (matplotlib Figure): apex height and speed per gait against
        the set points recorded in stats["study"], hip torque and leg angle over time; the
        same figure `monopod simulate --plot` saves (monopod.plotting.run_figure)."""
        from monopod.plotting import run_figure  # matplotlib only when a figure is asked for
        return run_figure(self)

    def animate(self, path: str | Path, *, speed: float = 0.1, fps: float = 30.0,
                t_from: float | None = None, t_to: float | None = None,
                follow: bool = False):
        """Animate the run into path (.gif, .mp4 or .html; another extension is refused
        with ValueError): speed = simulated s per video s, fps = frames per video s,
        t_from, t_to = the simulated window (s, default the whole run), follow = the
        camera follows the body. See monopod.animate.animate_run.
        Returns its AnimationInfo (path, frames, fps, window)."""
        from monopod.animate import animate_run  # matplotlib and ffmpeg only when asked for
        return animate_run(self, path, speed=speed, fps=fps, t_from=t_from, t_to=t_to,
                           follow=follow)

    # --- persistence ------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Save to a .npz file (arrays, events, gaits, status, stats)."""
        ev = [{"t": e.t, "kind": e.kind, "q": list(map(float, e.q)),
               "qdot": list(map(float, e.qdot)), "info": e.info} for e in self.events]
        meta = {"model": self.model, "status": self.status, "stats": self.stats,
                "events": ev, "gaits": [asdict(g) for g in self.gaits]}
        np.savez_compressed(path, **{k: getattr(self, k) for k in self.ARRAYS},
                            meta=np.array(json.dumps(meta, default=float)))

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """A result written by `save` (.npz)."""
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in cls.ARRAYS}
            meta = json.loads(str(data["meta"]))
        events = [Event(e["t"], e["kind"], np.array(e["q"]), np.array(e["qdot"]), e["info"])
                  for e in meta["events"]]
        gaits = [GaitSummary(**g) for g in meta["gaits"]]
        return cls(model=meta["model"], events=events, gaits=gaits, status=meta["status"],
                   stats=meta["stats"], **arrays)

    def to_csv(self, path: str | Path) -> None:
        """Time series as CSV (one row per sample); events and gaits beside it as
        <stem>_events.csv and <stem>_gaits.csv."""
        path = Path(path)
        header = (["t_s", "l_m", "gamma_rad", "x_ft_m", "y_ft_m", "ldot_mps", "gammadot_radps",
                   "xdot_ft_mps", "ydot_ft_mps", "x_body_m", "y_body_m", "xdot_body_mps",
                   "ydot_body_mps", "tau_Nm", "F_g_N", "F_t_N", "mode"]
                  + [f"{b}_J" for b in BOOKS] + ["mechanical_energy_J"])
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for k in range(len(self.t)):
                w.writerow([self.t[k], *self.q[k], *self.qdot[k], *self.body_pos[k],
                            *self.body_vel[k], self.tau[k], self.F_g[k], self.F_t[k],
                            MODES[int(self.mode[k])], *self.energy[k],
                            self.mechanical_energy[k]])
        with path.with_name(path.stem + "_events.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "kind", "l_m", "gamma_rad", "x_ft_m", "y_ft_m", "info"])
            for e in self.events:
                w.writerow([e.t, e.kind, *e.q, json.dumps(e.info, default=float)])
        with path.with_name(path.stem + "_gaits.csv").open("w", newline="") as f:
            names = [fl.name for fl in fields(GaitSummary)]
            w = csv.writer(f)
            w.writerow(names)
            for g in self.gaits:
                w.writerow([getattr(g, n) for n in names])


class SimulationError(RuntimeError):
    """The integrator failed or a contact chattered.

    Parameters
    ----------
    message : str
    t : float
        Time of the failure (s).
    mode : str
        The mode then (MODES name).
    q, qdot : ndarray
        The last good state and its rates.
    result : SimResult or None
        The partial result up to that state.
    """

    def __init__(self, message: str, t: float, mode: str, q: np.ndarray, qdot: np.ndarray,
                 result: SimResult | None):
        super().__init__(f"{message} (t = {t:.9f} s, mode {mode}, q = {np.round(q, 6)}, "
                         f"qdot = {np.round(qdot, 6)})")
        self.t, self.mode, self.q, self.qdot, self.result = t, mode, q, qdot, result


class SimulationInterrupted(SimulationError):
    """The run was interrupted (Ctrl-C) and stopped at the next step; `result` holds what was
    simulated up to then, with status 'interrupted at t = … s'."""
