"""What the benchmarks share: the number of timed pairs and how a set of pair ratios is
summarised and printed.

A ratio (baseline time / candidate time) is measured as `repeats` interleaved pairs:
baseline, candidate, baseline, candidate, ..., every side warmed up before the first, so
that a change of the machine's load hits both sides of a pair alike. It is reported as the
median of the pair ratios and their spread (min–max).
"""
from __future__ import annotations

import argparse
import statistics

REPEATS = 3
"""Timed pairs per ratio (`--repeats`)."""


def summary(values: list[float]) -> tuple[float, float, float]:
    """(median, min, max) of `values`."""
    return statistics.median(values), min(values), max(values)


def describe(values: list[float], fmt: str = ".2f", unit: str = "") -> str:
    """'X (median of n interleaved pairs, min–max A–B)' for a list of pair ratios."""
    median, lo, hi = summary(values)
    return (f"{median:{fmt}}{unit} (median of {len(values)} interleaved pairs, min–max "
            f"{lo:{fmt}}–{hi:{fmt}}{unit})")


def repeats_option(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add `--repeats N` (timed pairs per ratio, default REPEATS) to `parser`."""
    def at_least_one(text: str) -> int:
        n = int(text)
        if n < 1:
            raise argparse.ArgumentTypeError(f"--repeats must be >= 1, got {n}")
        return n
    parser.add_argument("--repeats", type=at_least_one, default=REPEATS, metavar="N",
                        help=f"timed pairs per ratio (default {REPEATS}); the median and "
                             "the min–max of the pair ratios are printed")
    return parser


def standalone(main, description: str) -> None:
    """Run a benchmark module's main(repeats) from its own command line
    (`python -m benchmarks.<name> [--repeats N]`)."""
    args = repeats_option(argparse.ArgumentParser(description=description)).parse_args()
    main(repeats=args.repeats)
