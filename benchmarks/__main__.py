"""`python -m benchmarks` (= `make bench`): run every benchmark module in this folder.

Each module exposes `main()` and prints its own table; sim_vs_scipy runs last so that the
final line of the output is its speed-up ratio (README, "Simulator and speed"). Benchmarks
are not tests: they measure, they do not assert.
"""
from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

LAST = "sim_vs_scipy"


def main(argv: list[str]) -> int:
    """Run the named benchmark modules (all when none are named)."""
    here = Path(__file__).resolve().parent
    found = sorted(m.name for m in pkgutil.iter_modules([str(here)])
                   if not m.name.startswith("_"))
    names = argv or found
    unknown = [n for n in names if n not in found]
    if unknown:
        raise SystemExit(f"unknown benchmark(s) {unknown}; valid: {found}")
    names = [n for n in names if n != LAST] + ([LAST] if LAST in names else [])
    for name in names:
        print(f"== benchmarks.{name}", flush=True)
        importlib.import_module(f"benchmarks.{name}").main()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
