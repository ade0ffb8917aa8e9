"""`monopod reproduce`: its options and what it runs."""
from __future__ import annotations

import argparse
from pathlib import Path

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

    Returns 0; an --out that is a file or has no parent folder is a ValueError (exit
    status 2)."""
    out = args.out or runner.REPRODUCTION_DIR
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file; give a folder")
    if not out.exists() and not out.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {out.parent} does not exist")
    runner.run(args.figs, out)
    return 0
