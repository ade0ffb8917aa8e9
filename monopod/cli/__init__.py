r"""The `monopod` command line: simulate, animate, reproduce, demo, optimize, sweep.

    monopod simulate --controller xmp2_robust --terrain soft --h-des 0.33 --xdot-des 0.8 \
                     --duration 5 --out run.npz --plot run.png --json gaits.json
    monopod animate run.npz --out run.gif --from 1 --to 2 --follow
    monopod simulate --terrain kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2
    monopod reproduce fig10 fig12
    monopod demo
    monopod optimize --terrain soft --objective effort --out stride.npz --plot stride.png
    monopod compare --terrain soft --h-des 0.33 --xdot-des 0.8 --json compare.json
    monopod sweep study.toml --out runs/study --workers 2
    monopod sweep plot runs/study --x xdot_des --y kg --metric speed_error_mps
    monopod stability --controller xmp2_robust --terrain soft --h-des 0.33 --xdot-des 0.8

The controller choices and their descriptions come from the registry
`monopod.controllers.CONTROLLERS`. matplotlib is imported only by the handlers that draw,
so `--help` does not pay for it.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys

from monopod import stopping
from monopod.cli import (
    animate,
    compare,
    demo,
    optimize,
    reproduce,
    simulate,
    stability,
    sweep,
)
from monopod.cli.common import (
    EXIT_HELP,
    ExitCode,
    HelpFormatter,
    integrator_default,
    integrator_option,
    stopped_status,
    wrap,
)
from monopod.params import parse_terrain
from monopod.results import SimulationError, SimulationInterrupted
from monopod.version import __version__

__all__ = ["ExitCode", "build_parser", "main", "parse_terrain"]

COMMANDS = {"simulate": simulate, "animate": animate, "reproduce": reproduce, "demo": demo,
            "optimize": optimize, "compare": compare, "stability": stability}
"""The commands in the order `monopod --help` lists them (sweep after them: its exit
statuses are its own)."""


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (the help texts are the user's documentation)."""
    parser = argparse.ArgumentParser(
        prog="monopod",
        description="Monopod hopping on compliant terrains (Vasilopoulos et al., RAS 2018): "
                    "hybrid simulation, the paper's controllers, reproductions and "
                    "optimal control.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS.values():
        module.add_parser(sub)
    for command in sub.choices.values():
        command.epilog = (command.epilog + "\n\n" if command.epilog else "") + wrap(EXIT_HELP)
        command.formatter_class = HelpFormatter
    parser.epilog = wrap(EXIT_HELP)
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    sweep.add_parser(sub)
    for name in SIMULATING:
        integrator_option(sub.choices[name])
    return parser


SIMULATING = ("simulate", "reproduce", "demo", "optimize", "compare", "stability", "sweep")
"""The commands that run the simulator: each takes --integrator."""


HANDLERS = {**{name: module.run for name, module in COMMANDS.items()},
            "sweep": sweep.run, "sweep plot": sweep.run_plot}


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit status (ExitCode). SIGINT and SIGTERM stop it in
    order (`monopod.stopping`): the status is then INTERRUPTED (130) or TERMINATED (143).
    Called without `argv` (as the program), a signal after the command ended is ignored
    until the process exits; with `argv`, the previous handlers are put back."""
    as_program = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    command = " ".join(argv[:2] if argv[:2] == ["sweep", "plot"] else argv[:1])
    with stopping.session(restore=not as_program):
        try:
            if argv[:2] == ["sweep", "plot"]:
                args = sweep.build_plot_parser().parse_args(argv[2:])
                args.command = "sweep plot"
            else:
                args = build_parser().parse_args(argv)
            status = _run(args)
            if status not in (ExitCode.INTERRUPTED, ExitCode.TERMINATED):
                stopping.check()   # a stop the handler's KeyboardInterrupt did not carry out
        except KeyboardInterrupt:
            print(f"monopod {command}: interrupted", file=sys.stderr)
            status = stopped_status()
    if as_program and status in (ExitCode.INTERRUPTED, ExitCode.TERMINATED):
        leave(status)
    return status


def leave(status: int) -> None:
    """End the process at once with `status` after a stop signal, its outputs already
    written (every writer here closes its files before the command returns): the logs and
    the standard streams are flushed, the interpreter's finalization is skipped. CasADi
    objects of an interrupted simulation may still write through CasADi's Python logger
    while the interpreter finalizes, without the GIL, which aborts the process (SIGABRT,
    exit -6: seen once in the suite's test that stops many commands at once)."""
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    os._exit(int(status))


def _run(args: argparse.Namespace) -> int:
    """The command's status, its errors turned into their exit statuses."""
    try:
        with integrator_default(getattr(args, "integrator", None)):
            return HANDLERS[args.command](args)
    except SimulationInterrupted as exc:
        print(f"monopod {args.command}: interrupted at t = {exc.t:.6f} s", file=sys.stderr)
        return stopped_status()
    except Exception as exc:
        if stopping.stopping():   # a stop signal that a library turned into its own error
            raise KeyboardInterrupt from exc
        if isinstance(exc, ValueError):
            print(f"monopod {args.command}: error: {exc}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        if isinstance(exc, OSError):
            print(f"monopod {args.command}: error: cannot write: {exc}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        if isinstance(exc, SimulationError):
            print(f"monopod {args.command}: simulator stopped: {exc}", file=sys.stderr)
            return ExitCode.SIMULATOR_STOPPED
        raise
