"""Stopped means stopped: every command, run as a terminal runs it (SIGINT's default action),
stopped by SIGINT at five moments exits 130 (or 0 when it truly finished first) and by
SIGTERM exits 143; what it leaves never claims to be complete when it was stopped.

The moments are counted from the start of the process: at 0.5 s the command is still
importing or checking its input, later it is in its simulations, solves or sweep. Each
command's runs (five SIGINTs, one SIGTERM) go in parallel, so the moments land at various
stages of a slower run; one quick case per signal is in the fast tier."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MOMENTS_S = (0.5, 1.0, 2.0, 3.0, 5.0)
"""When SIGINT is sent (s after the start)."""
SIGTERM_MOMENT_S = 2.0
WAIT_S = 60.0
"""How long a stopped command may take to exit (s): it stops at its next step."""

STUDY_TOML = """
[study]
name = "stopped"
kind = "simulate"
duration = 8.0

[fixed]
controller = "xmp2_robust"
xdot_des = 0.6

[grid]
kg = [1e5, 2e5, 4e5]
h_des = [0.32, 0.33, 0.34, 0.35]
"""
HARD_TERRAIN = "kg=100000,mu_s=0.5,mu_c=0.4,max_lambda=2.5"
"""A ground where no stride is found at 0.34 m and 0.6 m/s: optimize runs its routes for
about 20 s."""


def _read_json(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def check_simulate(out: Path, code: int, text: str) -> None:
    document = _read_json(out / "run.json")
    if code == 0:
        assert document["complete"] is True and document["stage"] is None, text
    elif document is not None:   # stopped in the simulation: the partial result, marked
        assert document["complete"] is False, text
        assert document["stage"]["t_s"] < document["stage"]["duration_s"], text
        assert document["verdict"]["outcome"] == "interrupted", text


def check_sweep(out: Path, code: int, text: str) -> None:
    meta = _read_json(out / "sweep" / "sweep.json")
    if meta is None:
        assert code != 0, text
        return
    if code == 0:
        assert meta["complete"] is True and meta["points_done"] == meta["points"], text
    else:
        assert meta["complete"] == (meta["points_done"] == meta["points"]), text


def check_optimize(out: Path, code: int, text: str) -> None:
    assert not (out / "stride.npz").exists(), text     # no solve finished: no stride file
    assert "Maximum_WallTime_Exceeded" not in text and "FAILED" not in text, text
    assert "every route failed" not in text, text


def check_stability(out: Path, code: int, text: str) -> None:
    document = _read_json(out / "stability.json")
    if code == 0:
        assert document["complete"] is True, text
    else:
        assert document is None, text


def check_reproduce(out: Path, code: int, text: str) -> None:
    summary = _read_json(out / "reproduction" / "summary.json")
    if code == 0:
        assert summary["complete"] is True and "stage" not in summary, text
        assert {"fig4", "fig6", "fig7"} <= set(summary), text
    elif summary is not None:
        assert summary["complete"] is False, text
        stage = summary["stage"]
        assert stage["interrupted_in"] in ("fig4", "fig6", "fig7"), text
        assert stage["interrupted_in"] not in stage["done"], text
        assert set(stage["done"]) <= set(summary), text


def check_demo(out: Path, code: int, text: str) -> None:
    if code != 0:   # no table row, no figure: a cut run is no result
        assert "figure:" not in text and "apex err mm" not in text, text
        assert "xmp2_robust     stiff" not in text, text


def check_animate(out: Path, code: int, text: str) -> None:
    if code == 0:
        assert "wrote" in text, text


def check_verify(out: Path, code: int, text: str) -> None:
    if code != 0:
        assert "interrupted" in text, text


def command(name: str, out: Path) -> list[str]:
    """The argument list of a quick run of `name` writing into `out`."""
    cli = [sys.executable, "-m", "monopod.cli"]
    if name == "simulate":
        return [*cli, "simulate", "--duration", "300", "--record", "events",
                "--json", str(out / "run.json")]
    if name == "sweep":
        (out / "study.toml").write_text(STUDY_TOML)
        return [*cli, "sweep", str(out / "study.toml"), "--out", str(out / "sweep"),
                "--workers", "1"]
    if name == "optimize":
        return [*cli, "optimize", "--terrain", HARD_TERRAIN, "--h-des", "0.34",
                "--xdot-des", "0.6", "--out", str(out / "stride.npz")]
    if name == "stability":
        return [*cli, "stability", "--json", str(out / "stability.json")]
    if name == "reproduce":
        return [*cli, "reproduce", "fig4", "fig6", "fig7", "--out", str(out / "reproduction")]
    if name == "demo":
        return [*cli, "demo", "--plot", str(out / "demo.png")]
    if name == "animate":
        return [*cli, "animate", str(out.parent / "run.npz"), "--out", str(out / "run.gif")]
    if name == "verify":
        return [sys.executable, "-m", "derive", "verify"]
    raise KeyError(name)


CHECKS = {"simulate": check_simulate, "sweep": check_sweep, "optimize": check_optimize,
          "stability": check_stability, "reproduce": check_reproduce, "demo": check_demo,
          "animate": check_animate, "verify": check_verify}


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory) -> Path:
    """A short saved run for `monopod animate`."""
    folder = tmp_path_factory.mktemp("signals")
    subprocess.run([sys.executable, "-m", "monopod.cli", "simulate", "--duration", "1.5",
                    "--out", str(folder / "run.npz")], check=True, cwd=ROOT,
                   capture_output=True)
    return folder


def start(argv: list[str], log: Path) -> subprocess.Popen:
    """Start a command as a terminal's foreground command has it: SIGINT's default action,
    even when this suite runs where SIGINT is inherited ignored (a background job)."""
    with log.open("w") as sink:
        return subprocess.Popen(argv, stdout=sink, stderr=subprocess.STDOUT, cwd=ROOT,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def stop_at(name: str, folder: Path, signals: list[tuple[float, int]]) -> list:
    """Run `name` once per (moment, signal), all at once, and send each run its signal at
    its moment (s after its start); (moment, signal, exit code, output, folder) per run."""
    runs = []
    for k, (moment, signum) in enumerate(signals):
        out = folder / f"{name}-{k}"
        out.mkdir()
        log = out / "log.txt"
        runs.append((moment, signum, start(command(name, out), log), time.monotonic(), out,
                     log))
    for moment, signum, proc, started, _, _ in sorted(runs, key=lambda r: r[0]):
        time.sleep(max(0.0, started + moment - time.monotonic()))
        if proc.poll() is None:
            proc.send_signal(signum)
    return [(moment, signum, proc.wait(timeout=WAIT_S), log.read_text(), out)
            for moment, signum, proc, _, out, log in runs]


STOPPED = {signal.SIGINT: 130, signal.SIGTERM: 143}
"""The exit status of a command stopped by each signal."""


def check_runs(name: str, runs: list) -> None:
    """Each run exited 0 or with its signal's status and left what CHECKS[name] asks. A
    signal that comes while Python still imports the package, before the command line is
    loaded, ends the process by its default action (KeyboardInterrupt at an import, or
    SIGTERM's): the shell then reports the same 128 + n, and nothing was written."""
    for moment, signum, code, text, out in runs:
        where = f"{name}, {signal.Signals(signum).name} at {moment} s: exit {code}\n{text}"
        if code == -signum:
            assert "in main\n" not in text and "in run_stoppable\n" not in text, where
        else:
            assert code in (0, STOPPED[signum]), where
            assert "Traceback" not in text, where
        CHECKS[name](out, code, text)


LONG_COMMANDS = ("simulate", "optimize", "verify")
"""Commands that take longer than the last moment: every run is stopped. (Not the sweep: a
Ctrl-C while its local cluster's workers start, with SIGINT ignored so that they inherit
it, is not seen; the sweep then finishes and says complete.)"""


@pytest.mark.slow
@pytest.mark.parametrize("name", tuple(CHECKS))
def test_a_stopped_command_exits_130_or_143_and_leaves_nothing_claiming_complete(
        name, saved_run):
    runs = stop_at(name, saved_run, [(m, signal.SIGINT) for m in MOMENTS_S]
                   + [(SIGTERM_MOMENT_S, signal.SIGTERM)])
    check_runs(name, runs)
    if name in LONG_COMMANDS:
        assert all(code != 0 for _, _, code, _, _ in runs), runs


QUICK_MOMENTS_S = (2.0, 5.0, 10.0)
"""When the fast tier's signal is sent (s after the start): the next moment is tried only
when the signal came while Python was still importing (a loaded machine), which ends the
process by the signal's default action before the command could answer it."""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stopped_simulation_exits_with_its_signal_and_marks_its_json(tmp_path, signum):
    for attempt, moment in enumerate(QUICK_MOMENTS_S):
        folder = tmp_path / f"attempt-{attempt}"
        folder.mkdir()
        runs = stop_at("simulate", folder, [(moment, signum)])
        check_runs("simulate", runs)
        _, _, code, text, out = runs[0]
        if code != -signum:
            break
    assert code == STOPPED[signum], text
    assert _read_json(out / "run.json")["complete"] is False, text


def test_the_stopped_status_is_128_plus_the_signal():
    from monopod import stopping
    from monopod.cli.common import ExitCode

    assert stopping.exit_status(signal.SIGINT) == ExitCode.INTERRUPTED == 130
    assert stopping.exit_status(signal.SIGTERM) == ExitCode.TERMINATED == 143


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_after_the_command_ended_is_ignored_to_the_exit(signum):
    """After a program's session (restore=False) its status is decided: a signal then is
    ignored, and what the command wrote stands. Ignored at the C level (SIG_IGN): Python's
    exit puts SIG_DFL back in place of a Python handler, and a Ctrl-C in that window killed
    a `monopod reproduce` that had written its complete summary (exit -2)."""
    script = ("import os, signal\n"
              "from monopod import stopping\n"
              "with stopping.session(restore=False):\n"
              "    pass\n"
              f"print(signal.getsignal({int(signum)}) is signal.SIG_IGN)\n"
              f"os.kill(os.getpid(), {int(signum)})\n"
              "print('alive')\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=WAIT_S,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert (proc.returncode, proc.stdout) == (0, "True\nalive\n"), proc.stderr


def test_a_stop_lost_in_an_ignored_exception_is_quiet_and_still_stops():
    """A SIGINT whose KeyboardInterrupt Python drops (raised in a weakref callback, as in
    importlib's module locks: "Exception ignored in ...") is noted, reported by no
    traceback, and `check` raises it at the next place where work would start."""
    script = ("import os, signal, weakref\n"
              "from monopod import stopping\n"
              "class Lock: pass\n"
              "def callback(ref):\n"
              "    os.kill(os.getpid(), signal.SIGINT)\n"
              "    sum(range(100000))   # the handler runs here, inside the callback\n"
              "with stopping.session():\n"
              "    lock = Lock()\n"
              "    ref = weakref.ref(lock, callback)\n"
              "    del lock\n"
              "    print('noted', stopping.received() == signal.SIGINT)\n"
              "    try:\n"
              "        stopping.check()\n"
              "    except KeyboardInterrupt:\n"
              "        print('stopped')\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=WAIT_S,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "noted True\nstopped\n", "")


def test_a_command_whose_stop_was_lost_exits_as_stopped(monkeypatch, capsys):
    """A command that returns although a stop signal was noted during it (its
    KeyboardInterrupt dropped by Python) exits as stopped, not 0."""
    from monopod import cli, stopping
    from monopod.cli.common import ExitCode

    def lost_stop(args):
        stopping.note(signal.SIGINT)
        return 0

    monkeypatch.setitem(cli.HANDLERS, "demo", lost_stop)
    assert cli.main(["demo"]) == ExitCode.INTERRUPTED
    assert "monopod demo: interrupted" in capsys.readouterr().err


def test_a_command_that_reported_its_stop_is_not_reported_twice(monkeypatch, capsys):
    from monopod import cli, stopping
    from monopod.cli.common import ExitCode

    def reported_stop(args):
        stopping.note(signal.SIGINT)
        print("monopod demo: interrupted at t = 1.000000 s", file=sys.stderr)
        return ExitCode.INTERRUPTED

    monkeypatch.setitem(cli.HANDLERS, "demo", reported_stop)
    assert cli.main(["demo"]) == ExitCode.INTERRUPTED
    assert capsys.readouterr().err.count("interrupted") == 1
