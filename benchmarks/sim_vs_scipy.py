"""Benchmark: 3 s of DM hopping, our simulator vs scipy Radau.

Same model, controller and tolerances on both sides: the Detailed Model on the soft and
the stiff Table-3 grounds (Hunt–Crossley there: a = 0), the fixed flight PD (5) to a
constant γ_td and a constant stance torque (PROGRAMS), static + Coulomb friction with
the stick constraint ẍ_ft = 0, rtol 1e-6, atol 1e-9.

Ours: monopod.sim with its defaults (SimOptions(rtol, atol): IDAS on the implicit
DAE, own event location to 1e-9 s) and with solver="cvodes" (CVODES Adams on the explicit
ODE form), side by side against the same baseline; its integrators are built once per
session, outside the timing; the timed run does not read step counts (count_steps=False),
the steps printed come from the same run made untimed before (the warm-up call).

Timing: every side makes one untimed warm-up call (the baseline WARM_UP_S of simulated
time), then `repeats` rounds, each per terrain the baseline then each of ours (a sample of
ours is the mean of RUNS_PER_SAMPLE runs back to back). A round gives one pair ratio per
variant, soft + stiff baseline time over soft + stiff time of ours; the speed-up printed is
the median of the rounds' ratios with their min–max, then the same median in CPU time
(process_time: the two differ when other processes had the core), the wall times in the
table the median of the samples.

The baseline is what one writes first: `scipy.integrate.solve_ivp(method="Radau")` on a
numpy right-hand side (H, V lambdified by SymPy from derive.detailed_model, the
derivation generated/ comes from, checked against the generated dm_terms below; q̈ by
numpy.linalg.solve, F_t in stick from a 5×5 solve), no Jacobian supplied (Radau builds it
by finite differences), terminal events located by solve_ivp's own root finder, one
solve_ivp call (a restart) per phase. (lambdify's code takes ~6 µs per H, V evaluation where
a hand-typed numpy version took ~3.6 µs: the baseline runs ~9 % slower than with the
transcription of (A.1)-(A.2) it replaced.)

The gait: a fixed controller is not stable (forward speed deviations grow ~1.4× per gait),
so both runs start on a periodic orbit of the model, found by `periodic_orbit`: (γ_td, τ_s)
by fsolve so that the first apex-to-apex gait from (0.35 m, 0.5 m/s) returns to it, then
the full apex state (q, q̇) by fsolve on the apex-to-apex map, both with ours at rtol 1e-10
(PROGRAMS, APEX_STATES). On that orbit the difference between two integrations still grows
by the orbit's multiplier, but not by drifting into another gait.

Prints a table per terrain: wall times, steps, the worst event-time disagreement (ours vs
scipy), each method's event-time error against a reference (ours at rtol 1e-10, itself
checked against scipy Radau at rtol 1e-10), and under each of our runs where its wall
time went (SimResult.stats' time_split_s and split_counts: integrator steps, restarts and
resets, event location and its shots, Python in the loop, recording) with the share
outside the integrator calls; then the speed-up ratios (baseline time / ours): CVODES on
the line before last, the default solver IDAS on the last line. Before them, the
floor of the default runs: their IDAS steps times the cost of one step in an uninterrupted
call (idas_step_cost), the time they would take with no restart, event location or Python.
Run: `python -m benchmarks.sim_vs_scipy`.
"""
from __future__ import annotations

import functools
import gc
import math
import statistics
import time
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks._pairs import REPEATS, describe, standalone

DURATION = 3.0
# (γ_td (rad), τ_s (Nm)) and the apex state [l, γ, y_ft, l̇, γ̇, ẋ_ft, ẏ_ft] (x_ft = 0) of a
# periodic gait per terrain, from periodic_orbit() (apex ≈ 0.35 m, 0.51 m/s)
PROGRAMS = {"soft": (0.15930333, -3.8558253), "stiff": (0.09785397, -2.33413286)}
APEX_STATES = {
    "soft": (0.30009759428844013, 0.15938322339284086, 0.05519202558642328,
             -0.060438483164252745, -0.0010996722146931824, 0.5035726285352834,
             0.0596200670253658),
    "stiff": (0.3004021461861731, 0.09790342464782652, 0.0515763964500296,
              -0.06787430481034556, -0.002619430545528607, 0.49903732924033306,
              0.0674723538853825)}
H0, XDOT0 = 0.35, 0.5
RTOL, ATOL = 1e-6, 1e-9
V_STICK = 1e-4
KINDS = ("touchdown", "foot_off", "apex", "slip_to_stick", "stick_to_slip")
WARM_UP_S = 0.5
"""Simulated time (s) of the baseline's untimed warm-up run (more than a gait)."""
RUNS_PER_SAMPLE = 3
"""Our runs per timed sample, back to back (ours takes ~0.1 s, the baseline ~3 s)."""


def initial_state(terrain_name: str) -> np.ndarray:
    """[q, q̇] at the periodic gait's apex."""
    l, gam, y_ft, *qd = APEX_STATES[terrain_name]
    return np.array([l, gam, 0.0, y_ft, *qd])


def periodic_orbit(robot, terrain) -> tuple[tuple[float, float], np.ndarray]:
    """How PROGRAMS and APEX_STATES were found (not run by the benchmark; ~2 s)."""
    from scipy.optimize import fsolve

    from monopod import sim as S
    from monopod.controllers.base import Targets
    from monopod.controllers.pd import FixedPDController
    opt = S.SimOptions(rtol=1e-10, atol=1e-12)

    def next_apex(program, x0, duration):
        ctrl = FixedPDController(gamma_td=program[0], stance_torque=program[1])
        r = S.simulate(robot, terrain, ctrl, S.DMState(tuple(x0[:4]), tuple(x0[4:])),
                       duration, Targets(0.33, 0.8), options=opt)
        t_lo = r.event_times("liftoff")[0]
        return next(e for e in r.events_of("apex") if e.t > t_lo)

    x_start = np.r_[np.array(S.flight_state(robot, H0, XDOT0).q),
                    S.flight_state(robot, H0, XDOT0).qdot]
    program = fsolve(lambda v: [next_apex(v, x_start, 0.9).info["height"] - H0,
                                next_apex(v, x_start, 0.9).info["speed"] - XDOT0],
                     [0.08, -1.0], epsfcn=1e-6)

    def apex_map(u):
        e = next_apex(program, np.r_[u[0], u[1], 0.0, u[2], u[3:]], 0.6)
        return np.r_[e.q[0], e.q[1], e.q[3], e.qdot] - u

    e = next_apex(program, x_start, 0.9)
    u = fsolve(apex_map, np.r_[e.q[0], e.q[1], e.q[3], e.qdot], epsfcn=1e-8)
    return (float(program[0]), float(program[1])), u


# --- the baseline model in numpy, lambdified from the derivation ---------------------------

@functools.cache
def numpy_model():
    """(terms, body_vy): numpy functions built by sympy.lambdify from derive.detailed_model
    (the same Lagrangian derivation that generated/ comes from, not a transcription of the
    printed (A.1)-(A.2)): terms(q, q̇, p) -> (H (4, 4), V (4,)) of H q̈ + V = T (dm_terms);
    body_vy(q, q̇, p) -> the body's vertical speed (dm_points, Eq. (25));
    p = [M, m_l, I_l, L, k, b_l, b_h, g]."""
    import sympy as sp

    from derive import detailed_model
    specs = {f.name: f for f in detailed_model.derive().functions}
    args = [list(sym) for _, sym in specs["dm_terms"].inputs]        # q, qdot, params
    (_, H), (_, V) = specs["dm_terms"].outputs
    # scalar math functions (math.sin, ...) and numpy arrays; cse: common subexpressions
    hv = sp.lambdify(args, [H, list(V)], ["math", "numpy"], cse=True)
    points = dict(specs["dm_points"].outputs)
    vy = sp.lambdify(args, points["body_vel"][1], ["math", "numpy"], cse=True)

    def terms(q, qd, p):
        Hn, Vn = hv(q, qd, p)
        return Hn, np.array(Vn)
    return terms, vy


class Baseline:
    """Hybrid DM with solve_ivp Radau, one integration per phase, terminal events."""

    def __init__(self, robot, terrain, rtol=RTOL, atol=ATOL):
        self.rtol, self.atol = rtol, atol
        self.gamma_td, self.stance_torque = PROGRAMS[terrain.name]
        self.p = robot.vector()
        self.tau_max = robot.tau_max
        self.kg, self.bg, self.n = terrain.k_g, terrain.b_g, terrain.n
        self.mu_s, self.mu_c = terrain.mu_s, terrain.mu_c
        self.terms, self.vy = numpy_model()     # built once, outside the timing
        self.steps = 0
        self.events: dict[str, list[float]] = {k: [] for k in KINDS}

    def torque(self, x, pd):
        if pd:
            tau = 150.0 * (self.gamma_td - x[1]) - 2.4 * x[5]    # (5)
        else:
            tau = self.stance_torque
        return min(max(tau, -self.tau_max), self.tau_max)

    def force(self, x):
        pen = -x[3]
        return (self.kg + self.bg * -x[7]) * max(pen, 0.0) ** self.n if pen > 0 else 0.0

    def accel(self, x, mode, pd, s):
        """(q̈, F_g, F_t) in mode 'flight' | 'slip' | 'stick'."""
        q, qd = x[:4], x[4:]
        H, V = self.terms(q, qd, self.p)
        tau = self.torque(x, pd)
        if mode == "flight":
            return np.linalg.solve(H, np.array([0, tau, 0, 0]) - V), 0.0, 0.0
        Fg = self.force(x)
        if mode == "slip":
            Ft = -s * self.mu_c * Fg
            return np.linalg.solve(H, np.array([0, tau, Ft, Fg]) - V), Fg, Ft
        A = np.zeros((5, 5))
        A[:4, :4] = H
        A[2, 4] = -1.0
        A[4, 2] = 1.0
        sol = np.linalg.solve(A, np.r_[np.array([0, tau, 0, Fg]) - V, 0.0])
        return sol[:4], Fg, sol[4]

    def run(self, x0, duration=DURATION):
        t, x = 0.0, np.array(x0, float)
        mode, pd, s = "flight", True, 1.0
        while t < duration - 1e-12:
            m, p_, s_ = mode, pd, s

            def rhs(_t, y, m=m, p_=p_, s_=s_):   # this mode's dynamics, bound now
                return np.r_[y[4:], self.accel(y, m, p_, s_)[0]]

            evs = self.guards(m, s_, p_)
            sol = solve_ivp(rhs, (t, duration), x, method="Radau", rtol=self.rtol, atol=self.atol,
                            events=[e for _, e in evs])
            self.steps += len(sol.t) - 1
            if sol.status == -1:
                raise RuntimeError(sol.message)
            # apex does not change the mode: recorded, not terminal (and not at the start)
            self.events["apex"] += ([te for te in sol.t_events[-1] if te > t]
                                    if m == "flight" else [])
            hit = [(te[0], k, ye[0])
                   for (k, _), te, ye in zip(evs, sol.t_events, sol.y_events, strict=True)
                   if len(te) and k != "apex"]
            if not hit:
                break
            t, kind, x = min(hit, key=lambda h: h[0])
            x = np.array(x)
            if kind == "touchdown":
                self.events["touchdown"].append(t)
                pd = False
                v = x[6]
                mode, s = ("slip", math.copysign(1.0, v)) if abs(v) >= V_STICK else ("stick", 1.0)
                if mode == "stick":
                    mode, s = self.check_stick(x, pd, s)
            elif kind in ("stick", "rev"):
                self.events["slip_to_stick"].append(t)
                H, _ = self.terms(x[:4], x[4:], self.p)
                w = np.linalg.solve(H, np.eye(4)[2])
                x[4:] = x[4:] + w * (-x[6] / w[2])
                x[6] = 0.0
                mode, s = self.check_stick(x, pd, s)
            elif kind in ("cone_p", "cone_m"):
                self.events["stick_to_slip"].append(t)
                mode, s = "slip", (1.0 if kind == "cone_m" else -1.0)
            elif kind == "foot_off":
                self.events["foot_off"].append(t)
                mode = "flight"
                pd = self.vy(x[:4], x[4:], self.p) > 0.0 or pd    # body moving up, (25)
        return self.events

    def check_stick(self, x, pd, s):
        _, Fg, Ft = self.accel(x, "stick", pd, s)
        if abs(Ft) > self.mu_s * Fg:
            return "slip", -math.copysign(1.0, Ft)
        return "stick", s

    def guards(self, mode, s, pd):
        """(kind, terminal event function) pairs; each event is a fall through zero."""
        def ev(f, terminal=True):
            f.terminal, f.direction = terminal, -1
            return f
        body_vy = lambda y: self.vy(y[:4], y[4:], self.p)
        if mode == "flight":
            return [("touchdown", ev(lambda t, y: y[3])),
                    ("apex", ev(lambda t, y: body_vy(y), terminal=False))]
        out = [("foot_off", ev(lambda t, y: -y[3]))]
        if mode == "slip":
            out += [("stick", ev(lambda t, y: s * y[6] - V_STICK)),
                    ("rev", ev(lambda t, y: s * y[6] + V_STICK))]
        else:
            def cone(sign):
                def f(t, y):
                    _, Fg, Ft = self.accel(y, "stick", pd, s)
                    return self.mu_s * Fg - sign * Ft
                return f
            out += [("cone_p", ev(cone(1.0))), ("cone_m", ev(cone(-1.0)))]
        return [*out, ("apex", ev(lambda t, y: 1.0, terminal=False))]


# --- the benchmark ------------------------------------------------------------------------

def _check_terms(robot) -> float:
    """Largest difference between the numpy H, V and the generated dm_terms."""
    from monopod import functions
    fn = functions.load("dm_terms")
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(20):
        q = np.r_[rng.uniform(0.2, 0.3), rng.uniform(-0.5, 0.5), rng.normal(size=2)]
        qd = rng.normal(size=4)
        H, V = fn(q, qd, robot.vector())
        Hn, Vn = numpy_model()[0](q, qd, robot.vector())
        worst = max(worst, np.abs(np.array(H) - Hn).max(), np.abs(np.array(V).ravel() - Vn).max())
    return worst


def ours(robot, terrain, rtol=RTOL, atol=ATOL, **options):
    """Our run, built and warmed up: (timed, counted, build). timed() runs it
    (count_steps=False) RUNS_PER_SAMPLE times back to back and returns (result, mean wall
    time, mean CPU time per run (s)); counted: the same run with step counts, made once
    untimed (counting costs ~10 % of the run), which is also the warm-up call; build: the
    one-off build time (s). options: SimOptions fields (solver, ...)."""
    from monopod import sim as S
    from monopod.controllers.base import Targets
    from monopod.controllers.pd import FixedPDController
    from monopod.sim.dm_dae import dm_structures
    opt = S.SimOptions(rtol=rtol, atol=atol, count_steps=False, **options)
    x0 = initial_state(terrain.name)
    ini = S.DMState(tuple(x0[:4]), tuple(x0[4:]))
    gamma_td, stance_torque = PROGRAMS[terrain.name]
    ctrl = FixedPDController(gamma_td=gamma_td, stance_torque=stance_torque)
    started = time.perf_counter()
    dm_structures(opt)              # integrators are built once per session, then reused;
    S.simulate(robot, terrain, ctrl, ini, 0.05, Targets(0.33, 0.8), options=opt)  # first-call setup
    build = time.perf_counter() - started
    counted = S.simulate(robot, terrain, ctrl, ini, DURATION, Targets(0.33, 0.8),
                         options=replace(opt, count_steps=True))

    def timed():
        gc.collect()                # the same garbage collections in every sample
        started, cpu_started = time.perf_counter(), time.process_time()
        for _ in range(RUNS_PER_SAMPLE):
            r = S.simulate(robot, terrain, ctrl, ini, DURATION, Targets(0.33, 0.8), options=opt)
        return (r, (time.perf_counter() - started) / RUNS_PER_SAMPLE,
                (time.process_time() - cpu_started) / RUNS_PER_SAMPLE)
    return timed, counted, build


def timed_baseline(robot, terrain):
    """(Baseline, its events, wall time, CPU time (s)) of one baseline run from the periodic
    orbit's apex (a fresh Baseline: it counts steps and events over its runs)."""
    base = Baseline(robot, terrain)
    gc.collect()
    started, cpu_started = time.perf_counter(), time.process_time()
    events = base.run(initial_state(terrain.name))
    return base, events, time.perf_counter() - started, time.process_time() - cpu_started


def _worst(r, other: dict, until: float = math.inf) -> float:
    """Largest |t_ours − t_other| over events of KINDS (matched by order) before `until`."""
    worst = 0.0
    for kind in KINDS:
        a, b = r.event_times(kind), np.array(other[kind])
        n = min(len(a), len(b))
        if n:
            d = np.abs(a[:n] - b[:n])[a[:n] < until]
            worst = max(worst, float(d.max()) if d.size else 0.0)
    return worst


def overhead(stats: dict) -> float:
    """The fraction of a run's wall time spent outside the integrator calls (chunks and
    shots): restarts, event location besides its shots, Python, recording."""
    split = stats["time_split_s"]
    return 1.0 - (split["integrator"] + split["shots_integrator"]) / stats["wall_time_s"]


def time_split(stats: dict, steps: int) -> str:
    """Where one run's wall time went (SimResult.stats' time_split_s, split_counts), with
    the integrator steps of the same run counted (`steps`)."""
    split, n = stats["time_split_s"], stats["split_counts"]
    location_rest = split["event_location"] - split["shots_integrator"]
    return (f"split of {stats['wall_time_s']:.3f} s: integrator steps {split['integrator']:.3f}"
            f" s ({n['chunks']} chunks, {steps} steps with the shots'), restarts and "
            f"re-initialisation {split['restarts']:.3f} s ({n['chunks']} chunk starts, "
            f"{n['resets']} resets), event location {split['event_location']:.3f} s "
            f"({n['events_located']} events, {n['shots']} shots: {split['shots_integrator']:.3f}"
            f" s integrating, {location_rest:.3f} s around them), Python in the loop "
            f"{split['python']:.3f} s, recording {split['recording']:.3f} s "
            f"({n['recorded_blocks']} blocks); outside the integrator calls "
            f"{100 * overhead(stats):.0f} %")


def idas_step_cost(robot, terrain, flight: float = 0.2, repeats: int = 50) -> float:
    """Wall time (s) per step of the default IDAS integrator in one long call: `flight`
    seconds of flight from the periodic orbit's apex, no restart, no event, no Python in
    between. Times a run's step count, it is the floor of that run's cost."""
    from monopod import sim as S
    from monopod.controllers.base import Targets
    from monopod.controllers.pd import FixedPDController
    from monopod.sim.dm import DetailedModel
    from monopod.sim.dm_dae import dm_structures
    opt = S.SimOptions(rtol=RTOL, atol=ATOL)
    x0 = initial_state(terrain.name)
    gamma_td, stance_torque = PROGRAMS[terrain.name]
    ctrl = FixedPDController(gamma_td=gamma_td, stance_torque=stance_torque)
    run = DetailedModel(robot, terrain, ctrl, S.DMState(tuple(x0[:4]), tuple(x0[4:])),
                        flight, Targets(0.33, 0.8), opt)
    p = run.params(0.0)
    free = dm_structures(opt).structures["free"]
    free.count_steps = True    # a timed run before may have switched the counting off
    z0 = free.consistent_z(x0, p)
    free.chunk(x0, z0, p, flight)
    steps0 = free.n_steps
    started = time.perf_counter()
    for _ in range(repeats):
        free.chunk(x0, z0, p, flight)
    wall = time.perf_counter() - started
    return wall / (free.n_steps - steps0)


# SimOptions per variant; IDAS on the serialized SX Functions is the default
VARIANTS = {"IDAS": {"solver": "idas"}, "CVODES": {"solver": "cvodes"}}
DEFAULT = "IDAS"
RATIOS_SHOWN = ("CVODES", DEFAULT)   # default last


def main(repeats: int = REPEATS) -> None:
    from monopod.params import SOFT, STIFF, TABLE4_ROBOT
    robot = TABLE4_ROBOT
    terrains = (SOFT, STIFF)
    print(f"numpy H, V (lambdified from derive.detailed_model) vs generated dm_terms: "
          f"max difference {_check_terms(robot):.1e}")
    # untimed, before any timing: the accuracy references and every side's warm-up call
    refs, tights, prepared = {}, {}, {}
    floor = 0.0        # the default runs' steps times IDAS's cost per step
    for terrain in terrains:
        Baseline(robot, terrain).run(initial_state(terrain.name), WARM_UP_S)
        refs[terrain.name] = ours(robot, terrain, rtol=1e-10, atol=1e-12)[1]
        tights[terrain.name] = Baseline(robot, terrain, rtol=1e-10, atol=1e-12).run(
            initial_state(terrain.name))
        prepared[terrain.name] = {name: ours(robot, terrain, **options)
                                  for name, options in VARIANTS.items()}
        step_cost = idas_step_cost(robot, terrain)
        floor += prepared[terrain.name][DEFAULT][1].stats["integrator_steps"] * step_cost
    # interleaved pairs: in every round, per terrain, the baseline then each of ours
    base_walls = {t.name: [] for t in terrains}
    base_cpus = {t.name: [] for t in terrains}
    walls = {t.name: {name: [] for name in VARIANTS} for t in terrains}
    cpus = {t.name: {name: [] for name in VARIANTS} for t in terrains}
    baselines, results = {}, {t.name: {} for t in terrains}
    for _ in range(repeats):
        for terrain in terrains:
            base, events, wall, cpu = timed_baseline(robot, terrain)
            baselines[terrain.name] = base, events
            base_walls[terrain.name].append(wall)
            base_cpus[terrain.name].append(cpu)
            for name in VARIANTS:
                results[terrain.name][name], wall, cpu = prepared[terrain.name][name][0]()
                walls[terrain.name][name].append(wall)
                cpus[terrain.name][name].append(cpu)

    worst_all = {v: 0.0 for v in VARIANTS}
    print(f"3 s of DM hopping, rtol {RTOL:g}, atol {ATOL:g}; reference: ours (IDAS) at rtol "
          f"1e-10; wall: the median of {repeats} timed runs (ours: each the mean of "
          f"{RUNS_PER_SAMPLE} back to back), interleaved with the baseline's")
    print(f"{'terrain':7s} {'method':20s} {'wall (s)':>9s} {'steps':>7s} {'calls':>6s} "
          f"{'worst |dt| vs scipy (s)':>24s} {'event error vs reference (s)':>29s}")
    for terrain in terrains:
        base, ev_base = baselines[terrain.name]
        ref, ev_ref = refs[terrain.name], {k: list(refs[terrain.name].event_times(k))
                                           for k in KINDS}
        print(f"{terrain.name:7s} {'scipy Radau':20s} "
              f"{statistics.median(base_walls[terrain.name]):9.3f} {base.steps:7d} "
              f"{'':>6s} {'':>24s} {_worst(ref, ev_base):29.2e}")
        for name in VARIANTS:
            r = results[terrain.name][name]
            _, counted, build = prepared[terrain.name][name]
            worst = _worst(r, ev_base)
            worst_all[name] = max(worst_all[name], worst)
            print(f"{terrain.name:7s} {'ours ' + name:20s} "
                  f"{statistics.median(walls[terrain.name][name]):9.3f} "
                  f"{counted.stats['integrator_steps']:7d} "
                  f"{counted.stats['integrator_calls']:6d} "
                  f"{worst:24.2e} {_worst(r, ev_ref):29.2e}   (build {build:.2f} s once; "
                  f"first second vs scipy {_worst(r, ev_base, 1.0):.1e} s)")
            print("          " + time_split(r.stats, counted.stats["integrator_steps"]))
        counts = [f"{k} {len(r.event_times(k))}/{len(ev_base[k])}" for k in KINDS]
        print(f"        events ours/scipy: {', '.join(counts)}; reference vs scipy Radau at "
              f"rtol 1e-10: {_worst(ref, tights[terrain.name]):.2e} s")
    for name in VARIANTS:
        stats = [results[t.name][name].stats for t in terrains]
        walls_run = sum(st["wall_time_s"] for st in stats)
        outside = sum(overhead(st) * st["wall_time_s"] for st in stats) / walls_run
        print(f"worst event-time disagreement, ours {name} vs scipy: {worst_all[name]:.2e} s "
              f"(target 1e-5 s); outside the integrator calls {100 * outside:.0f} % of the "
              "soft + stiff runs' wall time")
    base_totals = [sum(pair) for pair in zip(*base_walls.values(), strict=True)]
    base_total = statistics.median(base_totals)
    print(f"floor of the default (IDAS) runs: their steps x {step_cost * 1e6:.2f} us per "
          f"IDAS step (one {0.2:g} s flight call, no restart) = {floor:.3f} s, a speed-up of "
          f"at most {base_total / floor:.1f}x with no restart, event location or Python "
          f"(scipy Radau: the median of {repeats} soft + stiff totals, {base_total:.3f} s)")
    base_cpu_totals = [sum(pair) for pair in zip(*base_cpus.values(), strict=True)]
    for name in RATIOS_SHOWN:
        totals = [sum(pair)
                  for pair in zip(*(walls[t.name][name] for t in terrains), strict=True)]
        cpu_totals = [sum(pair)
                      for pair in zip(*(cpus[t.name][name] for t in terrains), strict=True)]
        cpu_ratio = statistics.median(b / o for b, o
                                      in zip(base_cpu_totals, cpu_totals, strict=True))
        label = "the default solver" if name == DEFAULT else "option"
        print(f"speed-up (scipy Radau / ours, soft + stiff), {name} ({label}): "
              + describe([b / o for b, o in zip(base_totals, totals, strict=True)], ".1f", "x")
              + f"; in CPU time {cpu_ratio:.1f}x")


if __name__ == "__main__":
    standalone(main, "3 s of DM hopping, our simulator vs scipy Radau.")
