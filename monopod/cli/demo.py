"""`monopod demo`: its options and what it runs."""
from __future__ import annotations

import argparse
from pathlib import Path

from monopod import studies
from monopod.cli.common import (
    output_path,
)

DEMO_PLOT = Path("runs/demo.png")
"""Where `monopod demo` saves its figure unless --plot says otherwise."""


def add_parser(sub) -> argparse.ArgumentParser:
    """The `demo` command and its options."""
    demo = sub.add_parser("demo", help="x-MP-II on the three Table-3 terrains (plot + table): "
                                       "the default robust x-MP-II beside the paper's",
                          formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    demo.add_argument("--plot", type=Path, default=DEMO_PLOT,
                      help="where to save the figure")
    return demo


def run(args: argparse.Namespace) -> int:
    """`monopod demo`: the x-MP-II variants on the three Table-3 terrains (studies.demo);
    prints a table and saves the figure to --plot.

    Returns 0."""
    if args.plot == DEMO_PLOT:
        DEMO_PLOT.parent.mkdir(parents=True, exist_ok=True)   # the default's own folder
    output_path(args.plot, (".png",), "--plot")
    studies.demo(args.plot)
    return 0
