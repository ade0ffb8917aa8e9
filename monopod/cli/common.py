"""What every command of the command line shares: the exit codes and their help text,
argument types, the help formatter, output-path checks. The default controller is
monopod.controllers.DEFAULT_CONTROLLER (the sweep's studies use it too)."""
from __future__ import annotations

import argparse
import enum
import math
import os
import signal
import tempfile
import textwrap
from contextlib import contextmanager
from pathlib import Path

from monopod import params, stopping
from monopod.controllers import CONTROLLERS
from monopod.ocp.stride import GUESSES
from monopod.params import parse_terrain


class ExitCode(enum.IntEnum):
    """The exit status of every command; `EXIT_MEANINGS` says what each means (the README's
    and every --help's exit-status text are made from it)."""

    OK = 0
    FELL = 1
    BAD_INPUT = 2
    SIMULATOR_STOPPED = 3
    OPTIMISATION_FAILED = 4
    INTERRUPTED = 130
    TERMINATED = 143


EXIT_MEANINGS = {
    ExitCode.OK: "success",
    ExitCode.FELL: "the robot fell",
    ExitCode.BAD_INPUT: "bad input or an unusable output path (checked before the run)",
    ExitCode.SIMULATOR_STOPPED: "the simulator stopped (integrator failure, tensile release or "
                                "other unmodelled physics, chattering contact)",
    ExitCode.OPTIMISATION_FAILED: "the optimisation failed",
    ExitCode.INTERRUPTED: "interrupted (Ctrl-C, SIGINT): stopped at once, no further work; "
                          "what was written says \"complete\": false and where it stopped",
    ExitCode.TERMINATED: "terminated (SIGTERM): stopped as for Ctrl-C",
}
EXIT_HELP = "exit status: " + "; ".join(f"{int(code)} {text}"
                                        for code, text in EXIT_MEANINGS.items()) + "."
"""The exit-status paragraph of every command's --help."""


def custom_terrain_help() -> str:
    """The custom-terrain keys with units and defaults (from params.MODERATE)."""
    m = params.MODERATE
    return ("A custom terrain is comma-separated key=value pairs, e.g. "
            "'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'. Keys: "
            "kg (or k_g): ground stiffness k_g of (18) in N/m^n, required; "
            f"mu_s: static friction coefficient (-), default {m.mu_s:g}; "
            f"mu_c: Coulomb friction coefficient (-, <= mu_s), default {m.mu_c:g}; "
            f"c_a: damping factor of (17) in s/m (b_g = 1.5 c_a k_g), default {m.c_a:g}; "
            f"n: force exponent of (18) (-, >= 1), default {m.n:g}; "
            "max_lambda: largest ratio λ_r of (19)-(20) (-, >= 1): permanent deformation as in "
            "Fig. 12, a(i) = max_lambda − 1 and β(i) = 1 in (20), so λ_r rises towards "
            "max_lambda with every impact on the same spot and the ground keeps a crater; "
            "default 1 (no permanent deformation, plain Hunt-Crossley). The friction and "
            "damping defaults are those of Table 3's moderate ground.")


def terrain_arg(text: str):
    """--terrain: a Table-3 name or custom key=value pairs (params.parse_terrain)."""
    try:
        return parse_terrain(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def guess_arg(text: str) -> str:
    """--guess: a name of monopod.ocp.GUESSES or an existing .npz file."""
    if text in GUESSES:
        return text
    if not (text.endswith(".npz") and Path(text).is_file()):
        raise argparse.ArgumentTypeError(f"{text!r} is neither {', '.join(GUESSES)} nor an "
                                         "existing .npz file (saved with --out)")
    return text


def positive_number(text: str) -> float:
    """A finite number > 0 (heights, durations, speeds of animation)."""
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


def positive_integer(text: str) -> int:
    """An integer >= 1 (iteration budgets)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} must be >= 1")
    return value


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Option defaults shown (unless None: the help says what happens then), description
    and epilog kept as written."""

    def _get_help_string(self, action):
        if action.default is None:
            return action.help
        return super()._get_help_string(action)


def wrap(text: str, width: int = 88) -> str:
    """`text` wrapped to `width` columns (help texts)."""
    return "\n".join(textwrap.wrap(text, width))


def controller_options(args: argparse.Namespace) -> dict[str, float]:
    """--gamma-td and --stance-torque as controller options, for the controllers whose
    registry entry accepts them (pd: both; raibert: --stance-torque)."""
    options = {}
    for option, value in (("gamma_td", args.gamma_td), ("stance_torque", args.stance_torque)):
        if value is None:
            continue
        if option not in CONTROLLERS[args.controller].options:
            takers = " or ".join(n for n, e in CONTROLLERS.items() if option in e.options)
            raise ValueError(f"--{option.replace('_', '-')} is for --controller {takers}, "
                             f"not {args.controller}")
        options[option] = value
    return options


def output_path(path: Path | None, suffixes: tuple[str, ...], option: str) -> Path | None:
    """Check an output file before anything runs: the documented extension (never replaced
    by another), not a directory, in an existing folder that can be written.

    Parameters
    ----------
    path : Path or None
        The file asked for (None: nothing to check).
    suffixes : tuple of str
        The extensions the option documents (e.g. ``(".npz",)``).
    option : str
        The option's name, for the message.

    Returns
    -------
    Path or None
        `path`, unchanged.

    Raises
    ------
    ValueError
        Naming the option, the path and what is wrong (exit status 2).
    """
    if path is None:
        return None
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a directory; give a file ending in "
                         f"{' or '.join(suffixes)}")
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"{option} {path}: must end in {' or '.join(suffixes)}")
    folder = path.parent
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{option} {path}: {folder} is a file, not a folder")
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: the folder {folder} does not exist")
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{option} {path}: cannot be written (permissions)")
    _check_writable(folder, f"{option} {path}")
    return path


def output_folder(path: Path, option: str) -> Path:
    """Check an output folder before anything runs: a folder (not a file), or a new one in
    an existing folder, that can be written.

    Parameters
    ----------
    path : Path
        The folder asked for.
    option : str
        The option's name, for the message.

    Returns
    -------
    Path
        `path`, unchanged.

    Raises
    ------
    ValueError
        Naming the option, the path and what is wrong (exit status 2).
    """
    if path.exists():
        if not path.is_dir():
            raise ValueError(f"{option} {path}: is a file, not a folder; give a folder")
        _check_writable(path, f"{option} {path}")
        return path
    parent = path.parent
    if not parent.is_dir():
        raise ValueError(f"{option} {path}: "
                         + (f"{parent} is a file, not a folder" if parent.exists()
                            else f"the folder {parent} does not exist"))
    _check_writable(parent, f"{option} {path}")
    return path


def _check_writable(folder: Path, what: str) -> None:
    """ValueError naming `what` and `folder` unless a file can be made in `folder` (tried:
    permissions alone do not tell, e.g. under /proc, or for root)."""
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{what}: the folder {folder} cannot be written (permissions)")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ValueError(f"{what}: the folder {folder} cannot be written "
                         f"({exc.strerror or exc})") from None


def stopped_status() -> ExitCode:
    """The exit status of a command stopped by a signal: TERMINATED for SIGTERM, else
    INTERRUPTED."""
    signum = stopping.received()
    return ExitCode.TERMINATED if signum == signal.SIGTERM else ExitCode.INTERRUPTED


def exit_status(result, fell: bool) -> int:
    """The exit status of a finished, fallen, stopped or interrupted run (ExitCode)."""
    if result is not None and result.status.startswith("interrupted"):
        return stopped_status()
    if fell:
        return ExitCode.FELL
    if result is None or result.status.startswith("error"):
        return ExitCode.SIMULATOR_STOPPED
    return ExitCode.OK


def exit_code_table() -> str:
    """The README's "Exit codes" table, made from ExitCode and EXIT_MEANINGS (a test keeps
    README.md equal to it).

    Returns
    -------
    str
        A Markdown table, one row per ExitCode: the status, its name, what it means.
    """
    rows = ["| status | `ExitCode` | meaning |", "|---|---|---|"]
    rows += [f"| {int(code)} | `{code.name}` | {EXIT_MEANINGS[code]} |" for code in ExitCode]
    return "\n".join(rows) + "\n"


def integrator_option(parser: argparse.ArgumentParser) -> None:
    """Add `--integrator {idas,cvodes}` (SimOptions.solver of every run the command makes)."""
    from monopod.sim.events import SOLVERS
    parser.add_argument("--integrator", choices=SOLVERS, default=None,
                        help="the simulator's integrator for every run: idas (the default: "
                             "BDF on the implicit DAE) or cvodes (Adams on its explicit ODE "
                             "form; faster on hopping runs: the simulation guide, "
                             "\"Choosing the integrator\")")


@contextmanager
def integrator_default(integrator: str | None):
    """While the command runs, SimOptions' default solver is `integrator` (None: unchanged),
    through $MONOPOD_INTEGRATOR, which the sweep workers it starts inherit; restored after."""
    from monopod.sim.options import INTEGRATOR_ENV
    if integrator is None:
        yield
        return
    previous = os.environ.get(INTEGRATOR_ENV)
    os.environ[INTEGRATOR_ENV] = integrator
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(INTEGRATOR_ENV, None)
        else:
            os.environ[INTEGRATOR_ENV] = previous

