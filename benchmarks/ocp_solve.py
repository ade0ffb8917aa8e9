"""Benchmark: solve time of the periodic-stride OCP from the x-MP-II warm start.

Per Table-3 terrain and objective at (h_des, ẋ_des) = (0.33 m, 0.8 m/s): transcription
build time, IPOPT wall time and iterations from x-MP-II's simulated steady stride, and the
ratio to the 10 s target. The warm-start simulation itself is not timed. Run with
`python -m benchmarks.ocp_solve` or via `make bench`.
"""
from __future__ import annotations

import time

TARGET_S = 10.0


def run() -> list[dict]:
    """One row per (terrain, objective): build_s, solve_s, iterations, status, ratio."""
    from monopod import ocp
    from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
    from monopod.reproduce.ocp import H_DES, XDOT_DES
    rows = []
    for name, terrain in TABLE3_TERRAINS.items():
        guess = ocp.xmp2_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES).guess
        for objective in ocp.OBJECTIVES:
            started = time.perf_counter()
            problem = ocp.StrideProblem(TABLE4_ROBOT, terrain, H_DES, XDOT_DES, objective)
            build = time.perf_counter() - started
            try:
                s = problem.solve(guess)
                solve, iterations, status = s.solve_time_s, s.iterations, s.status
            except ocp.OcpFailed as exc:
                solve, iterations, status = exc.solve_time_s, exc.iterations, exc.status
            rows.append({"terrain": name, "objective": objective, "build_s": build,
                         "solve_s": solve, "iterations": iterations, "status": status,
                         "ratio_to_target": solve / TARGET_S})
    return rows


def main() -> None:
    print(f"OCP solve from the x-MP-II warm start (target < {TARGET_S:g} s per solve)")
    print(f"{'terrain':9} {'objective':14} {'build s':>8} {'solve s':>8} {'iter':>5} "
          f"{'solve/target':>12}  status")
    for r in run():
        print(f"{r['terrain']:9} {r['objective']:14} {r['build_s']:8.2f} {r['solve_s']:8.2f} "
              f"{r['iterations']:5d} {r['ratio_to_target']:12.2f}  {r['status']}")


if __name__ == "__main__":
    main()
