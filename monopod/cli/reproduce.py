"""`monopod reproduce`: its options and what it runs."""
from __future__ import annotations

import argparse
from pathlib import Path

from monopod.cli.common import output_folder
from monopod.reproduce import runner


def add_parser(sub) -> argparse.ArgumentParser:
    """The `reproduce` command and its options."""
    rep = sub.add_parser("reproduce", help="reproduce the paper's figures into reproduction/",
                         description="Run the named reproductions (all when none is named) "
                                     "and update reproduction/summary.json and REPORT.md. "
                                     f"Figures: {', '.join(runner.FIGURES)}.")
    rep.add_argument("figs", nargs="*", metavar="FIG",
                     help=f"one or more of {', '.join(runner.FIGURES)} (default: all)")
    rep.add_argument("--out", type=Path, default=None,
                     help="output folder (default: the source tree's reproduction/, or "
                          "./reproduction for an installed wheel)")
    return rep


def run(args: argparse.Namespace) -> int:
    """`monopod reproduce`: rerun the paper's figures and tables given (all by default)
    into the reproduction folder (--out).

    Returns 0; an --out that is a file, has no parent folder or cannot be written is a
    ValueError (exit status 2)."""
    out = output_folder(args.out or runner.REPRODUCTION_DIR, "--out")
    runner.run(args.figs, out)
    return 0
