"""x-MP-II derivation (derive/xmp2.py): Appendix B, the prediction (38), the closed form (42).

Independent references: the paper's printed items (derive/paper_appendix_b.py), symbolic
substitution into (34)–(36), and numerical integrations of (34) with scipy (superposition:
ẏ(T) is affine in cos γ, sin γ and ẏ(0), so four integrations per sample give the exact
ẏ(T; γ) for every γ).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from derive import xmp2
from derive.section import DERIVED, MATCH
from monopod import functions
from monopod.params import TABLE4_ROBOT

G = 9.81


@pytest.fixture(scope="module")
def pred():
    return xmp2.Prediction(xmp2.Inputs.xmp2())


@pytest.fixture(scope="module")
def closed_form(pred):
    i = pred.inp
    args = (i.M, i.k, i.b, i.L, i.g, i.xdot_des, i.h_des, i.dt_stance, i.y_apex_est, i.y_ft_lo)
    return (sp.lambdify(args, pred.gamma_td_base(), "math"),
            sp.lambdify(args, pred.expand_all(pred.gamma_td_printed), "math"),
            sp.lambdify(args, pred.expand_all(pred.ratio), "math"))


def test_every_legible_appendix_b_item_matches(pred):
    checks = xmp2.appendix_b_checks(pred)
    legible = [c for c in checks if c.printed is not None]
    assert {c.item.split()[0] for c in legible} == {
        "(B.1)", "(B.2)", "(B.3)", "(B.13)", "(B.14)", "(B.15)", "(B.16)", "(B.17)",
        "(B.18)", "(B.19)", "(B.20)", "(B.21)"}
    for c in legible:
        assert c.status == MATCH, c.item
        assert sp.simplify(c.printed - c.derived) == 0, c.item
    lost = [c for c in checks if c.printed is None]
    assert all(c.status == DERIVED for c in lost)
    assert any(c.item.startswith("(B.4) B") for c in lost)
    assert any(c.item.startswith("(B.12) δ1") for c in lost)


def test_prediction_solves_34_with_35_36(pred):
    """(38) with the derived a1, a2, A, B satisfies (34) for any c1, c2; c1, c2 meet (35), (36)."""
    i = pred.inp
    t, gam = xmp2.t, xmp2.gam
    y = pred.expand_all(pred.y_general)  # c1, c2 still free
    res = (i.M * y.diff(t, 2) + i.b * y.diff(t) + i.k * y
           - (i.k * i.L * sp.cos(gam - i.xdot_des * t / i.L) - i.M * i.g))
    res = sp.expand(sp.expand_trig(res))
    assert sp.simplify(res.coeff(xmp2.c1)) == 0
    assert sp.simplify(res.coeff(xmp2.c2)) == 0
    assert sp.simplify(res.subs({xmp2.c1: 0, xmp2.c2: 0})) == 0
    y_ic = pred.y_general.xreplace({xmp2.c2: pred.c2_expr}).xreplace({xmp2.c1: pred.c1_expr})
    assert sp.simplify(y_ic.subs(t, 0) - i.L * sp.cos(gam)) == 0                    # (35)
    assert sp.simplify(y_ic.diff(t).subs(t, 0) - xmp2.ydot_td) == 0                   # (36)


def _sample(rng):
    """Realistic inputs: Table 4 robot (M' = 4 kg, L = 0.3 m)."""
    M, L = 4.0, 0.3
    v, b, T = rng.uniform(0.4, 1.2), rng.uniform(5.0, 40.0), rng.uniform(0.04, 0.09)
    k = (math.pi / T) ** 2 * M                                   # (27)
    y_apex = rng.uniform(0.32, 0.35)
    h = max(y_apex + rng.uniform(-0.02, 0.02), 0.31)
    y_ft = -rng.uniform(0.0, 0.005)
    return dict(M=M, k=k, b=b, L=L, g=G, v=v, h=h, T=T, ya=y_apex, yft=y_ft)


def _ydot_T_affine(p):
    """ẏ(T) = α_c cos γ + α_s sin γ + α_v ẏ(0) + α_0 of (34) with y(0) = L cos γ, by solve_ivp."""
    M, k, b, L, g, w, T = p["M"], p["k"], p["b"], p["L"], p["g"], p["v"] / p["L"], p["T"]

    def run(y0, yd0, fc, fs, grav):
        def rhs(t, s):
            force = k * L * (fc * math.cos(w * t) + fs * math.sin(w * t)) - grav * M * g
            return [s[1], (force - b * s[1] - k * s[0]) / M]
        sol = solve_ivp(rhs, (0.0, T), [y0, yd0], rtol=1e-11, atol=1e-13, method="DOP853")
        return sol.y[1, -1]
    # cos(γ − ωt) = cos γ cos ωt + sin γ sin ωt
    return run(L, 0, 1, 0, 0), run(0, 0, 0, 1, 0), run(0, 1, 0, 0, 0), run(0, 0, 0, 0, 1)


def _call(f, p):
    return f(p["M"], p["k"], p["b"], p["L"], p["g"], p["v"], p["h"], p["T"], p["ya"], p["yft"])


def _taylor(f0, f1, u):
    return f0 + f1 * (u - 1.0)


def _residuals_41(p):
    """(41) as a function of γ_td: exact, with (36) and (40), and with their first-order
    expansions in the cosines about 1 (the linearisation (42) solves)."""
    L, g, w, T = p["L"], p["g"], p["v"] / p["L"], p["T"]
    ac, as_, av, a0 = _ydot_T_affine(p)
    c_td, c_lo = 2 * g * (p["ya"] - L), 2 * g * (p["h"] - p["yft"] - L)

    def td(gm):
        return -math.sqrt(2 * g * (p["ya"] - L * math.cos(gm)))

    def lo(gm):
        return math.sqrt(2 * g * (p["h"] - p["yft"] - L * math.cos(gm - w * T)))

    def td_lin(gm):
        return _taylor(-math.sqrt(c_td), g * L / math.sqrt(c_td), math.cos(gm))

    def lo_lin(gm):
        return _taylor(math.sqrt(c_lo), -g * L / math.sqrt(c_lo), math.cos(gm - w * T))

    def y_T(gm, yd0):
        return ac * math.cos(gm) + as_ * math.sin(gm) + av * yd0 + a0

    return (lambda gm: y_T(gm, td(gm)) - lo(gm)), (lambda gm: y_T(gm, td_lin(gm)) - lo_lin(gm))


def test_closed_form_vs_numerical_root_of_41(closed_form):
    """(42) is the exact root of the Taylor-linearised (41), and differs from the root of the
    unlinearised (41) by no more than the Taylor remainder allows (mean-value bound)."""
    gamma_cf_f, gamma_printed_f, ratio_f = closed_form
    rng = np.random.default_rng(7)
    worst, worst_small = 0.0, 0.0
    for _ in range(30):
        p = _sample(rng)
        L, g, w, T = p["L"], p["g"], p["v"] / p["L"], p["T"]
        av = _ydot_T_affine(p)[2]
        c_td, c_lo = 2 * g * (p["ya"] - L), 2 * g * (p["h"] - p["yft"] - L)
        F, F_lin = _residuals_41(p)

        gc = _call(gamma_cf_f, p)
        assert abs(_call(ratio_f, p)) <= 1.0
        assert abs(F_lin(gc)) < 1e-7, p        # the algebra: root of the linearised (41)

        # Lagrange remainders of the two square roots (second derivative largest at cos = 1)
        rem_td = 0.5 * (g * L) ** 2 * c_td ** -1.5 * (1 - math.cos(gc)) ** 2
        rem_lo = 0.5 * (g * L) ** 2 * c_lo ** -1.5 * (1 - math.cos(gc - w * T)) ** 2
        bound_F = abs(av) * rem_td + rem_lo
        assert abs(F(gc)) <= bound_F * (1 + 1e-6) + 1e-9

        grid = np.linspace(gc - 0.5, gc + 0.5, 201)
        vals = np.array([F(x) for x in grid])
        idx = [j for j in range(200) if vals[j] * vals[j + 1] < 0]
        j = min(idx, key=lambda j: abs(grid[j] - gc))
        root = brentq(F, grid[j], grid[j + 1], xtol=1e-14)
        # mean-value theorem: |γ_cf − γ*| = |F(γ_cf)| / |F'(ξ)|, ξ between them
        xs = np.linspace(min(gc, root), max(gc, root), 21)
        h = 1e-6
        slope = min(abs(F(x + h) - F(x - h)) / (2 * h) for x in xs)
        err = abs(gc - root)
        assert err <= bound_F / slope * 1.01 + 1e-9, (p, err, bound_F / slope)
        worst = max(worst, math.degrees(err))
        if abs(root) < math.radians(15):
            worst_small = max(worst_small, math.degrees(err))
        # the printed '+' root is far from the physical one
        assert abs(_call(gamma_printed_f, p) - root) > math.radians(30)
    print(f"\n(42) vs root of unlinearised (41): worst {worst:.3f}°, "
          f"roots within ±15°: {worst_small:.3f}°")


def test_clipped_when_linearised_41_has_no_root(closed_form):
    """Far outside realistic targets |r/R| > 1: γ_td stays finite (clipped), the flag shows it."""
    gamma_cf_f, _, ratio_f = closed_form
    p = dict(M=4.0, k=12000.0, b=60.0, L=0.3, g=G, v=0.8, h=0.8, T=0.05, ya=0.5, yft=0.0)
    assert abs(_call(ratio_f, p)) > 1.0
    assert math.isfinite(_call(gamma_cf_f, p))


def test_equivalent_params_recover_k_and_b():
    spec, _ = xmp2.equivalent_params()
    args = [s for _, s in spec.inputs]
    k_f, b_f = (sp.lambdify(args, e, "math") for _, e in spec.outputs)
    M, T, dl, E = 4.0, 0.062, 0.018, 0.9
    k_eq, b_eq = k_f(M, T, dl, E), b_f(M, T, dl, E)
    assert math.pi * math.sqrt(M / k_eq) == pytest.approx(T, rel=1e-12)      # (27)
    w = math.pi / T
    work = quad(lambda t: b_eq * (dl * w * math.cos(w * t)) ** 2, 0.0, T)[0]  # (30), (31)
    assert work == pytest.approx(E, rel=1e-10)


def test_stance_torque_energy_balance():
    spec, _ = xmp2.stance_torque()
    f = sp.lambdify([s for _, s in spec.inputs], spec.outputs[0][1], "math")
    names = [n for n, _ in spec.inputs]
    x = dict(M=4.0, I_l=0.00325, k=12000.0, L=0.3, g=G, xdot_des=0.8, h_des=0.33,
             xdot_lo=0.75, ydot_lo=0.7, y_lo=0.29, gammadot_lo=-1.0, l_lo=0.299,
             gamma_lo=-0.1, gamma_td_prev=0.12, E_gdis=0.4, E_damp=0.2, E_mf=0.05)
    E_des = 0.5 * 4.0 * 0.8**2 + 4.0 * G * 0.33                                   # (45)
    E_lo = 2.0 * (0.75**2 + 0.7**2) + 0.5 * 0.00325 + 4.0 * G * 0.29 + 6000.0 * 0.001**2  # (46)
    E_ms = E_des - E_lo + 0.4 + 0.2 - 0.05                                        # (47)
    tau = f(*[x[n] for n in names])
    assert tau == pytest.approx(E_ms / (-0.22), rel=1e-12)                        # (50)
    assert tau * (x["gamma_lo"] - x["gamma_td_prev"]) == pytest.approx(E_ms, rel=1e-12)
    # a lossless gait that already has the desired energy needs no torque
    x.update(E_gdis=0.0, E_damp=0.0, E_mf=0.0, xdot_lo=0.8, gammadot_lo=0.0, l_lo=0.3,
             ydot_lo=math.sqrt(2 * G * 0.04), y_lo=0.29)
    assert abs(f(*[x[n] for n in names])) < 1e-12


def test_full_stance_torque_counts_the_leg_as_the_dm_energy_does():
    """xmp2_stance_torque_full: E_lo (44) is the DM's energy at the liftoff state and E_des
    (43) its energy in the desired apex state, both against the independently derived
    generated dm_energy (derive/detailed_model.py); τ_s closes (47), (50) with them."""
    dm_energy = functions.load("dm_energy")
    spec, _ = xmp2.stance_torque_full()
    f = {name: sp.lambdify([s for _, s in spec.inputs], e, "math") for name, e in spec.outputs}
    names = [n for n, _ in spec.inputs]
    params = TABLE4_ROBOT.vector()  # M, m_l, I_l, L, k, b_l, b_h, g
    x = dict(M=4.0, m_l=0.5, I_l=0.00325, k=12000.0, L=0.3, g=G, xdot_des=0.8, h_des=0.33,
             gamma_td=0.12, l_lo=0.297, gamma_lo=-0.1, y_ft_lo=-0.0004, ldot_lo=0.4,
             gammadot_lo=-2.5, xdot_ft_lo=0.01, ydot_ft_lo=0.02, gamma_td_prev=0.11,
             E_gdis=0.1, E_damp=0.3, E_mf=0.12)
    args = [x[n] for n in names]
    q_lo = [x["l_lo"], x["gamma_lo"], 1.7, x["y_ft_lo"]]
    qdot_lo = [x["ldot_lo"], x["gammadot_lo"], x["xdot_ft_lo"], x["ydot_ft_lo"]]
    E_lo = sum(float(v) for v in dm_energy(q_lo, qdot_lo, params))
    assert f["E_lo"](*args) == pytest.approx(E_lo, rel=1e-12)
    q_apex = [0.3, x["gamma_td"], 0.0, x["h_des"] - 0.3 * math.cos(x["gamma_td"])]
    E_des = sum(float(v) for v in dm_energy(q_apex, [0.0, 0.0, x["xdot_des"], 0.0], params))
    assert f["E_des"](*args) == pytest.approx(E_des, rel=1e-12)
    E_ms = E_des - E_lo + 0.1 + 0.3 - 0.12                                       # (47)
    assert f["tau_s"](*args) == pytest.approx(E_ms / (-0.1 - 0.11), rel=1e-12)   # (50)
    # a massless leg: the full forms reduce to the approximate (45), (46)
    approx, _ = xmp2.stance_torque()
    fa = sp.lambdify([s for _, s in approx.inputs], approx.outputs[0][1], "math")
    body_v = [x["xdot_ft_lo"] - x["ldot_lo"] * math.sin(-0.1) - 0.297 * math.cos(-0.1) * -2.5,
              x["ydot_ft_lo"] + x["ldot_lo"] * math.cos(-0.1) - 0.297 * math.sin(-0.1) * -2.5]
    xa = dict(M=4.0, I_l=0.00325, k=12000.0, L=0.3, g=G, xdot_des=0.8, h_des=0.33,
              xdot_lo=body_v[0], ydot_lo=body_v[1], y_lo=-0.0004 + 0.297 * math.cos(-0.1),
              gammadot_lo=-2.5, l_lo=0.297, gamma_lo=-0.1, gamma_td_prev=0.11, E_gdis=0.1,
              E_damp=0.3, E_mf=0.12)
    x0 = dict(x, m_l=0.0)
    assert f["tau_s"](*[x0[n] for n in names]) == pytest.approx(
        fa(*[xa[n] for n, _ in approx.inputs]), rel=1e-12)


@pytest.mark.parametrize("loader", ["load", "load_serialized"])
def test_generated_functions_match_sympy(loader, xmp2_section):
    """generated/ (compiled C and .casadi) against the SymPy expressions at seeded points."""
    sec = xmp2_section
    rng = np.random.default_rng(11)
    points = {"xmp2_touchdown_angle": lambda p: dict(
                  M_eq=p["M"], k_eq=p["k"], b_eq=p["b"], L=p["L"], g=p["g"], xdot_des=p["v"],
                  h_des=p["h"], dt_stance=p["T"], y_apex_est=p["ya"], y_ft_lo=p["yft"]),
              "xmp2_equivalent_params": lambda p: dict(
                  M_eq=p["M"], dt_stance=p["T"], dl_max=0.01 + 0.02 * rng.random(),
                  E_loss=2.0 * rng.random()),
              "xmp2_stance_prediction": lambda p: dict(
                  M_eq=p["M"], k_eq=p["k"], b_eq=p["b"], L=p["L"], g=p["g"], xdot_des=p["v"],
                  y_apex_est=p["ya"], gamma_td=0.2 * rng.random(),
                  t=p["T"] * rng.random()),
              "xmp2_touchdown_residual": lambda p: dict(
                  gamma_td=0.2 * rng.random(), M_eq=p["M"], k_eq=p["k"], b_eq=p["b"], L=p["L"],
                  g=p["g"], xdot_des=p["v"], h_des=p["h"], dt_stance=p["T"],
                  y_apex_est=p["ya"], y_ft_lo=p["yft"], tau_s=rng.uniform(-4.0, 4.0),
                  slip_torque=-4.0, slip_duration=0.02 * rng.random()),
              "xmp2_stance_torque": lambda p: dict(
                  M=p["M"], I_l=0.00325, k=12000.0, L=p["L"], g=p["g"], xdot_des=p["v"],
                  h_des=p["h"], xdot_lo=rng.uniform(0.3, 1.3), ydot_lo=rng.uniform(0.3, 1.0),
                  y_lo=rng.uniform(0.28, 0.3), gammadot_lo=rng.uniform(-3, 3),
                  l_lo=rng.uniform(0.29, 0.3), gamma_lo=-0.1, gamma_td_prev=0.1,
                  E_gdis=rng.random(), E_damp=rng.random(), E_mf=rng.random()),
              "xmp2_stance_torque_full": lambda p: dict(
                  M=p["M"], m_l=0.5, I_l=0.00325, k=12000.0, L=p["L"], g=p["g"],
                  xdot_des=p["v"], h_des=p["h"], gamma_td=rng.uniform(0.05, 0.2),
                  l_lo=rng.uniform(0.29, 0.3), gamma_lo=rng.uniform(-0.15, -0.05),
                  y_ft_lo=p["yft"], ldot_lo=rng.uniform(0.0, 0.5),
                  gammadot_lo=rng.uniform(-3, 3), xdot_ft_lo=rng.uniform(-0.1, 0.1),
                  ydot_ft_lo=rng.uniform(0.0, 0.1), gamma_td_prev=0.1, E_gdis=rng.random(),
                  E_damp=rng.random(), E_mf=rng.random())}
    for spec in sec.functions:
        f = getattr(functions, loader)(spec.name)
        assert [f.name_in(i) for i in range(f.n_in())] == [n for n, _ in spec.inputs]
        assert [f.name_out(i) for i in range(f.n_out())] == [n for n, _ in spec.outputs]
        ref = [sp.lambdify([s for _, s in spec.inputs], e, "math") for _, e in spec.outputs]
        for _ in range(5):
            x = points[spec.name](_sample(rng))
            out = f.call({n: x[n] for n, _ in spec.inputs})
            for (name, _), r in zip(spec.outputs, ref, strict=True):
                expected = r(*[x[n] for n, _ in spec.inputs])
                assert float(out[name]) == pytest.approx(expected, rel=1e-10, abs=1e-12), spec.name
