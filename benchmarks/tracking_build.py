"""Benchmark: what the stride-tracking controller costs, to build and to run.

- build, cold: make_controller('tracking', ...) and its first program at the Fig. 10 set
  point on soft ground (0.33 m, 0.8 m/s) with an empty reference cache (a fresh folder per
  round): the stride's solve, its re-simulation, the map's linearisation (9 one-gait runs)
  and the LQR;
- build, cached: the same with the cache filled (the stride and gains read from disk);
- overhead per simulated second: a closed-loop run of RUN_S under tracking (its reference
  cached) against the same run under xmp2_robust, interleaved pairs; the ratio of wall
  times, and their difference per simulated second. tracking's programs carry piecewise
  profiles whose every breakpoint is a time event of the simulator.

Run with `python -m benchmarks.tracking_build [--repeats N]` or via `make bench`.
"""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from benchmarks._pairs import REPEATS, describe, standalone
from monopod import studies
from monopod.controllers.base import Targets
from monopod.ocp import reference
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.reproduce.ocp import H_DES, XDOT_DES

RUN_S = 4.0
"""Simulated time of each closed-loop run (s)."""


def _build(cache: Path) -> float:
    """Wall time (s) of building the controller and its first program with `cache`."""
    started = time.perf_counter()
    controller = reference.build(TABLE4_ROBOT, terrain=TABLE3_TERRAINS["soft"], cache=cache)
    controller.initial_program(Targets(H_DES, XDOT_DES))
    return time.perf_counter() - started


def _run(name: str) -> float:
    started = time.perf_counter()
    run = studies.closed_loop(name, TABLE3_TERRAINS["soft"], h_des=H_DES, xdot_des=XDOT_DES,
                              duration=RUN_S)
    elapsed = time.perf_counter() - started
    if run.fell or run.error:
        raise RuntimeError(f"{name} did not complete its run: {run.error or 'fell'}")
    return elapsed


def main(repeats: int = REPEATS) -> None:
    """Print the build times and the run overhead (module docstring)."""
    with tempfile.TemporaryDirectory(prefix="tracking-bench-") as folder:
        _build(Path(folder) / "warm-up")          # loads the generated functions, untimed
        cold = [_build(Path(folder) / f"cold-{i}") for i in range(repeats)]
        cached = [_build(Path(folder) / "cold-0") for _ in range(repeats)]
    print(f"tracking build, cold (solve + linearise): {statistics.median(cold):.2f} s "
          f"(median of {repeats}, min–max {min(cold):.2f}–{max(cold):.2f} s)")
    print(f"tracking build, cached: {1e3 * statistics.median(cached):.1f} ms "
          f"(median of {repeats}, min–max {1e3 * min(cached):.1f}–{1e3 * max(cached):.1f} ms)")
    _run("tracking")
    _run("xmp2_robust")
    ratios, extra = [], []
    for _ in range(repeats):
        base, mine = _run("xmp2_robust"), _run("tracking")
        ratios.append(mine / base)
        extra.append((mine - base) / RUN_S)
    print(f"tracking vs xmp2_robust, {RUN_S:g} s on soft ground: wall-time ratio "
          + describe(ratios, unit="×"))
    print("tracking's overhead per simulated second: "
          + describe([1e3 * e for e in extra], fmt=".0f", unit=" ms"))


if __name__ == "__main__":
    standalone(main, __doc__.splitlines()[0])
