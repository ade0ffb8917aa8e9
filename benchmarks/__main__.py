"""`python -m benchmarks [--repeats N] [NAME ...]` (`make bench` runs them all): run the
benchmark modules of this folder, or the ones named (sim, sweep, ocp, or a module's full
name).

Each module exposes `main(repeats)` and prints its own table; every ratio is the median of
`repeats` interleaved timed pairs with its min–max (benchmarks._pairs). sim_vs_scipy runs
last so that the final line of the output is its speed-up ratio (README, "Simulator and
speed"). Benchmarks are not tests: they measure, they do not assert.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

from benchmarks._pairs import repeats_option

LAST = "sim_vs_scipy"
ALIASES = {"sim": "sim_vs_scipy", "sweep": "sweep_scaling", "ocp": "ocp_solve"}


def main(argv: list[str]) -> int:
    """Run the named benchmark modules (all when none are named)."""
    here = Path(__file__).resolve().parent
    found = sorted(m.name for m in pkgutil.iter_modules([str(here)])
                   if not m.name.startswith("_"))
    parser = repeats_option(argparse.ArgumentParser(
        prog="python -m benchmarks", description="Speed ratios against baselines."))
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"benchmarks to run (default all): {', '.join(ALIASES)} or "
                             f"{', '.join(found)}")
    args = parser.parse_args(argv)
    names = [ALIASES.get(n, n) for n in args.names] or found
    unknown = [n for n in names if n not in found]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; valid: {list(ALIASES)} or {found}")
    names = [n for n in dict.fromkeys(names) if n != LAST] + ([LAST] if LAST in names else [])
    for name in names:
        print(f"== benchmarks.{name} (--repeats {args.repeats})", flush=True)
        importlib.import_module(f"benchmarks.{name}").main(repeats=args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
