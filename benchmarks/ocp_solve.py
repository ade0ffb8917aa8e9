"""Benchmark: solve times of the periodic-stride OCP, warm-started and from a crude guess.

Per Table-3 terrain at (h_des, ẋ_des) = (0.33 m, 0.8 m/s), effort objective unless said:

- crude: from the spring-mass stride of the set point alone (monopod.ocp.slip_guess, its
  construction timed with the solve); target < 10 s;
- xmp2: from x-MP-II's simulated steady stride (the simulation not timed), effort and
  positive work;
- warm: from the optimal stride at a neighbouring set point (0.33 m, 0.85 m/s), as in a
  continuation or an envelope sweep; target < 1 s.

Times are IPOPT's wall time. The NLP of one structure (mesh, objective, phases) is built
once per process and re-solved for any data (monopod.ocp.transcription.NLP_CACHE): the
first solve of a structure also pays CasADi's solver construction (column 'first'). Run
with `python -m benchmarks.ocp_solve` or via `make bench`.
"""
from __future__ import annotations

import time

from monopod import ocp
from monopod.ocp.transcription import solver_description
from monopod.params import TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.reproduce.ocp import H_DES, XDOT_DES

TARGETS_S = {"crude": 10.0, "xmp2": 1.0, "warm": 1.0}
NEIGHBOUR_XDOT = 0.85   # m/s, the warm start's set point


def _timed_solve(terrain, objective: str, make_guess, xdot_des: float = XDOT_DES) -> dict:
    """Bind the problem, make the guess, solve: times (s), iterations, status, whether the
    solve constructed the solver, and the solution (None on failure)."""
    nlp = ocp.DirectCollocation(ocp.StrideProblem(TABLE4_ROBOT, terrain, H_DES, xdot_des,
                                                  objective=objective))
    first = nlp.nlp.solves == 0
    started = time.perf_counter()
    guess = make_guess()
    guess_s = time.perf_counter() - started
    try:
        s = nlp.solve(guess)
        solve, iterations, status = s.solve_time_s, s.iterations, s.status
    except ocp.OcpFailed as exc:
        s, solve, iterations, status = None, exc.solve_time_s, exc.iterations, exc.status
    return {"guess_s": guess_s, "solve_s": solve, "iterations": iterations, "status": status,
            "first": first, "solution": s}


def run() -> list[dict]:
    """One row per (terrain, start, objective): guess_s, solve_s, total_s (guess + solve for
    crude), iterations, status, first, ratio_to_target."""
    rows = []
    for name, terrain in TABLE3_TERRAINS.items():
        xmp2 = ocp.xmp2_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES).guess
        crude = _timed_solve(terrain, "effort",
                             lambda: ocp.slip_guess(TABLE4_ROBOT, terrain, H_DES, XDOT_DES))
        neighbour = _timed_solve(terrain, "effort", lambda: xmp2, NEIGHBOUR_XDOT)["solution"]
        cases = [("crude", "effort", crude),
                 ("xmp2", "effort", _timed_solve(terrain, "effort", lambda: xmp2)),
                 ("xmp2", "positive_work", _timed_solve(terrain, "positive_work", lambda: xmp2))]
        if neighbour is not None:
            cases.append(("warm", "effort", _timed_solve(
                terrain, "effort", lambda: ocp.guess_from_solution(neighbour))))
        for start, objective, row in cases:
            total = row["solve_s"] + (row["guess_s"] if start == "crude" else 0.0)
            rows.append({"terrain": name, "start": start, "objective": objective,
                         **{k: v for k, v in row.items() if k != "solution"},
                         "total_s": total, "ratio_to_target": total / TARGETS_S[start]})
    return rows


def main() -> None:
    """Print the table of run() and the solver options."""
    print(f"OCP solve at ({H_DES} m, {XDOT_DES} m/s): crude = from the spring-mass stride "
          f"(target < {TARGETS_S['crude']:g} s, guess included), xmp2 = from x-MP-II's stride, "
          f"warm = from the optimum at ({H_DES} m, {NEIGHBOUR_XDOT} m/s) (target "
          f"< {TARGETS_S['warm']:g} s); first = the solve also constructed the solver")
    print(f"solver: {solver_description()}")
    print(f"{'terrain':9} {'start':6} {'objective':14} {'guess s':>8} {'solve s':>8} "
          f"{'iter':>5} {'first':>5} {'time/target':>11}  status")
    for r in run():
        print(f"{r['terrain']:9} {r['start']:6} {r['objective']:14} {r['guess_s']:8.2f} "
              f"{r['solve_s']:8.2f} {r['iterations']:5d} {r['first']!s:>5} "
              f"{r['ratio_to_target']:11.2f}  {r['status']}")


if __name__ == "__main__":
    main()
