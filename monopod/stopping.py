"""Orderly stops on SIGINT (Ctrl-C) and SIGTERM.

A command of the command line runs inside `session()`: the first SIGINT or SIGTERM is
remembered (`received`) and stops the command in order, never half-way through a library
call. Outside a simulation it raises KeyboardInterrupt, as Python's own Ctrl-C does; inside
one, the hybrid loop's `InterruptFlag` only sets a flag that the loop checks at its next
step (raising inside CasADi's calls could come back as a solver failure), and the run ends
as `SimulationInterrupted` with its partial result. Once a signal was received, nothing
starts more work: a simulation about to start raises KeyboardInterrupt at once, an IPOPT
solve does not start and one that returned does not count (`check`). After `finish()` (the
work is done, the last outputs are being written) a signal no longer stops the command.

Python drops an exception raised where it cannot propagate (a weakref callback, a
finalizer: "Exception ignored in ..."); a KeyboardInterrupt of a noted signal lost there is
not reported (`sys.unraisablehook`), and `check` raises it again at the next place where
work would start, or the command line ends the command as stopped (`stopping`).

Outside a session (monopod used from Python) SIGTERM keeps its default action and each
simulation handles Ctrl-C on its own, as before.
"""
from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a command in order."""

_received: int | None = None
_in_session = False
_finished = False


def received() -> int | None:
    """The first stop signal received in the current session (signal number), else None."""
    return _received


def in_session() -> bool:
    """Whether a command's session (`session()`) is on."""
    return _in_session


def note(signum: int) -> None:
    """Remember a stop signal (the first one counts)."""
    global _received
    if _received is None:
        _received = signum


def stopping() -> bool:
    """Whether a session is on, received a stop signal and has not finished its work."""
    return _in_session and _received is not None and not _finished


def check() -> None:
    """Raise KeyboardInterrupt when `stopping()`: called where more work would start."""
    if stopping():
        raise KeyboardInterrupt


def finish() -> None:
    """The command's work is done: from now on a signal no longer stops it (its last
    outputs are being written, then it exits)."""
    global _finished
    _finished = True


def exit_status(signum: int | None) -> int:
    """The shell's status of a command stopped by `signum`: 128 + its number (130 for SIGINT,
    143 for SIGTERM)."""
    return 128 + int(signal.SIGINT if signum is None else signum)


def _handle(signum, frame) -> None:
    if _finished:
        return
    note(signum)
    raise KeyboardInterrupt


def _quiet_lost_stop(report):
    """An unraisable hook that drops the report of a KeyboardInterrupt once a stop signal
    is noted (the stop is not lost: `stopping()` still says so) and passes on the rest."""
    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and _received is not None:
            return
        report(unraisable)
    return hook


@contextmanager
def session(*, restore: bool = True):
    """Run a command: SIGINT and SIGTERM (unless ignored, as for a command started in the
    background) note the signal and raise KeyboardInterrupt; the previous handlers are put
    back at the end, unless `restore` is False (the process exits after the command: a
    signal then, its status already decided, is ignored). In the main thread only
    (elsewhere: no handlers); the unraisable hook there stays quiet on a lost stop
    (module docstring)."""
    global _received, _in_session, _finished
    _received, _in_session, _finished = None, True, False
    previous = {}
    unraisable = sys.unraisablehook
    if threading.current_thread() is threading.main_thread():
        for signum in STOP_SIGNALS:
            if signal.getsignal(signum) is not signal.SIG_IGN:
                previous[signum] = signal.signal(signum, _handle)
        sys.unraisablehook = _quiet_lost_stop(unraisable)
    try:
        yield
    finally:
        if restore:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            sys.unraisablehook = unraisable
            _in_session = False
        else:   # ignored at the C level: Python's exit would put SIG_DFL back otherwise
            _finished = True
            for signum in previous:
                signal.signal(signum, signal.SIG_IGN)
