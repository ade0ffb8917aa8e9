"""The hybrid loop, written once for every model (Detailed Model, Simple Model, drops).

A model is a hybrid automaton: in each mode a DAE (an `events.ScaledDAE`) whose outputs
include guard functions, each written so that its event is a fall through 0. The loop

1. fires a due time event (the end of the run, or one the model schedules);
2. integrates a chunk on an output grid (`ScaledDAE.chunk`);
3. finds the first active guard that crosses zero on the grid (`events.first_crossing`);
4. locates it to `SimOptions.event_tol` (`events.locate_in_chunk`) and hands it to the
   model (`on_guard`), which resets the state and switches the mode;
5. goes on along the same chunk after a *passive* event (one that changes neither the
   structure nor the dynamics: an apex, a crater edge in flight), else starts a new chunk.

It owns the run's state (`HybridRun`: time, state, energy books, the recording of every
grid sample and event point, the events table with the chatter limit, the integrator
counters, the wall clock), and turns a solver failure or an unmodelled situation into a
`results.SimulationError` that carries the partial result.

`HybridModel` is the mode protocol (an abstract base): a model subclasses it, declares
its guards once as `Guard` records (which the loop reads: passive, crossing-only, priority;
and the reset method the model applies) and implements the abstract methods; it has no
loop of its own.
"""
from __future__ import annotations

import contextvars
import math
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from monopod import stopping
from monopod.results import Event, SimulationError, SimulationInterrupted
from monopod.sim import events as ev
from monopod.sim.options import SimOptions

# a time event this close (s) to the current time fires before any integration
TIME_EVENT_TOLERANCE_S = 1e-12
# resets in a row at one instant beyond which the contact is taken to chatter
MAX_RESETS_AT_ONE_INSTANT = 20


class ChatteringError(RuntimeError):
    """More events than SimOptions.max_events_per_stance in one stance (or 100 times as
    many in the run)."""


class UnmodelledPhysicsError(RuntimeError):
    """The state left what the model describes (e.g. a tensile release of the ground)."""


@dataclass
class Recorder:
    """Samples, stored as blocks (one per integrator call or event) and joined at the end.

    Parameters
    ----------
    n_x, n_z, n_y : int
        How many differential states, algebraic variables and outputs (the signals, not
        the guard rates) each sample keeps.
    """

    n_x: int
    n_z: int
    n_y: int
    n_q: int
    every: int = 1     # keep every n-th grid sample (0: none, the event points only)
    blocks: list = field(default_factory=list)
    grid_samples: int = 0   # grid samples seen so far (kept or not)
    seconds: float = 0.0    # wall time (s) spent recording (adding samples, joining them)

    @classmethod
    def for_run(cls, options: SimOptions, duration: float, densest_dt: float, n_x: int,
                n_z: int, n_y: int, n_q: int) -> Recorder:
        """A recorder sized by options.record, record_every and record_budget_mb for a run
        of `duration` (s) whose densest output grid is `densest_dt` (s)."""
        bytes_per_sample = 8 * (n_x + n_z + n_y + n_q + 2)
        every = options.sample_stride(duration, bytes_per_sample, densest_dt)
        return cls(n_x, n_z, n_y, n_q, 0 if options.record == "events" else every)

    def add(self, t: float, x, z, y, Q, mode: int) -> None:
        """One sample at time t (s)."""
        started = time.perf_counter()
        self.blocks.append((np.array([t]), np.asarray(x, float)[None, :self.n_x],
                            np.asarray(z, float)[None, :self.n_z],
                            np.asarray(y, float)[None, :self.n_y],
                            np.asarray(Q, float)[None, :], np.array([mode])))
        self.seconds += time.perf_counter() - started

    def add_grid(self, t, X, Z, Y, Q, mode: int, upto: int) -> None:
        """The first `upto` samples of a chunk (arrays by column), every `every`-th kept."""
        if upto <= 0:
            return
        started = time.perf_counter()
        self._add_grid(t, X, Z, Y, Q, mode, upto)
        self.seconds += time.perf_counter() - started

    def _add_grid(self, t, X, Z, Y, Q, mode: int, upto: int) -> None:
        first = self.grid_samples
        self.grid_samples += upto
        if self.every == 0:
            return
        if self.every > 1:
            keep = np.flatnonzero((first + np.arange(upto)) % self.every == 0)
            if keep.size:
                self.blocks.append((t[keep], X[:self.n_x, keep].T, Z[:self.n_z, keep].T,
                                    Y[:self.n_y, keep].T, Q[:, keep].T,
                                    np.full(keep.size, mode)))
            return
        self.blocks.append((t[:upto], X[:self.n_x, :upto].T, Z[:self.n_z, :upto].T,
                            Y[:self.n_y, :upto].T, Q[:, :upto].T, np.full(upto, mode)))

    def arrays(self) -> tuple:
        """(t (N,), x (N, n_x), z (N, n_z), y (N, n_y), Q (N, n_q), mode (N,))."""
        started = time.perf_counter()
        joined = self._join()
        self.seconds += time.perf_counter() - started
        return joined

    def _join(self) -> tuple:
        if not self.blocks:
            return (np.zeros(0), np.zeros((0, self.n_x)), np.zeros((0, self.n_z)),
                    np.zeros((0, self.n_y)), np.zeros((0, self.n_q)), np.zeros(0, int))
        return tuple(np.concatenate([blk[i] for blk in self.blocks]) for i in range(6))


@dataclass
class ScanPoint:
    """The last point before the part of a chunk still to be scanned for guard crossings:
    time t (s), states x, z, cumulative books Q (J) and outputs y (with guard rates)."""

    t: float
    x: np.ndarray
    z: np.ndarray
    Q: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class Guard:
    """One guard of a model, declared once: the loop reads how to treat its event, the
    model's `on_guard` which reset to apply.

    Parameters
    ----------
    name : str
        The DAE output holding the guard; its event is that output falling through 0.
    fires_when : str
        What the fall through 0 means physically.
    reset : str
        Name of the model's method applied at the event, called as ``reset(y)`` with the
        outputs y (signals, guards and rates) at the located point.
    settles : str
        What the reset decides (the mode switch, or the event logged).
    passive : bool
        The event changes neither the structure nor the dynamics: the scan goes on along
        the same chunk.
    crossing_only : bool
        The event is a crossing, never a state (extrema, and thresholds armed only once
        crossed upwards): not fired for being at or below zero at a reset state.
    priority : int or None
        Rank among guards that fall through zero at the same instant, lowest first (the
        physics first, e.g. the foot leaving the ground before a friction-cone exit at zero
        force); None: after every ranked guard, in output order.
    """

    name: str
    fires_when: str
    reset: str
    settles: str
    passive: bool = False
    crossing_only: bool = False
    priority: int | None = None


def guard_names(guards: tuple[Guard, ...]) -> tuple[str, ...]:
    """The names of `guards`, in their order (the models' output order)."""
    return tuple(g.name for g in guards)


@dataclass(frozen=True)
class RunLayout:
    """What the loop allocates for a model's run.

    Parameters
    ----------
    x0 : numpy.ndarray
        Initial differential state.
    n_books : int
        Number of quadratures of the model's DAEs (the energy books).
    n_z, n_y : int
        Algebraic variables and signals (outputs before the guard rates) each sample keeps.
    densest_dt : float
        The densest output-grid spacing of the run (s), which sizes the recording.
    """

    x0: np.ndarray
    n_books: int
    n_z: int
    n_y: int
    densest_dt: float


class HybridRun:
    """The state of one run, owned by the loop: time, state, energy books, the recording,
    the events table with its chatter limit, the integrator counters and the wall clock.
    A model reads it (`HybridModel.run`) and changes `x` and `Q` only in its resets.

    Parameters
    ----------
    options : SimOptions
        Numerical settings (recording, chatter limit, step counting).
    duration : float
        Simulated time (s).
    layout : RunLayout
        The model's initial state and sample sizes.
    """

    def __init__(self, options: SimOptions, duration: float, layout: RunLayout):
        self.opt = options
        self.duration = duration
        self.t = 0.0                          # s
        self.x = np.array(layout.x0, float)   # differential state
        self.Q = np.zeros(layout.n_books)     # cumulative quadratures (J)
        self.recorder = Recorder.for_run(options, duration, layout.densest_dt, self.x.size,
                                         layout.n_z, layout.n_y, layout.n_books)
        self.events: list[Event] = []
        self.stance_events = 0
        self.started = time.perf_counter()
        # wall time (s) of the loop's parts besides the integrator calls the DAEs time, and
        # their counts: re-initialisation at every chunk start and the resets at events
        # (restarts), event location (its shots included), and the resets applied
        self.restart_s = 0.0
        self.location_s = 0.0
        self.chunks = 0
        self.resets = 0
        self.located = 0
        # per DAE driven (by id): the DAE and its counters (ScaledDAE.counters) when first
        # driven
        self._counters: dict[int, tuple[ev.ScaledDAE, tuple]] = {}
        self._rows: dict[int, np.ndarray] = {}

    def log(self, kind: str, q: np.ndarray, qdot: np.ndarray, in_stance: bool,
            info: dict) -> None:
        """Log an event of `kind` at the current time with state (q, qdot) and `info`;
        enforce the chatter limit (`in_stance`: the event counts against the stance's)."""
        self.events.append(Event(self.t, kind, q, qdot, info))
        limit = self.opt.max_events_per_stance
        if len(self.events) > 100 * limit:
            raise ChatteringError(f"more than {100 * limit} events in the run (100 × "
                                  "SimOptions.max_events_per_stance)")
        if in_stance:
            self.stance_events += 1
            if self.stance_events > limit:
                raise ChatteringError(f"chattering contact: more than {limit} events in one "
                                      "stance (SimOptions.max_events_per_stance)")

    def begin_stance(self) -> None:
        """Start counting the events of a new stance against the chatter limit."""
        self.stance_events = 0

    def drive(self, dae: ev.ScaledDAE) -> None:
        """Note that the loop integrates `dae` (its counters from now on count for the run)."""
        if id(dae) not in self._counters:
            dae.count_steps = self.opt.count_steps
            self._counters[id(dae)] = (dae, dae.counters())

    def guard_rows(self, dae: ev.ScaledDAE, guards: tuple[Guard, ...]) -> np.ndarray:
        """Output indices in `dae` of `guards`, in their order."""
        rows = self._rows.get(id(dae))
        if rows is None:
            rows = self._rows[id(dae)] = np.array([dae.index(g.name) for g in guards])
        return rows

    def stats(self) -> dict:
        """wall_time_s (s since the run began), integrator_calls, integrator_steps (None
        unless SimOptions.count_steps), record_every, and where the wall time went:
        time_split_s (s) and its counts, split_counts (`time_split`)."""
        wall = time.perf_counter() - self.started
        # the run's share of every DAE's counters: now minus when first driven
        calls, steps, shots, grid_s, shot_s = (
            sum(values) for values in zip(*(
                [now - then for now, then in zip(dae.counters(), start, strict=True)]
                for dae, start in self._counters.values()), strict=True)) \
            if self._counters else (0, 0, 0, 0.0, 0.0)
        split, counts = self.time_split(wall, grid_s, shot_s, shots)
        return {"wall_time_s": wall,
                "integrator_calls": calls,
                "integrator_steps": steps if self.opt.count_steps else None,
                "record_every": self.recorder.every,
                "time_split_s": split, "split_counts": counts}

    def time_split(self, wall: float, grid_s: float, shot_s: float,
                   shots: int) -> tuple[dict, dict]:
        """Where the run's `wall` seconds went, and how often each part ran.

        Returns
        -------
        (dict, dict)
            Seconds by part: 'integrator' (the chunks' integrator calls), 'restarts'
            (re-initialisation at every chunk start: consistent z, outputs; the resets at
            events), 'event_location' (locating the events, its shots included),
            'shots_integrator' (of that, the shots' integrator calls), 'recording'
            (adding and joining the samples), 'python' (the rest of the loop: guard scans,
            outputs on the grid, call set-up); and the counts 'chunks', 'resets',
            'events_located', 'shots', 'recorded_blocks'.
        """
        recording = self.recorder.seconds
        split = {"integrator": grid_s, "restarts": self.restart_s,
                 "event_location": self.location_s, "shots_integrator": shot_s,
                 "recording": recording,
                 "python": wall - grid_s - self.restart_s - self.location_s - recording}
        counts = {"chunks": self.chunks, "resets": self.resets,
                  "events_located": self.located, "shots": shots,
                  "recorded_blocks": len(self.recorder.blocks)}
        return split, counts


class HybridModel(ABC):
    """The mode protocol: a model's physics (its DAEs, guards and resets), without the
    loop's state.

    The loop creates a `HybridRun` (time `t` in s, differential state `x`, cumulative
    quadratures `Q`: the energy books, J; the recorder, the events, the statistics) and
    hands it to the model (`run`); the model reads `t`, `x`, `Q` from it and changes `x`
    and `Q` only in its resets. A model declares its guards (`guards`, output order) and
    implements the abstract methods; the others are hooks with defaults that models
    without that feature keep.

    Parameters
    ----------
    options : SimOptions
        Numerical settings (tolerances, grid spacing, event accuracy, chatter limit).
    duration : float
        Simulated time (s).
    layout : RunLayout
        The initial state and what each sample keeps.
    """

    #: the model's guards, in the order of their outputs (the same in every structure)
    guards: tuple[Guard, ...] = ()

    def __init__(self, options: SimOptions, duration: float, layout: RunLayout):
        self.opt = options
        self.duration = duration
        self.layout = layout
        self.run: HybridRun | None = None   # set by hybrid.run

    # -- the run's state
    @property
    def t(self) -> float:
        """The current time (s)."""
        return self.run.t

    @property
    def x(self) -> np.ndarray:
        """The current differential state."""
        return self.run.x

    @property
    def Q(self) -> np.ndarray:
        """The cumulative quadratures (energy books, J)."""
        return self.run.Q

    # -- services
    def add_event(self, kind: str, **info) -> None:
        """Log an event at the current time and state; enforce the chatter limit."""
        q, qdot = self.event_state()
        self.run.log(kind, q, qdot, self.in_stance(), info)

    def consistent_z(self, x: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Algebraic variables consistent with x at the time t (s) in the current structure."""
        return self.dae().consistent_z(x, p, t)

    def outputs_now(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, z, y) at the current time and state."""
        p = self.params(self.t)
        z = self.consistent_z(self.x, p, self.t)
        return p, z, self.dae().outputs(self.x, z, p, self.t)

    def on_guard(self, guard: Guard, y: np.ndarray) -> None:
        """Apply the reset the guard names, after it fell through 0 (outputs y there)."""
        getattr(self, guard.reset)(y)

    # -- the protocol: every model implements these
    @abstractmethod
    def dae(self) -> ev.ScaledDAE:
        """The DAE of the current structure."""

    @abstractmethod
    def params(self, t: float) -> np.ndarray:
        """The DAE parameter vector at time t (s)."""

    @abstractmethod
    def active_guards(self) -> np.ndarray:
        """Boolean mask over `guards`: the guards the current mode watches."""

    @abstractmethod
    def chunk_plan(self, y0: np.ndarray) -> tuple[float, float]:
        """(longest next chunk (s), output-grid spacing (s)); called once per chunk."""

    @abstractmethod
    def mode_code(self) -> int:
        """Code of the current mode for the recorder (results.MODE_CODE for the hoppers)."""

    @abstractmethod
    def mode_name(self) -> str:
        """Name of the current mode, for error messages."""

    @abstractmethod
    def event_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot) logged with an event."""

    @abstractmethod
    def result(self, status: str):
        """The result object from what was recorded so far."""

    # -- hooks: defaults for a model without that feature
    def on_start(self, y: np.ndarray) -> None:  # noqa: B027 (optional hook)
        """After the loop logged the 'start' event and recorded the initial state (outputs
        y): e.g. open the books, or apply a reset the initial state already calls for."""

    def time_events(self) -> list[tuple[float, str]]:
        """Scheduled events after t as (time (s), kind); the loop adds the run's end."""
        return []

    def on_time_event(self, kind: str) -> None:  # noqa: B027 (optional hook)
        """Fire the scheduled event `kind` at the current time."""

    def continues_after(self, changed: np.ndarray) -> bool:
        """After a passive event that changed the parameters at indices `changed`: whether
        the same chunk, re-evaluated with the new parameters, stays valid."""
        return False

    def track(self, X: np.ndarray, Y: np.ndarray) -> None:  # noqa: B027 (optional hook)
        """Running quantities between events from samples X, Y (by column)."""

    def in_stance(self) -> bool:
        """Whether an event now counts against the stance's chatter limit."""
        return False

    def finished(self) -> bool:
        """Whether the run stops before `duration` (the loop also stops at the end)."""
        return False

    def status(self) -> str:
        """The result's status at a regular end."""
        return "complete"


class InterruptFlag:
    """While a run is on (in the main thread), the first Ctrl-C (SIGINT; in a command's
    session, `monopod.stopping`, also SIGTERM) only sets `pending`, which the loop checks at
    every step, and puts back the previous handlers, so a second signal interrupts at once.
    Raising inside CasADi's calls instead could come back as a solver failure (a
    KeyboardInterrupt swallowed by IDAS's residual)."""

    def __init__(self) -> None:
        self.pending = False
        self.previous = {}

    def __enter__(self) -> InterruptFlag:
        if threading.current_thread() is threading.main_thread():
            signals = stopping.STOP_SIGNALS if stopping.in_session() else (signal.SIGINT,)
            for signum in signals:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self.previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.pending = True
        stopping.note(signum)
        self._restore()

    def _restore(self) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}

    def __exit__(self, *exc) -> None:
        self._restore()


PROGRESS: contextvars.ContextVar[Callable[[float, float], None] | None] = \
    contextvars.ContextVar("monopod_sim_progress", default=None)
"""The progress callback of the runs in this thread (`reporting_progress`), or None."""


@contextmanager
def reporting_progress(callback: Callable[[float, float], None]):
    """Call `callback(t, duration)` (s of simulated time) after every integrator chunk of
    every run started in this thread (a progress bar; other threads are not reported)."""
    token = PROGRESS.set(callback)
    try:
        yield
    finally:
        PROGRESS.reset(token)


def run(model: HybridModel):
    """Run a hybrid model to its end.

    Parameters
    ----------
    model : HybridModel
        The model, with its options, duration and layout (the initial state); the loop
        creates its `HybridRun`.

    Returns
    -------
    object
        `model.result(status)`: a SimResult or DropResult.

    Raises
    ------
    results.SimulationInterrupted
        Ctrl-C (or, in a command, SIGTERM): the run stopped at the next step; carries the
        partial result.
    KeyboardInterrupt
        In a command that already received a stop signal (`monopod.stopping`): no run starts.
    results.SimulationError
        The integrator failed, a contact chattered or the state left the model; carries
        the time, mode, state and the partial result.
    """
    state = HybridRun(model.opt, model.duration, model.layout)
    model.run = state
    stopping.check()   # a command already stopped starts no more work
    progress = PROGRESS.get()
    with InterruptFlag() as interrupt:
        try:
            _start(model)
            while state.t < state.duration - 1e-15 and not model.finished():
                if interrupt.pending:
                    raise KeyboardInterrupt
                _advance(model)
                if progress is not None:
                    progress(state.t, state.duration)
            model.add_event("end")
            return model.result(model.status())
        except SimulationError:
            raise
        except KeyboardInterrupt:
            _raise_stopped(model, SimulationInterrupted, "interrupted",
                           f"interrupted at t = {state.t:.6f} s", None)
        except RuntimeError as exc:   # CasADi's solver errors, chattering, unmodelled physics
            if interrupt.pending:     # a Ctrl-C that CasADi turned into a solver failure
                _raise_stopped(model, SimulationInterrupted, "interrupted",
                               f"interrupted at t = {state.t:.6f} s", exc)
            msg = str(exc).splitlines()[-1] if str(exc) else type(exc).__name__
            _raise_stopped(model, SimulationError, msg, f"error: {msg}", exc)


def _start(model: HybridModel) -> None:
    """Log the 'start' event, record the initial state and hand it to the model."""
    state = model.run
    _, z, y = model.outputs_now()
    model.add_event("start")
    state.recorder.add(state.t, state.x, z, y, state.Q, model.mode_code())
    model.on_start(y)


def _raise_stopped(model: HybridModel, error: type, message: str, status: str,
                   cause: BaseException | None) -> None:
    q, qdot = model.event_state()
    raise error(message, model.t, model.mode_name(), q, qdot, model.result(status)) from cause


def _advance(model: HybridModel) -> None:
    """One integrator chunk on the output grid, then every event in it in time order.
    Passive events do not restart the integrator: the scan goes on along the same chunk."""
    state = model.run
    started = time.perf_counter()
    dae = model.dae()
    p = model.params(state.t)
    z0 = model.consistent_z(state.x, p, state.t)
    y0 = dae.outputs(state.x, z0, p, state.t)
    t_event, kind = min([*model.time_events(), (state.duration, "end")])
    if t_event - state.t <= TIME_EVENT_TOLERANCE_S:
        state.t = t_event
        if kind != "end":
            model.on_time_event(kind)
        state.restart_s += time.perf_counter() - started
        return
    longest, dt = model.chunk_plan(y0)
    T = min(longest, t_event - state.t)
    at_event = T == t_event - state.t
    t0 = state.t
    state.drive(dae)
    state.chunks += 1
    state.restart_s += time.perf_counter() - started
    t_rel, X, Z, Q_chunk, Y = dae.chunk(state.x, z0, p, T, dt, t0)
    n_samples = X.shape[1]
    t_grid, Q_grid = t0 + t_rel, state.Q[:, None] + Q_chunk
    mode = model.mode_code()
    rows = _guard_rows(model, dae)
    anchor = ScanPoint(state.t, state.x, z0, state.Q.copy(), y0)
    start = 0
    while True:
        active = model.active_guards()
        k = ev.first_crossing(Y[rows, start:], anchor.y[rows], active)
        k = None if k is None else k + start
        upto = n_samples if k is None else k
        state.recorder.add_grid(t_grid[start:], X[:, start:], Z[:, start:], Y[:, start:],
                                Q_grid[:, start:], mode, upto - start)
        model.track(X[:, start:upto], Y[:, start:upto])
        if k is None:
            state.x, state.Q = X[:, -1].copy(), Q_grid[:, -1].copy()
            state.t = t_event if at_event else t0 + T
            if at_event and kind != "end":
                model.on_time_event(kind)
            return
        # an event inside (t_{k-1}, t_k]: shoot from the point before it
        started = time.perf_counter()
        t_a, found = ev.locate_in_chunk(
            dae, p, t_grid[start:], X[:, start:], Z[:, start:], k - start,
            (anchor.t, anchor.x, anchor.z, anchor.y), rows, active, state.opt.event_tol)
        state.location_s += time.perf_counter() - started
        state.located += 1
        Q_a = anchor.Q if k == start else Q_grid[:, k - 1]
        state.t = t_a + found.t
        state.x = found.x.copy()
        state.Q = Q_a + found.q
        model.track(found.x[:, None], found.y[:, None])
        state.recorder.add(state.t, state.x, found.z, found.y, state.Q, mode)
        started = time.perf_counter()
        located = model.guards[int(np.flatnonzero(rows == found.guard)[0])]
        guard = _most_urgent(model, dae, found.y, active, located)
        model.on_guard(guard, found.y)
        state.resets += 1
        if not guard.passive or model.dae() is not dae or model.finished():
            _fire_due_guards(model)
            state.restart_s += time.perf_counter() - started
            return
        p_new = model.params(state.t)
        changed = np.flatnonzero(p_new != p)
        state.restart_s += time.perf_counter() - started
        if changed.size and not model.continues_after(changed):
            return
        y = found.y
        if changed.size:   # the same dynamics, other guard levels (a crater edge)
            p = p_new
            y = dae.outputs(state.x, found.z, p, state.t)
            if _due(model, dae, y, model.active_guards()):   # a new level already passed
                _fire_due_guards(model)
                return
            Y = dae.outputs_grid(X, Z, p, t_grid)
        anchor = ScanPoint(state.t, state.x, found.z, state.Q.copy(), y)
        start = k


def _guard_rows(model: HybridModel, dae: ev.ScaledDAE) -> np.ndarray:
    """Output indices in `dae` of the model's guards, in their order."""
    return model.run.guard_rows(dae, model.guards)


def _due(model: HybridModel, dae: ev.ScaledDAE, y: np.ndarray,
         active: np.ndarray) -> list[Guard]:
    """Active guards at or past zero in outputs y and still falling, except the
    crossing-only ones. A guard that starts a mode at zero by construction (the SM's leg
    length at touchdown) sits there within rounding, moving up: it is leaving its event,
    not reaching it."""
    due = []
    for guard, row, on in zip(model.guards, _guard_rows(model, dae), active, strict=True):
        if not on or guard.crossing_only:
            continue
        value = y[row]
        rate_row = dae.rates.get(int(row))
        falling = value < 0.0 if rate_row is None else y[rate_row] < 0.0
        if value <= 0.0 and falling:
            due.append(guard)
    return due


def _rank(guards: list[Guard]) -> Guard:
    """The guard of the lowest priority rank; unranked ones after, the first of equals."""
    return min(guards, key=lambda g: math.inf if g.priority is None else g.priority)


def _most_urgent(model: HybridModel, dae: ev.ScaledDAE, y: np.ndarray, active: np.ndarray,
                 located: Guard) -> Guard:
    """The located guard, or a guard of higher priority that fell through zero at the
    same instant (within the event tolerance: it is at or past zero there too)."""
    return _rank([*_due(model, dae, y, active), located])


def _fire_due_guards(model: HybridModel) -> None:
    """After a reset, re-evaluate every guard of the new mode at the reset state, and fire
    at once, most urgent first, those already at or past zero (which no later sign change
    would reveal)."""
    for _ in range(MAX_RESETS_AT_ONE_INSTANT):
        if model.finished():
            return
        dae = model.dae()
        _, _, y = model.outputs_now()
        due = _due(model, dae, y, model.active_guards())
        if not due:
            return
        model.on_guard(_rank(due), y)
        model.run.resets += 1
    raise ChatteringError(f"more than {MAX_RESETS_AT_ONE_INSTANT} resets at "
                          f"t = {model.t} s without time advancing")
