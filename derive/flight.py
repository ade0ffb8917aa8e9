"""The Detailed Model's hip torque laws: the flight PD (5), the program's tracking law that
generalises it, and the flight under (5) that the robust x-MP-II predicts from a measured
liftoff (the apex it will reach).

Notation as in detailed_model: q = [l, γ, x_ft, y_ft] (m, rad, m, m), state x = [q, q̇];
`program` = [γ_td (rad), k_p (Nm/rad), k_d (Nms/rad)], the flight PD's target and gains;
`params` = [M, m_l, I_l, L, k, b_l, b_h, g]; tau_max the hip torque limit (Nm). In flight the
ground forces are zero, so H q̈ + V = [0, τ, 0, 0] of (26), (A.1)-(A.3).

`flight_pd_torque` is Eq. (5) saturated at τ_max (SymPy). `tracking_torque` is the law of a
program that varies in time, τ = τ_ff + k_p (γ_ref − γ) + k_d (γ̇_ref − γ̇) saturated at
τ_max, the torque inside the simulator's DAE in every phase: with τ_ff = 0, γ_ref = γ_td,
γ̇_ref = 0 it is (5), which `checks` verifies symbolically. `dm_flight_prediction` integrates
the derived model in flight: a fixed-step RK4 scheme (FLIGHT_STEP_S, FLIGHT_STEPS steps)
over dm_terms and flight_pd_torque, composed in CasADi (a numerical scheme has no SymPy
form), and checked against a numpy RK4 of the SymPy H, V on an eight times finer step.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from derive import paper
from derive.section import Check, FunctionSpec, compare

FLIGHT_STEP_S = 5e-4
"""Step of the flight prediction (s, fixed-step RK4; the leg's ~330 rad/s extension mode
needs ω h ≪ 1)."""
FLIGHT_STEPS = 600
"""Steps of the flight prediction (0.3 s: beyond any apex of these gaits)."""
REFERENCE_REFINEMENT = 8
"""The reference integration's step is FLIGHT_STEP_S / REFERENCE_REFINEMENT."""
REFERENCE_TOL = {"body_y": 1e-8, "body_ydot": 3e-6, "body_xdot": 1e-6}
"""Largest difference to the reference (m, m/s) over the first tenth of the prediction (the
scheme's own error, measured: 1.9e-9 m, 7.0e-7 m/s, 1.2e-7 m/s on the fast leg swing)."""
STATE_TOL = (1e-7, 5e-5)
"""The same for q (m, rad) and q̇ (m/s, rad/s) (measured: 3.4e-8 and 1.3e-5, in l̇)."""


def _saturated(tau: sp.Expr, tau_max: sp.Symbol) -> sp.Expr:
    """τ clipped to [−τ_max, τ_max]."""
    return sp.Max(-tau_max, sp.Min(tau_max, tau, evaluate=False), evaluate=False)


def pd_torque_spec() -> FunctionSpec:
    """Eq. (5), τ = k_p (γ_td − γ) − k_d γ̇, saturated at ±τ_max."""
    gamma, gammadot = sp.symbols("gamma gamma_dot", real=True)
    gamma_td, kp, kd = sp.symbols("gamma_td k_p k_d", real=True)
    tau_max = sp.Symbol("tau_max", positive=True)
    tau = kp * (gamma_td - gamma) - kd * gammadot                                    # (5)
    return FunctionSpec(
        "flight_pd_torque",
        [("gamma", gamma), ("gamma_dot", gammadot),
         ("program", sp.Matrix([gamma_td, kp, kd])), ("tau_max", tau_max)],
        [("tau", _saturated(tau, tau_max))],
        "Eq. (5): the flight PD's hip torque (Nm) k_p (γ_td − γ) − k_d γ̇ saturated at "
        "±tau_max; gamma (rad), gamma_dot (rad/s), program = [γ_td (rad), k_p (Nm/rad), "
        "k_d (Nms/rad)], tau_max (Nm).")


def tracking_torque_spec() -> FunctionSpec:
    """The program's law, τ = τ_ff + k_p (γ_ref − γ) + k_d (γ̇_ref − γ̇), saturated at ±τ_max:
    (5) generalised to a feed-forward torque and a leg-angle reference that vary in time."""
    gamma, gammadot = sp.symbols("gamma gamma_dot", real=True)
    tau_ff, gamma_ref, gamma_ref_dot = sp.symbols("tau_ff gamma_ref gamma_ref_dot", real=True)
    kp, kd = sp.symbols("k_p k_d", real=True)
    tau_max = sp.Symbol("tau_max", positive=True)
    tau = tau_ff + kp * (gamma_ref - gamma) + kd * (gamma_ref_dot - gammadot)
    spec = FunctionSpec(
        "tracking_torque",
        [("gamma", gamma), ("gamma_dot", gammadot),
         ("reference", sp.Matrix([tau_ff, gamma_ref, gamma_ref_dot])),
         ("gains", sp.Matrix([kp, kd])), ("tau_max", tau_max)],
        [("tau", _saturated(tau, tau_max))],
        "The hip torque (Nm) of a program: tau_ff + k_p (γ_ref − γ) + k_d (γ̇_ref − γ̇) "
        "saturated at ±tau_max; (5) for tau_ff = 0, γ_ref = γ_td, γ̇_ref = 0. gamma (rad), "
        "gamma_dot (rad/s), reference = [tau_ff (Nm), γ_ref (rad), γ̇_ref (rad/s)], gains = "
        "[k_p (Nm/rad), k_d (Nms/rad)], tau_max (Nm).")
    spec.derivative_order = 2    # inside the simulator's integrators (section.inside_integrators)
    return spec


def checks(pd: FunctionSpec, tracking: FunctionSpec) -> list[Check]:
    """(5) as printed against `flight_pd_torque`, and against `tracking_torque` at τ_ff = 0,
    γ_ref = γ_td, γ̇_ref = 0; both unsaturated (τ_max → ∞), since both clip alike."""
    gamma, gammadot, (gamma_td, kp, kd), tau_max = (value for _, value in pd.inputs)
    printed = paper.flight_pd(gamma=gamma, gamma_dot=gammadot, gamma_td=gamma_td, kp=kp, kd=kd)
    g, gd, (tau_ff, gamma_ref, gamma_ref_dot), (kp_t, kd_t), tau_max_t = (
        value for _, value in tracking.inputs)
    reduced = tracking.outputs[0][1].subs({tau_ff: 0, gamma_ref: gamma_td, gamma_ref_dot: 0,
                                           g: gamma, gd: gammadot, kp_t: kp, kd_t: kd,
                                           tau_max_t: sp.oo})
    return [
        compare("(5) flight PD", printed, pd.outputs[0][1].subs(tau_max, sp.oo)),
        compare("(5) from the tracking law", printed, reduced,
                "τ_ff = 0, γ_ref = γ_td, γ̇_ref = 0 in τ_ff + k_p (γ_ref − γ) + "
                "k_d (γ̇_ref − γ̇)"),
    ]


def prediction_spec(terms: FunctionSpec, pd: FunctionSpec, points: FunctionSpec,
                    param_names: list[str]) -> FunctionSpec:
    """dm_flight_prediction composed from the derived dm_terms, flight_pd_torque, dm_points."""
    return FunctionSpec(
        "dm_flight_prediction",
        [("x0", None), ("program", None), ("params", None), ("tau_max", None)],
        [("states", None), ("body_y", None), ("body_ydot", None), ("body_xdot", None)],
        "The Detailed Model's flight from x0 = [q, q̇] (8) under the flight PD (5) saturated "
        "at tau_max (Nm), program = [γ_td (rad), k_p (Nm/rad), k_d (Nms/rad)], params as "
        f"dm_terms: H q̈ + V = [0, τ, 0, 0] (26) by fixed-step RK4, {FLIGHT_STEPS} steps of "
        f"{FLIGHT_STEP_S:g} s. Outputs after each step: states (8 × {FLIGHT_STEPS}), the body's "
        "height body_y (m), vertical and forward speeds body_ydot, body_xdot (m/s) "
        f"(1 × {FLIGHT_STEPS}), Eqs. (24), (25). Checked against a numpy RK4 of the SymPy "
        f"H, V on a {REFERENCE_REFINEMENT} times finer step.",
        param_names={"params": param_names}, derivative_order=0,
        compose=lambda: _compose(terms, pd, points),
        reference=lambda fn: _reference_check(fn, terms, pd))


def _compose(terms: FunctionSpec, pd: FunctionSpec, points: FunctionSpec) -> ca.Function:
    from derive.emit import to_casadi  # emit imports the sections, which import this module
    H_V, torque, kinematics = to_casadi(terms), to_casadi(pd), to_casadi(points)
    x, prog = ca.SX.sym("x", 8), ca.SX.sym("program", 3)
    params, tau_max = ca.SX.sym("params", 8), ca.SX.sym("tau_max")

    def rate(state):
        q, qdot = state[:4], state[4:]
        H, V = H_V(q, qdot, params)
        tau = torque(q[1], qdot[1], prog, tau_max)
        return ca.vertcat(qdot, ca.solve(H, ca.vertcat(0, tau, 0, 0) - V))   # (26)

    h = FLIGHT_STEP_S
    k1 = rate(x)
    k2 = rate(x + h / 2 * k1)
    k3 = rate(x + h / 2 * k2)
    k4 = rate(x + h * k3)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    body_pos, body_vel = kinematics(x_next[:4], x_next[4:], params)[:2]
    step = ca.Function("dm_flight_step", [x, prog, params, tau_max],
                       [x_next, body_pos[1], body_vel[1], body_vel[0]])
    steps = step.mapaccum("dm_flight_steps", FLIGHT_STEPS, [0], [0])
    x0, p0 = ca.MX.sym("x0", 8), ca.MX.sym("program", 3)
    par, tmax = ca.MX.sym("params", 8), ca.MX.sym("tau_max")
    out = steps(x0, p0, par, tmax)
    return ca.Function("dm_flight_prediction", [x0, p0, par, tmax], list(out),
                       ["x0", "program", "params", "tau_max"],
                       ["states", "body_y", "body_ydot", "body_xdot"])


def _reference_check(fn: ca.Function, terms: FunctionSpec, pd: FunctionSpec) -> None:
    """fn against a numpy RK4 of the SymPy H, V and (5) on a finer step, from liftoff states
    of the Table 4 robot (fast and slow leg swings)."""
    q_syms = list(terms.inputs[0][1]) + list(terms.inputs[1][1]) + list(terms.inputs[2][1])
    H_V = sp.lambdify(q_syms, [terms.outputs[0][1], terms.outputs[1][1]], "numpy")
    pd_syms = [pd.inputs[0][1], pd.inputs[1][1], *pd.inputs[2][1], pd.inputs[3][1]]
    torque = sp.lambdify(pd_syms, pd.outputs[0][1], "numpy")
    params = [4.0, 0.5, 0.00325, 0.3, 12000.0, 3.0, 0.2, 9.81]
    cases = [([0.299, -0.25, 0.1, 0.001, 0.05, -1.0, 0.7, 0.5], [0.15, 150.0, 2.4]),
             ([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.2], [0.0, 150.0, 2.4])]
    for x0, program in cases:
        def rate(x, program=program):
            q, qdot = x[:4], x[4:]
            H, V = (np.array(a, dtype=float) for a in H_V(*q, *qdot, *params))
            tau = torque(q[1], qdot[1], *program, 4.0)
            return np.concatenate([qdot, np.linalg.solve(H, np.array([0, tau, 0, 0]) - V.ravel())])
        x, h = np.array(x0, dtype=float), FLIGHT_STEP_S / REFERENCE_REFINEMENT
        ref = []
        for _ in range(FLIGHT_STEPS // 10):   # the first tenth: the fast leg transient
            for _ in range(REFERENCE_REFINEMENT):
                k1 = rate(x)
                k2 = rate(x + h / 2 * k1)
                k3 = rate(x + h / 2 * k2)
                k4 = rate(x + h * k3)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            ref.append(x.copy())
        ref = np.array(ref).T
        states = np.array(fn(x0, program, params, 4.0)[0])[:, :ref.shape[1]]
        l, gamma, y_ft = ref[0], ref[1], ref[3]
        ldot, gammadot, xdot_ft, ydot_ft = ref[4], ref[5], ref[6], ref[7]
        expected = {"body_y": y_ft + l * np.cos(gamma),                              # (25)
                    "body_ydot": ydot_ft + ldot * np.cos(gamma) - l * gammadot * np.sin(gamma),
                    "body_xdot": xdot_ft - ldot * np.sin(gamma) - l * gammadot * np.cos(gamma)}
        got = dict(zip(("body_y", "body_ydot", "body_xdot"),
                       (np.array(v).ravel()[:ref.shape[1]] for v in fn(x0, program, params,
                                                                       4.0)[1:]), strict=True))
        err = np.abs(states - ref).max(axis=1)
        if not (err[:4] <= STATE_TOL[0]).all() or not (err[4:] <= STATE_TOL[1]).all():
            raise ArithmeticError(f"dm_flight_prediction: states differ from the reference by "
                                  f"{err.tolist()}")
        for name, tol in REFERENCE_TOL.items():
            err = float(np.abs(got[name] - expected[name]).max())
            if err > tol:
                raise ArithmeticError(f"dm_flight_prediction.{name}: {err:.3g} from the "
                                      f"reference (tolerance {tol:g})")
