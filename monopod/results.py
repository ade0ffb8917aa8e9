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
import errno
import json
import os
import tempfile
from collections.abc import Callable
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

CSV_COLUMNS = ("t_s", "l_m", "gamma_rad", "x_ft_m", "y_ft_m", "ldot_mps", "gammadot_radps",
               "xdot_ft_mps", "ydot_ft_mps", "x_body_m", "y_body_m", "xdot_body_mps",
               "ydot_body_mps", "tau_Nm", "F_g_N", "F_t_N", "mode",
               *(f"{b}_J" for b in BOOKS), "mechanical_energy_J")
"""The columns of SimResult.to_csv's time series (units in the names)."""
EVENT_CSV_COLUMNS = ("t_s", "kind", "l_m", "gamma_rad", "x_ft_m", "y_ft_m", "info")
"""The columns of SimResult.to_csv's <stem>_events.csv."""

# Kinds in the events table.
EVENT_KINDS = ("start", "touchdown", "max_compression", "recompression", "foot_off",
               "liftoff", "rebound", "slip_to_stick", "stick_to_slip", "apex",
               "lowest_body", "program_switch", "program_knot", "terrain_change",
               "crater_edge", "hole_cleared", "fall", "end")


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


@dataclass(kw_only=True)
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


@dataclass(kw_only=True)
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
    def save(self, path) -> None:
        """Save to a .npz file: the arrays of ARRAYS, ``meta`` (model, status, stats, events,
        gaits as one JSON string, so that reading never unpickles) and ``format_version``
        (RESULT_FORMAT_VERSION).

        The file is written under a temporary name beside `path` and renamed into place, so
        a failed write leaves no partial file and an existing file intact. `path` is used as
        given (no extension is added).

        Parameters
        ----------
        path : str, Path or binary file object
            The file to write (conventionally ``.npz``), or an open binary file (e.g. a
            BytesIO, which a sweep's worker sends back), written as it is.
        """
        ev = [{"t": e.t, "kind": e.kind, "q": list(map(float, e.q)),
               "qdot": list(map(float, e.qdot)), "info": e.info} for e in self.events]
        meta = {"model": self.model, "status": self.status, "stats": self.stats,
                "events": ev, "gaits": [asdict(g) for g in self.gaits]}
        contents = {**{k: getattr(self, k) for k in self.ARRAYS},
                    "meta": np.array(json.dumps(meta, default=float)),
                    "format_version": np.array(RESULT_FORMAT_VERSION)}
        if hasattr(path, "write"):
            np.savez_compressed(path, **contents)
            return
        path = Path(path)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        except OSError as exc:   # name the file asked for, not the temporary one
            raise OSError(exc.errno, f"{path}: cannot be written ({exc.strerror})") from None
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(f, **contents)
            replace_file(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """A result written by `save` (.npz), checked before it is trusted.

        Files written before format versions existed (no ``format_version``) have the
        layout of version 1 and load as such; a version newer than RESULT_FORMAT_VERSION
        is refused. Nothing is unpickled.

        Parameters
        ----------
        path : str or Path
            The .npz file.

        Returns
        -------
        SimResult

        Raises
        ------
        FileNotFoundError
            If `path` does not exist.
        ValueError
            Naming the file and what is wrong, for anything else that is not a readable
            result: not a .npz archive (a .npy, random bytes, empty), truncated or corrupt,
            another archive (missing or unexpected keys), a format version from the future,
            arrays of the wrong type or of inconsistent lengths, malformed events or gaits.
        """
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(errno.ENOENT, "no such result file", str(path))
        contents = _read_npz(path)

        def bad(what: str) -> ValueError:
            return ValueError(f"{path}: not a readable monopod result (SimResult.save): {what}")

        version = contents.pop("format_version", None)
        if version is not None:
            if version.shape != () or version.dtype.kind not in "iu":
                raise bad(f"format_version is not an integer ({version.dtype}, "
                          f"shape {version.shape})")
            if int(version) > RESULT_FORMAT_VERSION or int(version) < 1:
                raise bad(f"format version {int(version)}: this monopod reads versions 1 to "
                          f"{RESULT_FORMAT_VERSION} (a newer monopod wrote it?)")
        expected = set(cls.ARRAYS) | {"meta"}
        missing, unexpected = sorted(expected - set(contents)), sorted(set(contents) - expected)
        if missing or unexpected:
            raise bad(f"keys {sorted(contents)}; missing {missing}, unexpected {unexpected}")
        arrays = {name: _checked_array(contents[name], name, bad) for name in cls.ARRAYS}
        if arrays["t"].ndim != 1:
            raise bad(f"t has shape {arrays['t'].shape}, expected one dimension")
        n = len(arrays["t"])
        for name, value in arrays.items():
            shape = (n, *_ARRAY_COLUMNS.get(name, ()))
            if value.shape != shape:
                raise bad(f"{name} has shape {value.shape}, expected {shape} "
                          f"(t has {n} samples)")
        if not np.all(np.diff(arrays["t"]) >= 0):
            raise bad("the sample times t are not non-decreasing")
        if n and not (0 <= arrays["mode"].min() and arrays["mode"].max() < len(MODES)):
            raise bad(f"mode codes outside 0..{len(MODES) - 1}")
        meta = contents["meta"]
        if meta.shape != () or meta.dtype.kind != "U":
            raise bad(f"meta is not one string ({meta.dtype}, shape {meta.shape})")
        try:
            meta = json.loads(str(meta))
            events = [_event_from_json(e) for e in meta["events"]]
            gaits = [_gait_from_json(g) for g in meta["gaits"]]
            header = {"model": str(meta["model"]), "status": str(meta["status"]),
                      "stats": dict(meta["stats"])}
        except (ValueError, KeyError, TypeError) as err:   # json.JSONDecodeError is a ValueError
            raise bad(f"meta: {type(err).__name__}: {err}") from None
        if header["model"] not in ("DM", "SM"):
            raise bad(f"model {header['model']!r} is neither 'DM' nor 'SM'")
        return cls(events=events, gaits=gaits, **header, **arrays)

    def to_csv(self, path: str | Path) -> tuple[Path, Path, Path]:
        """Write the run as three CSV files (a header row, then one row per item).

        - `path`: the time series, one row per recorded sample, columns CSV_COLUMNS:
          t_s; the state l_m, gamma_rad, x_ft_m, y_ft_m and its rates ldot_mps,
          gammadot_radps, xdot_ft_mps, ydot_ft_mps; the body's x_body_m, y_body_m,
          xdot_body_mps, ydot_body_mps; tau_Nm (hip torque), F_g_N and F_t_N (ground
          normal and tangential force), mode (a name of MODES); the energy books
          actuator_J, ground_normal_J, ground_tangential_J, leg_damping_J, hip_damping_J
          (cumulative from t = 0) and mechanical_energy_J.
        - `<stem>_events.csv` beside it: one row per event, columns EVENT_CSV_COLUMNS:
          t_s, kind (EVENT_KINDS), the state l_m, gamma_rad, x_ft_m, y_ft_m before the
          event and info (its numbers as JSON).
        - `<stem>_gaits.csv` beside it: one row per gait, the fields of GaitSummary (index,
          t_start, t_td, t_lo, stance_time, t_apex, apex_height, apex_speed, ...; SI units
          as documented there, NaN where a gait has none).

        Parameters
        ----------
        path : str or Path
            The time-series file (conventionally ``.csv``).

        Returns
        -------
        tuple of Path
            The three files: time series, events, gaits.
        """
        path = Path(path)
        files = (path, path.with_name(path.stem + "_events.csv"),
                 path.with_name(path.stem + "_gaits.csv"))
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for k in range(len(self.t)):
                w.writerow([self.t[k], *self.q[k], *self.qdot[k], *self.body_pos[k],
                            *self.body_vel[k], self.tau[k], self.F_g[k], self.F_t[k],
                            MODES[int(self.mode[k])], *self.energy[k],
                            self.mechanical_energy[k]])
        with files[1].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(EVENT_CSV_COLUMNS)
            for e in self.events:
                w.writerow([e.t, e.kind, *e.q, json.dumps(e.info, default=float)])
        with files[2].open("w", newline="") as f:
            names = [fl.name for fl in fields(GaitSummary)]
            w = csv.writer(f)
            w.writerow(names)
            for g in self.gaits:
                w.writerow([getattr(g, n) for n in names])
        return files



def file_mode() -> int:
    """The mode of a new file under this process's umask (0o666 & ~umask), as `open` gives."""
    try:   # Linux >= 4.7: read without changing it (os.umask would, for every thread)
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def replace_file(temporary: str | Path, path: str | Path) -> None:
    """Move a finished temporary file onto `path` atomically, with the mode a new file gets
    under the user's umask (a tempfile.mkstemp file is 0600 whatever the umask)."""
    os.chmod(temporary, file_mode())
    os.replace(temporary, path)


# SimResult.save's format: 1 = the arrays of SimResult.ARRAYS, meta (JSON) and
# format_version. Raise it when the layout changes, and teach SimResult.load the old ones.
RESULT_FORMAT_VERSION = 1

# The trailing shape of every per-sample array of SimResult (the leading one is N = len(t)).
_ARRAY_COLUMNS = {"q": (4,), "qdot": (4,), "qddot": (4,), "body_pos": (2,), "body_vel": (2,),
                  "energy": (len(BOOKS),)}


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every member of the .npz archive at path, without unpickling; ValueError naming the
    file for anything that is not a readable .npz archive."""
    try:
        data = np.load(path, allow_pickle=False)
    except ValueError:               # numpy's word for "pickled data": any other content
        raise ValueError(f"{path}: not a .npz archive (SimResult.save): neither zip nor .npy "
                         "data") from None
    except Exception as err:         # EOFError (empty), OSError (a folder, unreadable), ...
        raise ValueError(f"{path}: cannot be read as a .npz archive (SimResult.save): "
                         f"{type(err).__name__}: {err}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: a single .npy array, not a .npz archive (SimResult.save)")
    try:
        with data:
            return {name: data[name] for name in data.files}
    except Exception as err:   # a truncated or corrupt archive: BadZipFile, zlib.error,
        # EOFError, a pickled member (ValueError), ...: whatever the zip and npy readers raise
        raise ValueError(f"{path}: a truncated or corrupt .npz archive: "
                         f"{type(err).__name__}: {err}") from None


def _checked_array(value: np.ndarray, name: str, bad: Callable[[str], ValueError]) -> np.ndarray:
    """Value as SimResult holds it (mode: integers, the rest: float64), or bad(...)."""
    kinds = "iu" if name == "mode" else "iuf"
    if value.dtype.kind not in kinds:
        raise bad(f"{name} has dtype {value.dtype}, expected "
                  f"{'integers' if name == 'mode' else 'numbers'}")
    return value if name == "mode" else value.astype(float, copy=False)


def _event_from_json(e: dict) -> Event:
    """An Event from its JSON form in SimResult.save's meta (KeyError/ValueError if not)."""
    if e["kind"] not in EVENT_KINDS:
        raise ValueError(f"event kind {e['kind']!r} is not one of EVENT_KINDS")
    q, qdot = np.array(e["q"], dtype=float), np.array(e["qdot"], dtype=float)
    if q.shape != (4,) or qdot.shape != (4,):
        raise ValueError(f"event at t = {e['t']}: q and qdot need 4 elements")
    if not isinstance(e["info"], dict):
        raise ValueError(f"event at t = {e['t']}: info is not an object")
    return Event(float(e["t"]), e["kind"], q, qdot, e["info"])


def _gait_from_json(g: dict) -> GaitSummary:
    """A GaitSummary from its JSON form (TypeError on unknown or missing fields)."""
    if not isinstance(g, dict):
        raise TypeError(f"a gait is {type(g).__name__}, not an object")
    return GaitSummary(**g)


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
