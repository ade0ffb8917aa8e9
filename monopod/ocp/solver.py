"""A StrideProblem bound to its (cached) direct-collocation NLP: the guess interpolated onto
the mesh, the IPOPT solve, the solution extracted on the collocation grid. The per-stride
pieces (set_mesh_guess, extract_mesh, run_ipopt) serve the multi-stride NLP as well."""
from __future__ import annotations

import math
import threading
import time
from contextlib import contextmanager
from contextvars import ContextVar

import casadi as ca
import numpy as np

from monopod import stopping
from monopod.ocp.layout import dm_state, phase_state
from monopod.ocp.problem import SUCCESS_STATUSES, StrideProblem
from monopod.ocp.solution import OcpFailed, StrideGuess, StrideSolution
from monopod.ocp.transcription import (
    FT_SCALE,
    POWER_SCALE,
    Y_E_SCALE,
    StrideMesh,
    collocation_nlp,
    load_functions,
)


def _number(value, expression) -> float:
    """An expression (or a plain number) at the iterate."""
    return float(value(expression)) if isinstance(expression, ca.MX) else float(expression)


def set_mesh_guess(opti: ca.Opti, mesh: StrideMesh, guess: StrideGuess,
                   landing_depth: float | None = None) -> float:
    """Interpolate a guess onto one stride's mesh (states, torque knots, forces, durations).

    Parameters
    ----------
    opti : casadi.Opti
        The NLP the mesh belongs to.
    mesh : StrideMesh
        The stride.
    guess : StrideGuess
        Its samples are stretched to span its durations' sum (s); its phases need not be
        the mesh's (StrideGuess.durations_for); its x_ft is used as it is.
    landing_depth : float, optional
        Guessed depth (m) of the crater a stride landing in an earlier one's crater lands in
        (its compression is measured from it); default the guess's own y_e. Fresh ground
        is at depth 0 either way.

    Returns
    -------
    float
        The sliding direction σ (±1) the guess suggests: the sign of its foot speed just
        before touchdown (+1 when zero).
    """
    durations = np.asarray(guess.durations, dtype=float)
    if durations.shape != (len(guess.phases),) or np.any(durations <= 0):
        raise ValueError(f"guess.durations = {durations!r} must be {len(guess.phases)} "
                         "positive values (s)")
    durations = guess.durations_for(mesh.phase_names)
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    span = guess.t[-1] - guess.t[0]
    t_guess = (guess.t - guess.t[0]) * edges[-1] / span  # stretch to the guess' period

    def sample(arr, times):
        arr = np.atleast_2d(np.asarray(arr, dtype=float).T).T
        return np.column_stack([np.interp(times, t_guess, arr[:, i])
                                for i in range(arr.shape[1])])

    y_e = float(guess.y_e)
    opti.set_initial(mesh.y_e_var, np.full(mesh.impacts, y_e / Y_E_SCALE))
    landing = (0.0 if mesh.landing is None else
               y_e if landing_depth is None else float(landing_depth))
    knot_times = []
    for i, ph in enumerate(mesh.phases):
        n = ph.n_elements
        h = durations[i] / n
        t_nodes = edges[i] + h * np.arange(n + 1)
        t_pts = np.concatenate([edges[i] + h * (k + mesh.scheme.points) for k in range(n)])
        opti.set_initial(ph.duration, durations[i])
        for var, times in ((ph.nodes, t_nodes), (ph.points, t_pts)):
            surface = landing if mesh.crater_index(ph.name) == 0 else y_e
            z = phase_state(ph.name, sample(guess.q, times), sample(guess.qdot, times), surface)
            if ph.is_stance:
                iy = ph.layout.index("y_rel")
                z[:, iy] = np.minimum(z[:, iy], -2 * mesh.settings.min_penetration)
            opti.set_initial(var, (z / ph.scale).T)
        if ph.force_t_var is not None:
            opti.set_initial(ph.force_t_var, sample(guess.F_t, t_pts).T / FT_SCALE)
        if ph.name == "compression":
            opti.set_initial(mesh.x_foot, float(sample(guess.q, [edges[i]])[0, 2]))
        if ph.slack is not None:
            power = sample(guess.tau, t_pts)[:, 0] * sample(guess.qdot, t_pts)[:, 1]
            opti.set_initial(ph.slack, np.maximum(power, 0.0)[None, :] / POWER_SCALE)
        knot_times.append(t_nodes[:-1] + 0.5 * h)   # element mid-points
    knots = sample(guess.tau, np.concatenate(knot_times))[:, 0]
    opti.set_initial(mesh.U, np.clip(knots / mesh.robot.tau_max, -1, 1)[None, :])
    foot_speed = float(sample(guess.qdot, [max(edges[1] - 1e-4, 0.0)])[0, 2])
    return -1.0 if foot_speed < 0 else 1.0


def extract_mesh(value, mesh: StrideMesh) -> dict:
    """One stride's trajectories on its collocation grid from a (possibly partial) iterate.

    Parameters
    ----------
    value : callable
        Evaluates an expression at the iterate (OptiSol.value or opti.debug.value).
    mesh : StrideMesh
        The stride.

    Returns
    -------
    dict
        durations, t (s from the stride's start), phase, q, qdot, tau, F_t, F_g,
        torque_t, torque, y_e (the last instance's), y_e_instances (every instance's, m),
        effort, positive_work, slack_cost (StrideSolution's units).
    """
    d = mesh.settings.degree
    durations = np.array([float(value(ph.duration)) for ph in mesh.phases])
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    y_e, x_foot = float(value(mesh.y_e)), float(value(mesh.x_foot))
    y_e_all = [float(value(y)) for y in mesh.y_e_list]
    tau_knots = mesh.robot.tau_max * np.asarray(value(mesh.U)).ravel()
    ts, phs, qs, qds, taus, fts, fgs, knot_t = [], [], [], [], [], [], [], []
    for i, ph in enumerate(mesh.phases):
        n, nx = ph.n_elements, ph.layout.size
        h = durations[i] / n
        surface = _number(value, mesh.surface(ph.name))
        nodes = np.asarray(value(ph.nodes)).reshape(nx, n + 1) * ph.scale[:, None]
        pts = np.asarray(value(ph.points)).reshape(nx, n * d) * ph.scale[:, None]
        tau_pts = np.atleast_1d(np.asarray(value(ph.tau)).ravel())
        knot_t.append(edges[i] + h * np.arange(n))
        i0 = ph.knot_range[0]
        ft = np.asarray(value(ph.force_t)).ravel() * np.ones(n * d)
        fg = np.asarray(value(ph.force_g)).ravel() * np.ones(n * d)
        for k in range(n):
            for j in range(d + 1):
                if j == 0:
                    zz, tt = nodes[:, k], edges[i] + k * h
                    tq = tau_knots[i0 + k]
                    ftv = fgv = math.nan if ph.is_stance else 0.0
                else:
                    c = k * d + j - 1
                    zz, tt = pts[:, c], edges[i] + (k + mesh.scheme.points[j - 1]) * h
                    tq, ftv, fgv = tau_pts[c], ft[c], fg[c]
                q, qd = dm_state(ph.name, zz, x_foot, surface)
                ts.append(tt), phs.append(i), qs.append(q), qds.append(qd)
                taus.append(tq), fts.append(ftv), fgs.append(fgv)
    # the stride's final apex state
    q, qd = dm_state(mesh.phases[-1].name, nodes[:, -1], x_foot, y_e)
    ts.append(edges[-1]), phs.append(len(mesh.phases) - 1), qs.append(q), qds.append(qd)
    taus.append(tau_knots[-1]), fts.append(0.0), fgs.append(0.0)
    return {"durations": durations, "t": np.array(ts), "phase": np.array(phs),
            "q": np.array(qs), "qdot": np.array(qds), "tau": np.array(taus),
            "F_t": np.array(fts), "F_g": np.array(fgs), "torque_t": np.concatenate(knot_t),
            "torque": tau_knots, "y_e": y_e, "y_e_instances": y_e_all,
            "effort": float(value(mesh.effort_expr)),
            "positive_work": float(value(mesh.work_expr)),
            "slack_cost": float(value(mesh.slack_cost_expr))}


IPOPT_LOCK = threading.Lock()
"""Held around every IPOPT solve of the process: one solve at a time. IPOPT runs with MUMPS
(transcription.IPOPT_OPTIONS), which is not thread-safe (coin-or/Ipopt#733, #298; the
sequential MUMPS keeps process-wide state), so two threads solving at once could crash or
corrupt each other's factorisation. Everything else of a solve (building the NLP, the
guess, the re-simulation) runs in parallel; docs/ARCHITECTURE.md, "Threads and processes"."""


class IterationLedger:
    """The IPOPT iterations run_ipopt has counted while the ledger was open."""

    def __init__(self) -> None:
        self.total = 0


_LEDGERS: ContextVar[tuple[IterationLedger, ...]] = ContextVar("ipopt_ledgers", default=())
"""The ledgers open in this thread (or task), outermost first."""


@contextmanager
def count_iterations():
    """Count the IPOPT iterations of every solve in the block (nested blocks count in every
    ledger open around them); yields the IterationLedger."""
    ledger = IterationLedger()
    token = _LEDGERS.set((*_LEDGERS.get(), ledger))
    try:
        yield ledger
    finally:
        _LEDGERS.reset(token)


def _count(iterations: int) -> None:
    for ledger in _LEDGERS.get():
        ledger.total += iterations


def run_ipopt(opti: ca.Opti, describe: str, extract):
    """Solve (under IPOPT_LOCK: one IPOPT solve at a time in the process), and turn a
    failure into OcpFailed.

    Parameters
    ----------
    opti : casadi.Opti
        The NLP, its initial values and parameters set.
    describe : str
        The problem, for the failure message.
    extract : callable
        (value, status, iterations, elapsed) → the result object.

    Returns
    -------
    The result of extract at the solution.

    Raises
    ------
    OcpFailed
        IPOPT did not report success (status, iterations, the last iterate extracted).
    """
    stopping.check()   # a command already stopped starts no solve
    opti.set_initial(opti.lam_g, 0.0)
    try:
        with IPOPT_LOCK:   # MUMPS is not thread-safe
            started = time.perf_counter()   # the solve's time, without the wait for the lock
            sol = opti.solve()
        values, stats = sol.value, sol.stats()
    except RuntimeError as err:
        if stopping.stopping():   # IPOPT stopped by the signal: no failure, an interruption
            raise KeyboardInterrupt from err
        elapsed = time.perf_counter() - started
        try:
            stats = opti.stats()
        except RuntimeError:   # the solver never started (e.g. evaluation error)
            stats = {}
        status = str(stats.get("return_status", "error"))
        iterations = int(stats.get("iter_count", 0))
        _count(iterations)
        try:
            partial = extract(opti.debug.value, status, iterations, elapsed)
        except RuntimeError:
            partial = None
        raise OcpFailed(f"IPOPT failed ({status}) after {iterations} iterations, "
                        f"{elapsed:.2f} s, {describe}", status, iterations, elapsed,
                        partial) from err
    elapsed = time.perf_counter() - started
    stopping.check()
    status = str(stats["return_status"])
    iterations = int(stats["iter_count"])
    _count(iterations)
    result = extract(values, status, iterations, elapsed)
    if status not in SUCCESS_STATUSES:
        raise OcpFailed(f"IPOPT returned {status} after {iterations} iterations, {describe}",
                        status, iterations, elapsed, result)
    return result


class DirectCollocation:
    """A StrideProblem bound to its direct-collocation NLP; `solve(guess)`.

    Parameters
    ----------
    problem : StrideProblem
        The problem to transcribe.
    functions : dict, optional
        The generated Functions of FUNCTION_NAMES (default load_functions()).
    """

    def __init__(self, problem: StrideProblem, *,
                 functions: dict[str, ca.Function] | None = None):
        started = time.perf_counter()
        self.problem = problem
        self.settings = problem.settings
        self.nlp = collocation_nlp(problem, functions or load_functions())
        self.opti, self.mesh = self.nlp.opti, self.nlp.mesh
        self.phases = self.mesh.phases
        self.guess_source = "unknown"
        self.build_time_s = time.perf_counter() - started

    @property
    def slack_cost_expr(self) -> ca.MX:
        """∫ s dt of the positive-work epigraph slack (J); 0 for the effort objective."""
        return self.mesh.slack_cost_expr

    def set_guess(self, guess: StrideGuess) -> None:
        """Interpolate a guess onto the mesh and set the problem's data as the NLP's
        parameters (set_mesh_guess).

        Parameters
        ----------
        guess : StrideGuess
            The guess.
        """
        slip_direction = set_mesh_guess(self.opti, self.mesh, guess)
        p, t = self.problem, self.problem.terrain
        values = {"h_des": p.h_des, "xdot_des": p.xdot_des, "k_g": t.k_g, "b_g": t.b_g,
                  "n": t.n, "mu_s": t.mu_s, "mu_c": t.mu_c, "lambda_r": p.lambda_r,
                  "slip_direction": slip_direction}
        values["lambda_r"] = p.lambdas_r
        for name, parameter in self.nlp.param.items():
            self.opti.set_value(parameter, values[name])
        if self.nlp.design is not None:
            self.nlp.design.set_initial(self.opti, self.problem.design_start)
        self.guess_source = guess.source

    def solve(self, guess: StrideGuess) -> StrideSolution:
        """Solve from `guess`.

        Parameters
        ----------
        guess : StrideGuess
            The initial guess.

        Returns
        -------
        StrideSolution
            The optimum (not yet re-simulated).

        Raises
        ------
        OcpFailed
            IPOPT did not report success (status, iterations, the last iterate attached).
        """
        self.set_guess(guess)
        p = self.problem
        self.nlp.solves += 1
        return run_ipopt(self.opti, f"objective {p.objective} on {p.terrain.name} (h_des "
                                    f"{p.h_des} m, xdot_des {p.xdot_des} m/s, guess "
                                    f"{self.guess_source})", self.extract)

    def defects_at_guess(self, guess: StrideGuess) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Scaled collocation defects of a guess interpolated onto the mesh.

        Parameters
        ----------
        guess : StrideGuess
            A trajectory (e.g. a simulated one, to check the transcription).

        Returns
        -------
        dict
            Phase name → (dynamics defects in units of the weight / τ_max, kinematic
            defects in units of the state scales).
        """
        self.set_guess(guess)
        initial = self.opti.initial()
        return {ph.name: (np.asarray(self.opti.value(ph.dynamics_defect, initial)).ravel(),
                          np.asarray(self.opti.value(ph.kinematic_defect, initial)).ravel())
                for ph in self.phases}

    def extract(self, value, status: str, iterations: int, elapsed: float) -> StrideSolution:
        """The StrideSolution of a (possibly partial) iterate.

        Parameters
        ----------
        value : callable
            Evaluates an expression at the iterate (OptiSol.value or opti.debug.value).
        status : str
            IPOPT's return status.
        iterations : int
            IPOPT iterations.
        elapsed : float
            IPOPT's wall time (s).

        Returns
        -------
        StrideSolution
        """
        p = self.problem
        arrays = extract_mesh(value, self.mesh)
        arrays.pop("slack_cost")
        arrays.pop("y_e_instances")
        robot = p.robot if self.nlp.design is None else self.nlp.design.robot_at(value)
        solution = StrideSolution(
            objective=p.objective, h_des=p.h_des, xdot_des=p.xdot_des, terrain=p.terrain.name,
            **arrays, cost=math.nan, status=status, iterations=iterations, solve_time_s=elapsed,
            build_time_s=self.build_time_s + self.nlp.build_time_s,
            guess_source=self.guess_source, phases=p.phases, in_place=p.in_place,
            speed=p.speed, robot=robot, design=p.design)
        solution.cost = solution.objective_value()
        return solution
