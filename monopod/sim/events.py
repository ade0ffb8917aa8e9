"""Own event location on CasADi SUNDIALS integrators (IDAS on the DAE or CVODES on its
explicit ODE form; docs/CASADI_NOTES.md).

CasADi's integrator events are experimental and unreliable with idas, so the simulator
locates events itself:

1. integrate a chunk on an output grid with a *time-scaled* DAE: the physical duration T
   (s) of the call is the first parameter, the integrator runs over τ ∈ [0, 1] with
   d(·)/dτ = T d(·)/dt, so one integrator per mode serves every chunk length;
2. evaluate the guard functions on the grid and find the first interval where a guard
   falls from > 0 to <= 0 (every guard is written so that its event is a fall through 0);
3. estimate the root by the cubic Hermite interpolant of the guard and its rate (rates come
   from the DAE: dg/dt = ∂g/∂x ẋ + ∂g/∂z ż), then refine by safeguarded Newton (Illinois
   regula falsi as the fallback) on shots of the single-output integrator from the
   interval's start, until the bracket is narrower than `tol` (1e-9 s by default) or a
   point past the root is within 0.8 tol of it by a Newton step: 1-2 shots per event.

IDAS gets no consistent initial ẋ from CasADi per call (init_xdot is a construction
option), so each IDAS call integrates deviation variables whose initial derivative is
exactly 0 (see ScaledDAE); CVODES needs none. All calls go through Function.buffer()
(FastCall), whose work memory serves one thread: the structures are kept per thread
(cached_structures). The guard rates are evaluated only at the two grid points that bracket an event
(`outputs`), not on the whole grid.

The located state is taken on the far side of the root (the guard already <= 0), so the
next mode starts with its own guards on their proper sides.
"""
from __future__ import annotations

import io
import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from monopod.functions import PerThread

DEFAULT_IDAS_OPTIONS = {
    "suppress_algebraic": True,   # q̈ algebraic: ~15× fewer steps (docs/CASADI_NOTES.md)
    "calc_ic": False,             # consistent z0 is supplied by the caller
    "step0": 1e-6,                # in scaled time τ
    "quad_err_con": True,         # the energy books need error-controlled quadratures
    "max_num_steps": 200_000,
    "disable_internal_warnings": True,
}


# CVODES on the explicit ODE form: Adams (non-stiff, up to order 12) with functional
# iteration (no Jacobian) took half the steps of IDAS's BDF on the DM's lightly damped leg
# and ground oscillations, at a lower cost per step (benchmarks/sim_vs_scipy)
DEFAULT_CVODES_OPTIONS = {
    "linear_multistep_method": "adams",
    "nonlinear_solver_iteration": "functional",
    "step0": 1e-6,
    "quad_err_con": True,
    "max_num_steps": 200_000,
    "disable_internal_warnings": True,
}
SOLVERS = ("idas", "cvodes")
# Absolute tolerance floor of IDAS's algebraic variables (their units: m/s², rad/s² for q̈,
# N for a contact force). suppress_algebraic leaves them out of the error test, but not out
# of the corrector's convergence test, which weighs every component by 1/(rtol |y_i| +
# atol). An acceleration that is 0 (l̈, γ̈, ẍ_ft of a vertical drop) is weighed by 1/atol,
# while the residual H q̈ + V − T (terms up to k L = 3600 N) determines q̈ only to its
# rounding: Newton's corrections of q̈ stagnate at 2e-12 to 1.4e-11 m/s² (measured on
# drops and hops, docs/CASADI_NOTES.md). At atol 1e-12 the corrector then sees no
# contraction, and every step fails down to h = 1e-12 s (IDA_CONV_FAIL at t = 0). Its
# first iteration is accepted when 20 ‖δ‖ <= 0.33 in the weighted norm, i.e. for an
# absolute tolerance >= ~60 times the stagnation: 1e-9, the default atol.
ALGEBRAIC_ATOL_FLOOR = 1e-9
# output grids of a DAE whose chunks vary in length: n_grid times these many points, so that
# a chunk of any length up to the largest keeps its spacing within a factor 2 of the one
# asked for
GRID_MULTIPLES = (1, 2, 4, 8)


# DAE structures (integrators and their functions) by the options that shape them: built
# once per thread, since building costs ~0.07-1 s and calling ~40-270 µs. Per thread, not per
# process: a structure's FastCalls hold one work memory each (an integrator's SUNDIALS
# memory among them) and its counters n_calls, n_steps count one run at a time, so two
# threads running at once must not share one (docs/ARCHITECTURE.md, "Threads and processes")
_STRUCTURES = PerThread()


def cached_structures(key: tuple, build: Callable[[], object]) -> object:
    """The calling thread's structures under `key`, built by `build()` at its first use."""
    return _STRUCTURES.get(key, build)


def clear_structure_cache() -> None:
    """Forget every built structure, in every thread (e.g. after the compiler or the cache
    folder changed)."""
    _STRUCTURES.clear()


class FastCall:
    """Call a CasADi Function through Function.buffer(): numpy in, numpy out, without the
    ~70 µs DM conversion of a plain call (docs/CASADI_NOTES.md). Inputs beyond those passed
    stay zero; outputs are the first `n_out` (dense) results, shaped as CasADi reports them.

    The buffer holds one work memory of the Function (checked out when it is made) and the
    input and output arrays are bound to it: a FastCall serves one thread at a time, which
    the per-thread caches (cached_structures) ensure."""

    def __init__(self, fn: ca.Function, n_out: int):
        self.buf, self.trigger = fn.buffer()
        # inputs are copied into buffers bound once (a set_arg per call costs ~1 µs)
        self.inp = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        for i, a in enumerate(self.inp):
            self.buf.set_arg(i, memoryview(a))
        shapes = [fn.size_out(j) for j in range(n_out)]
        if not all(fn.sparsity_out(j).is_dense() for j in range(n_out)):
            raise ValueError(f"{fn.name()}: FastCall needs dense outputs")
        # CasADi is column-major: an (r, c) output is a C-ordered (c, r) array, transposed
        self.out = [np.zeros((c, r)) for r, c in shapes]
        for j, o in enumerate(self.out):
            self.buf.set_res(j, memoryview(o))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate at the inputs `args` (numpy arrays, flattened in C order).

        Parameters
        ----------
        *args : numpy.ndarray
            The Function's first inputs; the others stay zero.

        Returns
        -------
        list of numpy.ndarray
            Copies of the first `n_out` outputs.
        """
        for buf, a in zip(self.inp, args, strict=False):
            buf[:] = np.reshape(a, -1)     # C order: a (N, n) array is n × N column-major
        self.trigger()
        if self.buf.ret() != 0:
            raise RuntimeError("evaluation failed")
        return [o.T.copy() for o in self.out]


class ScaledDAE:
    """A semi-explicit DAE  ẋ = f(x, z, p), 0 = g(x, z, p), quadratures q̇ = h(x, z, p),
    in scaled time, with an output function for guards and recorded signals.

    x, z, p: CasADi SX or MX symbols (p excludes the duration T, prepended internally);
    time: optional scalar symbol of the time (s) on which the expressions may depend
    explicitly (a torque program); each call then passes the time of its start (`t0`, `t`:
    the integrators see t0 + τ T), and without it the DAE is autonomous;
    outputs: dict name -> MX expression in x, z, p (scalars), evaluated on every grid point;
    rates: dict guard name -> guard expression whose time derivative becomes the output
    'rate_<name>' (appended after the outputs; evaluated by `outputs` only, not on the grid).
    n_grid: number of output points of the shortest chunk grid (uniform in τ);
    grid_multiples: grids of these many times n_grid points, for chunks of other lengths
    at the same spacing (chunk's dt; GRID_MULTIPLES for the DM).
    solver: 'idas' integrates the DAE as given (z algebraic); 'cvodes' the explicit ODE
    with z = z(x, p) eliminated: z_explicit when given (the caller's solution of alg = 0),
    else by a linear solve (alg must be affine in z).
    compile_outputs: optional (Functions, name) -> Functions that compiles the functions
    evaluated outside the integrators (outputs, guard rates, consistent z) to C, e.g.
    monopod.functions.compiled; it must return Functions of the same signatures.
    """

    def __init__(self, name: str, x: ca.MX, z: ca.MX, p: ca.MX, ode: ca.MX, alg: ca.MX,
                 quad: ca.MX, outputs: dict[str, ca.MX], n_grid: int, rtol: float,
                 atol: float, rates: dict[str, ca.MX] | None = None,
                 extra_options: dict | None = None, shot_step0: float = 1e-2,
                 solver: str = "idas", z_explicit: ca.MX | None = None,
                 compile_outputs: Callable[[list, str], list] | None = None,
                 grid_multiples: tuple[int, ...] = (1,), time: ca.MX | None = None):
        if solver not in SOLVERS:
            raise ValueError(f"solver = {solver!r} must be one of {SOLVERS}")
        nx = x.numel()
        sym = type(x).sym            # SX or MX, as the caller built the expressions
        T, tau = sym("T"), sym("tau")
        # the functions evaluated outside the integrators take the time last, if any
        self.timed = time is not None
        at = [time] if self.timed else []
        f_fn = ca.Function(f"{name}_f", [x, z, p, *at], [ca.densify(ode)])
        self._alg = ca.Function(f"{name}_alg", [x, z, p, *at], [alg])
        # inside the integrators the time is t0 + τ T, t0 (s) a parameter of each call
        t0s = sym("t0")
        clock = ([time], [t0s + tau * T], [t0s]) if self.timed else ([], [], [])
        # for alg affine in z the consistent z(x, p) = −(∂alg/∂z)⁻¹ alg(x, 0, p)
        J, r0 = ca.substitute([ca.jacobian(alg, z), alg], [z], [ca.DM.zeros(z.numel())])
        if solver == "idas":
            # Deviation variables make the initial state derivative exactly zero, which is
            # what IDAS assumes when calc_ic is off (init_xdot cannot change per call):
            #   x(τ) = x0 + τ T f0 + w(τ),  dw/dτ = T (f(x, z) − f0),  w(0) = 0,  f0 = f(x0, z0)
            x0s, f0s, w = sym("x0", nx), sym("f0", nx), sym("w", nx)
            pT = ca.vertcat(T, p, x0s, f0s, *clock[2])
            ode_w, alg_w, quad_w = ca.substitute([ode, alg, quad], [x, *clock[0]],
                                                 [x0s + tau * T * f0s + w, *clock[1]])
            dae = {"t": tau, "x": w, "z": z, "p": pT, "ode": T * (ode_w - f0s),
                   "alg": alg_w, "quad": T * quad_w}
            # abstol stays for the quadratures; abstolv sets the states', x then z
            opts = dict(DEFAULT_IDAS_OPTIONS, reltol=rtol, abstol=atol,
                        abstolv=[atol] * nx + [max(atol, ALGEBRAIC_ATOL_FLOOR)] * z.numel())
            z_of = None
        else:
            # the explicit ODE: alg is affine in z, so z(x, p) = −(∂alg/∂z)⁻¹ alg(x, 0, p)
            # (for the DM: q̈ = H⁻¹(T − V) and, in stick, F_t from ẍ_ft = 0) by a linear
            # solve inside the expression graph
            if z_explicit is not None:
                z_of = z_explicit
            else:
                if not ca.is_linear(alg, z):
                    raise ValueError(f"{name}: solver 'cvodes' needs alg affine in z")
                z_of = ca.solve(J, -r0)
            ode_z, quad_z = ca.substitute([ode, quad], [z], [z_of])
            ode_z, quad_z = ca.substitute([ode_z, quad_z], clock[0], clock[1])
            dae = {"t": tau, "x": x, "p": ca.vertcat(T, p, *clock[2]), "ode": T * ode_z,
                   "quad": T * quad_z}
            opts = dict(DEFAULT_CVODES_OPTIONS, reltol=rtol, abstol=atol)
        opts.update(extra_options or {})
        self.name, self.solver = name, solver
        self.nx, self.nz, self.nq = x.numel(), z.numel(), quad.numel()
        self.n_grid = n_grid
        self.max_points = n_grid * max(grid_multiples)
        # per number of points N: the integrator, the grid in τ (N,) and its FastCall
        self._grids = {}
        for n in sorted(m * n_grid for m in grid_multiples):
            tau_grid = np.linspace(0.0, 1.0, n + 1)[1:]
            integ = ca.integrator(f"{name}_grid{n}", solver, dae, 0.0, tau_grid, opts)
            self._grids[n] = (integ, tau_grid, FastCall(integ, 3))
        # a shot spans at most one grid interval: a larger first step is safe
        self._shot = ca.integrator(f"{name}_shot", solver, dae, 0.0, [1.0],
                                   dict(opts, step0=shot_step0))
        # time derivatives of the guards: dg/dt = ∂g/∂x ẋ + ∂g/∂z ż (+ ∂g/∂t), with ż from
        # the differentiated constraint, ∂alg/∂z ż = −∂alg/∂x ẋ (− ∂alg/∂t) (index 1)
        # outputs and rates stay functions of (x, z, p); the cvodes path evaluates z(x, p)
        rates = rates or {}
        outputs = dict(outputs)
        self.n_signals = len(outputs)   # on the grid: these; rates only where asked
        signals = ca.densify(ca.vertcat(*outputs.values()))
        zdot = None
        for gname, g in rates.items():
            rate = ca.jtimes(g, x, ode)
            if self.timed and ca.depends_on(g, time):
                rate = rate + ca.jacobian(g, time)
            if ca.depends_on(g, z):
                if zdot is None:
                    alg_dot = ca.jtimes(alg, x, ode)
                    if self.timed and ca.depends_on(alg, time):
                        alg_dot = alg_dot + ca.jacobian(alg, time)
                    zdot = -ca.solve(ca.jacobian(alg, z), alg_dot)
                rate = rate + ca.jtimes(g, z, zdot)
            outputs[f"rate_{gname}"] = rate
        self.output_names = list(outputs)
        self.rates = {self.output_names.index(g): self.output_names.index(f"rate_{g}")
                      for g in rates}
        out = ca.densify(ca.vertcat(*outputs.values()))
        signals_fn = ca.Function(f"{name}_signals", [x, z, p, *at], [signals])
        # the functions evaluated outside the integrators, by key: ("out_grid", N) and
        # ("z_grid", N) evaluate on the N points of a chunk
        fns = {"f": f_fn, "out": ca.Function(f"{name}_out", [x, z, p, *at], [out]),
               "z_consistent": ca.Function(f"{name}_z0", [x, p, *at],
                                           [ca.densify(-ca.solve(J, r0))])}
        fns.update({("out_grid", n): signals_fn.map(n) for n in self._grids})
        if z_of is not None:
            z_fn = ca.Function(f"{name}_z", [x, p, *at], [ca.densify(z_of)])
            fns["z"] = z_fn
            fns.update({("z_grid", n): z_fn.map(n) for n in self._grids})
        if compile_outputs is not None:
            fns = dict(zip(fns, compile_outputs(list(fns.values()), name), strict=True))
        self._fast = {key: FastCall(fn, 1) for key, fn in fns.items()}
        self._fast["shot"] = FastCall(self._shot, 3)
        self.n_calls = 0          # integrator calls (grid chunks and shots)
        self.n_steps = 0
        self.n_shots = 0          # of n_calls, the event-location shots
        self.grid_s = 0.0         # wall time (s) inside the chunks' integrator calls
        self.shot_s = 0.0         # wall time (s) inside the shots' integrator calls
        self.count_steps = True   # reading the step count costs ~30 µs per call

    def counters(self) -> tuple[int, int, int, float, float]:
        """(n_calls, n_steps, n_shots, grid_s, shot_s) so far: the loop subtracts the values
        when it first drove this DAE to get its run's share."""
        return self.n_calls, self.n_steps, self.n_shots, self.grid_s, self.shot_s

    def algebraic_residual(self, x, z, p, t: float = 0.0) -> np.ndarray:
        """g(x, z, p) at the time t (s), which z solves (for checks)."""
        return np.array(self._alg(x, z, p, *self._time(t))).ravel()

    def _time(self, t) -> list:
        """The time argument of the functions outside the integrators: [t], or none."""
        return [t] if self.timed else []

    def index(self, name: str) -> int:
        """Output index of the output named `name`."""
        return self.output_names.index(name)

    def consistent_z(self, x: np.ndarray, p: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The algebraic variables consistent with x at the time t (s) (exact when alg is
        affine in z, as the callers' DAEs are: accelerations and contact forces)."""
        return self._fast["z_consistent"](x, p, *self._time(t))[0].ravel()

    def _call(self, integ: ca.Function, call: FastCall, tau: np.ndarray, x0, z0, p,
              T: float, t0: float):
        x0 = np.asarray(x0, float).ravel()
        if threading.current_thread() is not threading.main_thread():
            # sys.stderr is shared by the threads: only the main thread may swap it
            return self._integrate(integ, call, tau, x0, z0, p, T, t0)
        # CasADi writes SUNDIALS' error messages to sys.stderr: keep them, so that a failure
        # carries them in its message and nothing is printed besides it (docs/CASADI_NOTES.md);
        # what other threads write meanwhile goes on to the stream
        kept = io.StringIO()
        printed = sys.stderr
        sys.stderr = _MainThreadKept(kept, printed)
        try:
            result = self._integrate(integ, call, tau, x0, z0, p, T, t0)
        except RuntimeError as exc:
            lines = [line for line in dict.fromkeys(kept.getvalue().splitlines()) if line]
            if not lines:
                raise
            raise RuntimeError(f"{exc} ({self.solver.upper()}: {' '.join(lines)})") from exc
        finally:
            sys.stderr = printed
        if kept.tell():
            printed.write(kept.getvalue())     # a success prints what it printed
        return result

    def _integrate(self, integ: ca.Function, call: FastCall, tau: np.ndarray,
                   x0: np.ndarray, z0, p, T: float, t0: float):
        """(X, Z, Q) on the grid tau of the integrator `integ` (called through `call`) from
        the time t0 (s)."""
        clock = [t0] if self.timed else []
        if self.solver == "cvodes":
            pT = np.concatenate(([T], p, clock))
            started = time.perf_counter()
            try:
                X, _, Q = call(x0, np.zeros(0), pT)
            except RuntimeError:
                integ(x0=x0, p=pT)     # raises CasADi's full CVODES message
                raise
            self._count(integ, time.perf_counter() - started)
            if self.count_steps:
                self.n_steps += int(call.buf.stats()["nsteps"])
            z_fn = self._fast.get(("z_grid", X.shape[1]), self._fast["z"])
            return X, z_fn(X.T, np.tile(p, X.shape[1]), *self._time(t0 + tau * T))[0], Q
        f0 = self._fast["f"](x0, z0, p, *self._time(t0))[0].ravel()
        args = (np.zeros(self.nx), z0, np.concatenate(([T], p, x0, f0, clock)))
        started = time.perf_counter()
        try:
            W, Z, Q = call(*args)
        except RuntimeError:
            integ(x0=args[0], z0=args[1], p=args[2])     # raises CasADi's full IDAS message
            raise
        self._count(integ, time.perf_counter() - started)
        if self.count_steps:
            self.n_steps += int(call.buf.stats()["nsteps"])
        return W + x0[:, None] + np.outer(f0, tau * T), Z, Q

    def _count(self, integ: ca.Function, seconds: float) -> None:
        """Count one call of the integrator `integ` that took `seconds` (s)."""
        self.n_calls += 1
        if integ is self._shot:
            self.n_shots += 1
            self.shot_s += seconds
        else:
            self.grid_s += seconds

    def chunk(self, x0: np.ndarray, z0: np.ndarray, p: np.ndarray, T: float,
              dt: float | None = None, t0: float = 0.0):
        """Integrate over T seconds from the time t0 (s) on the smallest grid whose spacing
        is at most dt (s; None: the n_grid grid; T may not exceed max_points dt):
        (t_rel (N,), X (nx, N), Z (nz, N), Q (nq, N), Y (n_signals, N)) with times t_rel
        and quadratures Q counted from the chunk start and the outputs without the guard
        rates on the grid (`outputs` gives all of them at one point)."""
        n = self.n_grid if dt is None else next(
            (n for n in self._grids if T <= n * dt * (1 + 1e-12)), None)
        if n is None:
            raise ValueError(f"chunk of T = {T} s exceeds max_points x dt = "
                             f"{self.max_points * dt} s")
        integ, tau, call = self._grids[n]
        X, Z, Q = self._call(integ, call, tau, x0, z0, p, T, t0)
        t_rel = tau * T
        return t_rel, X, Z, Q, self.outputs_grid(X, Z, p, t0 + t_rel)

    def outputs_grid(self, X: np.ndarray, Z: np.ndarray, p: np.ndarray,
                     t: np.ndarray | None = None) -> np.ndarray:
        """The first n_signals outputs (no rates) (n_signals, N) on the N samples
        X (nx, N), Z (nz, N) of a chunk, at the times t (N,) (s; a timed DAE needs them)."""
        n = X.shape[1]
        return self._fast[("out_grid", n)](X.T, Z.T, np.tile(p, n),
                                           *self._time(np.zeros(n) if t is None else t))[0]

    def shot(self, x0: np.ndarray, z0: np.ndarray, p: np.ndarray, T: float,
             t0: float = 0.0):
        """Integrate over T seconds from the time t0 (s): (x, z, q, y) at the end."""
        if T <= 0.0:
            return (np.array(x0, float).ravel(), np.array(z0, float).ravel(),
                    np.zeros(self.nq), self.outputs(x0, z0, p, t0))
        X, Z, Q = self._call(self._shot, self._fast["shot"], np.ones(1), x0, z0, p, T, t0)
        x, z, q = X[:, -1], Z[:, -1], Q[:, -1]
        return x, z, q, self.outputs(x, z, p, t0 + T)

    def outputs(self, x, z, p, t: float = 0.0) -> np.ndarray:
        """All outputs (signals, guards, rates) at one point (x, z, p) at the time t (s)."""
        return self._fast["out"](x, z, p, *self._time(t))[0].ravel()


class _MainThreadKept(io.TextIOBase):
    """sys.stderr during an integrator call of the main thread: the main thread's writes go
    to `kept`, every other thread's to the stream it replaced (`printed`)."""

    def __init__(self, kept: io.StringIO, printed):
        self.kept, self.printed = kept, printed

    def write(self, text: str) -> int:
        """Keep `text` (the main thread) or pass it on (another thread)."""
        if threading.current_thread() is threading.main_thread():
            return self.kept.write(text)
        return self.printed.write(text)

    def flush(self) -> None:
        """Flush the stream passed on to."""
        self.printed.flush()


class EventLocationError(RuntimeError):
    """Event location failed on a bracket: none of its guards falls from > 0 to <= 0 at the
    single-point outputs (the grid's outputs, another Function, can round a guard at zero
    the other way), or the root did not converge in the shots allowed. A RuntimeError: the
    hybrid loop turns it into a SimulationError carrying the partial result.

    Parameters
    ----------
    message : str
    t : float or None
        Start of the bracket (s; None when the caller of `locate` gave no origin).
    x : numpy.ndarray or None
        The differential state there.
    guards : list of str
        The guards being located (output names, or output indices as strings).
    """

    def __init__(self, message: str, t: float | None, x: np.ndarray | None,
                 guards: list[str]):
        where = "" if t is None else f" from t = {t:.9f} s"
        super().__init__(f"event location{where} ({', '.join(guards) or 'no guard'}): "
                         f"{message}")
        self.t, self.x, self.guards = t, x, guards


@dataclass
class Located:
    """An event found at time t (s, relative to the shot origin) with the state after it."""

    guard: int
    t: float
    x: np.ndarray
    z: np.ndarray
    q: np.ndarray
    y: np.ndarray
    shots: int


def first_crossing(values: np.ndarray, previous: np.ndarray, active: np.ndarray) -> int | None:
    """Index of the first sample k where an active guard falls from > 0 to <= 0
    (`values` (n_guard, N), `previous` the guard values before sample 0)."""
    before = np.concatenate((previous[:, None], values[:, :-1]), axis=1)
    hits = (before > 0.0) & (values <= 0.0) & active[:, None]
    cols = np.flatnonzero(hits.any(axis=0))
    return int(cols[0]) if cols.size else None


def _first_estimate(k: int, h: float, g_a: np.ndarray, g_b: np.ndarray,
                    rates: dict[int, int]) -> float:
    """Root of guard k in (0, h]: the cubic Hermite interpolant of its values and rates at
    both ends when the rates are known (error ~h⁴), else the linear interpolant."""
    fa, fb = g_a[k], g_b[k]
    s = fa / (fa - fb) if fa != fb else 1.0
    if k not in rates:
        return h * s
    da, db = h * g_a[rates[k]], h * g_b[rates[k]]
    # p(s) = fa h00 + da h10 + fb h01 + db h11 on s ∈ [0, 1]
    for _ in range(8):
        s2, s3 = s * s, s * s * s
        p = (fa * (2 * s3 - 3 * s2 + 1) + da * (s3 - 2 * s2 + s) + fb * (-2 * s3 + 3 * s2)
             + db * (s3 - s2))
        dp = (fa * (6 * s2 - 6 * s) + da * (3 * s2 - 4 * s + 1) + fb * (-6 * s2 + 6 * s)
              + db * (3 * s2 - 2 * s))
        if dp == 0.0:
            break
        s_new = s - p / dp
        if not 0.0 <= s_new <= 1.0:
            return h * (fa / (fa - fb) if fa != fb else 1.0)
        if abs(s_new - s) < 1e-15:
            s = s_new
            break
        s = s_new
    return h * s


def locate_in_chunk(dae: ScaledDAE, p: np.ndarray, t: np.ndarray, X: np.ndarray,
                    Z: np.ndarray, k: int, before: tuple, guard_idx: np.ndarray,
                    active: np.ndarray, tol: float) -> tuple[float, Located]:
    """Locate the event that first_crossing found at sample k of a chunk (times t (s, the
    DAE's time), states X, Z on the output grid): shoot from the sample before it, or from
    `before` =
    (t, x, z, y), the point preceding sample 0, when k == 0. Returns (t_a, Located) with
    Located's time and quadratures relative to the shot's start t_a."""
    if k == 0:
        t_a, x_a, z_a, y_a = before
    else:
        t_a, x_a, z_a = t[k - 1], X[:, k - 1], Z[:, k - 1]
        y_a = dae.outputs(x_a, z_a, p, t_a)          # with the guard rates
    y_b = dae.outputs(X[:, k], Z[:, k], p, t[k])
    guards = [int(guard_idx[j]) for j in np.flatnonzero(active & (y_a[guard_idx] > 0)
                                                        & (y_b[guard_idx] <= 0))]
    if not guards:
        # the grid saw a guard fall at sample k, the single-point outputs at its ends do not:
        # name the active guard nearest zero there
        near = min((int(guard_idx[j]) for j in np.flatnonzero(active)),
                   key=lambda g: min(abs(y_a[g]), abs(y_b[g])))
        raise EventLocationError(
            f"no active guard falls from > 0 to <= 0 over ({t_a:.9f}, {t[k]:.9f}] s at the "
            f"interval's ends, though one did on the output grid ({dae.output_names[near]}: "
            f"{y_a[near]:.3e} to {y_b[near]:.3e})", t_a, np.array(x_a),
            [dae.output_names[near]])
    return t_a, locate(lambda s: dae.shot(x_a, z_a, p, s, t_a), guards, t[k] - t_a, y_a, y_b,
                       tol,
                       rates=dae.rates, origin=(t_a, x_a),
                       names=[dae.output_names[g] for g in guards])


def locate(shoot: Callable[[float], tuple], guards: list[int], t_b: float,
           g_a: np.ndarray, g_b: np.ndarray, tol: float,
           rates: dict[int, int] | None = None, max_shots: int = 60,
           origin: tuple[float, np.ndarray] | None = None,
           names: list[str] | None = None) -> Located:
    """Earliest root among `guards` in (0, t_b], each falling from g_a > 0 to g_b <= 0.

    shoot(t) -> (x, z, q, y): the state at t after the bracket start (y: all outputs; the
    guards and their time derivatives indexed by output position). rates maps a guard to
    the output holding its time derivative: those guards use safeguarded Newton, the
    others an Illinois-modified regula falsi; both keep a bracket, and a guard with a rate
    stops early at a point past its root whose Newton step back is below 0.8 tol (often
    the first shot, aimed just past the interpolated root). A guard found to have
    fallen before the current candidate replaces it. The state returned lies on the far
    side of the root (guard <= 0), within tol (s) of it.

    origin, the bracket's start (t in s, x), and names, the guards' names, only go into an
    EventLocationError: raised when `guards` is empty or a root does not converge within
    max_shots.
    """
    labels = names if names is not None else [str(k) for k in guards]
    t_origin, x_origin = origin if origin is not None else (None, None)
    if not guards:
        raise EventLocationError("no guard to locate", t_origin, x_origin, labels)
    rates = rates or {}
    best: Located | None = None
    hi_t, hi_state = t_b, None
    remaining = list(guards)
    shots = 0
    while remaining:
        # the guard whose linear-interpolated root in (0, hi_t] comes first
        est = {k: _first_estimate(k, hi_t, g_a, g_b, rates) for k in remaining}
        k = min(est, key=est.get)
        remaining.remove(k)
        a, b, fa, fb = 0.0, hi_t, g_a[k], g_b[k]
        state_b = hi_state
        side = 0
        t = est[k] + 0.4 * tol     # just past the estimate: one shot when it is exact
        while b - a > tol and shots < max_shots:
            t = min(max(t, a + 0.25 * tol), b - 0.25 * tol)   # strictly inside
            st = shoot(t)
            shots += 1
            f = st[3][k]
            if f > 0.0:
                a, fa = t, f
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb, state_b = t, f, st
                if side == 1:
                    fa *= 0.5
                side = 1
            rate = st[3][rates[k]] if k in rates else 0.0
            if f <= 0.0 and rate < 0.0 and f / rate <= 0.8 * tol:
                # past the root, and the Newton step back to it is below 0.8 tol: the root
                # lies in [t − 0.8 tol, t] (the step's own error is ~(f/rate)² |g''/g'|)
                a = max(a, b - 0.9 * tol)
                break
            t_newton = t - f / rate if rate != 0.0 else math.nan
            if a < t_newton < b:
                t = t_newton + 0.4 * tol     # just past the root: the next shot ends it
            else:
                t = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if b - a > tol:
            raise EventLocationError(f"did not converge to {tol} s in {max_shots} shots "
                                     f"(bracket width {b - a:.3e} s)", t_origin, x_origin,
                                     labels)
        if state_b is None:
            state_b = shoot(b)
            shots += 1
        best = Located(k, b, *state_b, shots=shots)
        hi_t, hi_state = b, state_b
        # any other guard already fallen at the candidate? then it came earlier
        remaining = [j for j in remaining if best.y[j] <= 0.0]
        if remaining:
            g_b = g_b.copy()
            for j in remaining:
                g_b[j] = best.y[j]
    best.shots = shots
    return best
