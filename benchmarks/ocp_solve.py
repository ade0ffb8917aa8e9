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
first solve of a structure also pays CasADi's solver construction. Every case is therefore
solved once untimed (the warm-up round; the constructing solves are printed on their own
line), then `repeats` timed rounds of all cases, one after the other, so that a change of
the machine's load spreads over every case; a row gives the median time of its rounds and
the min–max of its time over the target. Run with `python -m benchmarks.ocp_solve
[--repeats N]` or via `make bench`.
"""
from __future__ import annotations

import statistics
import time

from benchmarks._pairs import REPEATS, standalone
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


def _cases(name: str, terrain, constructed: list) -> list[tuple[str, str, float, object]]:
    """(start, objective, ẋ_des (m/s), make_guess) of a terrain's rows; the x-MP-II stride
    is simulated and the neighbouring optimum solved here, once (untimed; appended to
    `constructed` if that solve constructed the solver)."""
    xmp2 = ocp.xmp2_stride(TABLE4_ROBOT, terrain, H_DES, XDOT_DES).guess
    cases = [("crude", "effort", XDOT_DES,
              lambda: ocp.slip_guess(TABLE4_ROBOT, terrain, H_DES, XDOT_DES)),
             ("xmp2", "effort", XDOT_DES, lambda: xmp2),
             ("xmp2", "positive_work", XDOT_DES, lambda: xmp2)]
    neighbour = _timed_solve(terrain, "effort", lambda: xmp2, NEIGHBOUR_XDOT)
    if neighbour["first"]:
        constructed.append((name, "effort", f"at {NEIGHBOUR_XDOT} m/s", neighbour["solve_s"]))
    if neighbour["solution"] is not None:
        guess = ocp.guess_from_solution(neighbour["solution"])
        cases.append(("warm", "effort", XDOT_DES, lambda: guess))
    return cases


def run(repeats: int = REPEATS) -> tuple[list[dict], list[tuple[str, str, str, float]]]:
    """(rows, constructed). One row per (terrain, start, objective): guess_s, solve_s,
    total_s (guess + solve for crude; medians over the timed rounds), totals (every
    round's), iterations ('a–b' if the rounds differ), status (of every round, '/'-joined if
    they differ), ratio_to_target (median), ratio_range (min, max). constructed: (terrain,
    objective, which solve, solve time (s)) of the untimed solves that constructed a
    solver."""
    constructed = []
    cases = {name: _cases(name, terrain, constructed)
             for name, terrain in TABLE3_TERRAINS.items()}
    timed = {(name, start, objective): [] for name, rows in cases.items()
             for start, objective, _, _ in rows}
    for round_ in range(1 + repeats):       # round 0: the untimed warm-up
        for name, rows in cases.items():
            terrain = TABLE3_TERRAINS[name]
            for start, objective, xdot_des, make_guess in rows:
                row = _timed_solve(terrain, objective, make_guess, xdot_des)
                if row["first"]:
                    constructed.append((name, objective, f"from the {start} guess",
                                        row["solve_s"]))
                if round_:
                    timed[name, start, objective].append(row)
    out = []
    for (name, start, objective), rounds in timed.items():
        totals = [r["solve_s"] + (r["guess_s"] if start == "crude" else 0.0) for r in rounds]
        fewest, most = min(r["iterations"] for r in rounds), max(r["iterations"] for r in rounds)
        out.append({"terrain": name, "start": start, "objective": objective,
                    "guess_s": statistics.median(r["guess_s"] for r in rounds),
                    "solve_s": statistics.median(r["solve_s"] for r in rounds),
                    "total_s": statistics.median(totals), "totals": totals,
                    "iterations": f"{fewest}" if fewest == most else f"{fewest}–{most}",
                    "status": "/".join(dict.fromkeys(r["status"] for r in rounds)),
                    "ratio_to_target": statistics.median(totals) / TARGETS_S[start],
                    "ratio_range": (min(totals) / TARGETS_S[start],
                                    max(totals) / TARGETS_S[start])})
    return out, constructed


def main(repeats: int = REPEATS) -> None:
    """Print the table of run() and the solver options."""
    print(f"OCP solve at ({H_DES} m, {XDOT_DES} m/s): crude = from the spring-mass stride "
          f"(target < {TARGETS_S['crude']:g} s, guess included), xmp2 = from x-MP-II's stride, "
          f"warm = from the optimum at ({H_DES} m, {NEIGHBOUR_XDOT} m/s) (target "
          f"< {TARGETS_S['warm']:g} s); times: the median of {repeats} timed rounds after an "
          "untimed one, time/target with its min–max")
    print(f"solver: {solver_description()}")
    rows, constructed = run(repeats)
    print("solver construction (the first solve of a structure, untimed): " + "; ".join(
        f"{objective} on {name} {what}: {solve_s:.2f} s"
        for name, objective, what, solve_s in constructed))
    print(f"{'terrain':9} {'start':6} {'objective':14} {'guess s':>8} {'solve s':>8} "
          f"{'iter':>5} {'time/target':>11} {'min–max':>11}  status")
    for r in rows:
        lo, hi = r["ratio_range"]
        print(f"{r['terrain']:9} {r['start']:6} {r['objective']:14} {r['guess_s']:8.2f} "
              f"{r['solve_s']:8.2f} {r['iterations']:>5} {r['ratio_to_target']:11.2f} "
              f"{f'{lo:.2f}–{hi:.2f}':>11}  {r['status']}")


if __name__ == "__main__":
    standalone(main, "Solve times of the periodic-stride OCP.")
