"""MP closed forms (derive/mp.py) against numerical integrations of (11) and of (1).

Fig. 2 Simple Model: m_b = 4 kg, L = 0.3 m, k = 12,000 N/m, b = 3 Ns/m (stiff ground).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from derive import mp, xmp2
from derive.section import DERIVED
from monopod import functions as gen

G = 9.81
SM = dict(m_b=4.0, L=0.3, k=12000.0, b=3.0, g=G)


@pytest.fixture(scope="module")
def functions(mp_section):
    out = {}
    for spec in mp_section.functions:
        args = [s for _, s in spec.inputs]
        out[spec.name] = ([n for n, _ in spec.inputs],
                          [sp.lambdify(args, e, "math") for _, e in spec.outputs])
    return out


def _call(functions, name, **x):
    names, fs = functions[name]
    return [f(*[x[n] for n in names]) for f in fs]


def _liftoff_states(rng, n):
    for _ in range(n):
        yield dict(xdot_des=rng.uniform(0.4, 1.2), h_des=rng.uniform(0.31, 0.35),
                   y_lo=rng.uniform(0.28, 0.30), ydot_lo=rng.uniform(0.5, 1.0),
                   xdot_lo=rng.uniform(0.3, 1.3),
                   dt_stance=math.pi * math.sqrt(SM["m_b"] / SM["k"]) * rng.uniform(0.9, 1.1))


def _integrate_stance(x, gamma_td, tau, linearised_1=True, sm=SM):
    """(11) for y with γ = γ_td − ẋ_des t / L (10), and (1) for ẋ: linearised, or exact with
    l = y / cos γ (12), l̇ = ẏ / cos γ (13)."""
    m, L, k, b, g = sm["m_b"], sm["L"], sm["k"], sm["b"], sm["g"]
    w = x["xdot_des"] / L
    y_apex = x["y_lo"] + x["ydot_lo"] ** 2 / (2 * g)                          # (37)
    y0 = L * math.cos(gamma_td)                                               # (35)
    yd0 = -math.sqrt(2 * g * (y_apex - y0))                                   # (36)

    def rhs(t, s):
        y, yd, _ = s
        gam = gamma_td - w * t                                                # (10)
        ydd = (k * L * math.cos(gam) - m * g - b * yd - k * y) / m            # (11)
        if linearised_1:
            xdd = -(ydd + g) * gam - tau / (m * L)
        else:
            l, ld = y / math.cos(gam), yd / math.cos(gam)
            xdd = (-(k * (L - l) - b * ld) * math.sin(gam) - tau * math.cos(gam) / l) / m  # (1)
        return [yd, ydd, xdd]
    sol = solve_ivp(rhs, (0.0, x["dt_stance"]), [y0, yd0, x["xdot_lo"]], rtol=1e-11,
                    atol=1e-13, method="DOP853", dense_output=True)
    return sol


def test_touchdown_angle_reaches_the_desired_liftoff_speed(functions):
    """(14): integrating (11) from the closed-form γ_td gives ẏ(T) = ẏ_lo,des of (40) up to the
    Taylor remainders of the two square roots (bounded a priori)."""
    rng = np.random.default_rng(3)
    m, L, k, b, g = SM["m_b"], SM["L"], SM["k"], SM["b"], SM["g"]
    for x in _liftoff_states(rng, 20):
        gamma_td, ratio = _call(functions, "mp_touchdown_angle", **SM, **x)
        assert abs(ratio) <= 1.0
        assert -0.2 < gamma_td < 0.6
        sol = _integrate_stance(x, gamma_td, 0.0)
        w, T = x["xdot_des"] / L, x["dt_stance"]
        ydot_lo_des = math.sqrt(2 * g * (x["h_des"] - L * math.cos(gamma_td - w * T)))  # (39)-(40)
        y_apex = x["y_lo"] + x["ydot_lo"] ** 2 / (2 * g)
        c_td, c_lo = 2 * g * (y_apex - L), 2 * g * (x["h_des"] - L)
        rem_td = 0.5 * (g * L) ** 2 * c_td ** -1.5 * (1 - math.cos(gamma_td)) ** 2
        rem_lo = 0.5 * (g * L) ** 2 * c_lo ** -1.5 * (1 - math.cos(gamma_td - w * T)) ** 2
        # ∂ẏ(T)/∂ẏ(0) of (11): the free response's velocity, e^{a1 T}(cos a2T + a1/a2 sin a2T)
        a1, a2 = -b / (2 * m), math.sqrt(4 * m * k - b * b) / (2 * m)
        gain = abs(math.exp(a1 * T) * (math.cos(a2 * T) + a1 / a2 * math.sin(a2 * T)))
        assert abs(sol.y[1, -1] - ydot_lo_des) <= gain * rem_td + rem_lo + 1e-8


def test_stance_torque_gives_the_desired_speed(functions):
    """(15): with τ_s from the closed form, the linearised (1) along (11) ends at ẋ_des; the
    unlinearised (1) differs by no more than the linearisation's triangle-inequality bound."""
    rng = np.random.default_rng(4)
    L, g = SM["L"], SM["g"]
    worst = 0.0
    for x in _liftoff_states(rng, 20):
        gamma_td, _ = _call(functions, "mp_touchdown_angle", **SM, **x)
        (tau,) = _call(functions, "mp_stance_torque", **SM, gamma_td=gamma_td,
                       **{n: x[n] for n in ("xdot_des", "dt_stance", "xdot_lo", "y_lo", "ydot_lo")})
        lin = _integrate_stance(x, gamma_td, tau, linearised_1=True)
        assert lin.y[2, -1] == pytest.approx(x["xdot_des"], abs=1e-8)
        full = _integrate_stance(x, gamma_td, tau, linearised_1=False)
        # bound: (1/m)∫ m|ÿ+g||tan γ − γ| + |τ| |cos γ / l − 1/L| dt along the same y(t)
        ts = np.linspace(0.0, x["dt_stance"], 2001)
        y, yd, _ = lin.sol(ts)
        gam = gamma_td - x["xdot_des"] / L * ts
        ydd = np.gradient(yd, ts)
        l = y / np.cos(gam)
        integrand = (np.abs(ydd + g) * np.abs(np.tan(gam) - gam)
                     + abs(tau) / SM["m_b"] * np.abs(np.cos(gam) / l - 1 / L))
        bound = np.trapezoid(integrand, ts)
        diff = abs(full.y[2, -1] - x["xdot_des"])
        assert diff <= 1.05 * bound + 1e-8
        worst = max(worst, diff)
    print(f"\nMP (15): worst |ẋ(T) − ẋ_des| with the unlinearised (1): {worst:.2e} m/s")


def test_symmetric_passive_stance_needs_no_torque(functions):
    """At the neutral angle γ_td = ω T / 2 with b = 0 and ẋ_lo = ẋ_des, a stance whose
    vertical motion of (11) is mirror-symmetric about T/2 (ẏ(T/2) = 0) needs τ_s = 0."""
    sm = dict(SM, b=0.0)
    x = dict(xdot_des=0.8, xdot_lo=0.8, y_lo=0.29, ydot_lo=0.8, h_des=0.33)

    def stance(T):
        gamma_td = x["xdot_des"] * T / (2 * sm["L"])
        return gamma_td, _integrate_stance(dict(x, dt_stance=T), gamma_td, 0.0, sm=sm)
    T = brentq(lambda T: stance(T)[1].sol(T / 2)[1], 0.04, 0.09, xtol=1e-14)
    gamma_td, sol = stance(T)
    assert sol.y[1, -1] == pytest.approx(-sol.y[1, 0], abs=1e-7)   # the stance is symmetric
    (tau,) = _call(functions, "mp_stance_torque", **sm, gamma_td=gamma_td, dt_stance=T,
                   **{n: x[n] for n in ("xdot_des", "xdot_lo", "y_lo", "ydot_lo")})
    assert abs(tau) < 1e-6


@pytest.mark.parametrize("loader", ["load", "load_serialized"])
def test_generated_functions_match_sympy(loader, functions):
    """generated/ (compiled C and .casadi) against the SymPy expressions at seeded points."""
    rng = np.random.default_rng(12)
    for name in ("mp_touchdown_angle", "mp_stance_torque"):
        f = getattr(gen, loader)(name)
        names, refs = functions[name]
        assert [f.name_in(i) for i in range(f.n_in())] == names
        for x in _liftoff_states(rng, 5):
            x = dict(SM, gamma_td=rng.uniform(0.0, 0.2), **x)
            out = f.call({n: x[n] for n in names})
            for i, r in enumerate(refs):
                expected = r(*[x[n] for n in names])
                assert float(out[f.name_out(i)]) == pytest.approx(expected, rel=1e-10, abs=1e-12)


def test_14_as_stated_in_derivation_md_is_the_generated_mp_touchdown_angle(mp_section):
    """The verification row (14) shows θ_MP − acos(r_MP/R_MP) with P_MP, Q_MP, r_MP the x-MP-II
    P, Q, r under the stated substitution (M' → m_b, k' → k, b' → b, y_ft,lo → 0, (37)):
    evaluated that way at seeded points it equals the generated mp_touchdown_angle."""
    s = mp.symbols()
    x_pred = xmp2.Prediction(xmp2.Inputs.xmp2())
    formulas = dict(mp.touchdown_formulas(s))
    # Each Subs acts on P, Q or r of the x-MP-II section, expanded into its base symbols.
    expanded = {eq.lhs: x_pred.expand_all(eq.rhs.expr).xreplace(
                    dict(zip(eq.rhs.variables, eq.rhs.point, strict=True)))
                for key, eq in formulas.items() if key in ("P_MP", "Q_MP", "r_MP")}
    assert set(expanded) == {mp.P_MP, mp.Q_MP, mp.r_MP}
    check = next(c for c in mp_section.checks if c.item.startswith("(14)"))
    gamma = check.derived.xreplace({mp.R_MP: sp.sqrt(mp.P_MP**2 + mp.Q_MP**2),
                                    mp.theta_MP: sp.atan2(mp.Q_MP, mp.P_MP)}).xreplace(expanded)
    names = ("m_b", "k", "b", "L", "g", "xdot_des", "h_des", "dt_stance", "y_lo", "ydot_lo")
    f = sp.lambdify([s[n] for n in names], gamma, "math")
    spec = next(sp_ for sp_ in mp_section.functions if sp_.name == "mp_touchdown_angle")
    out = dict(spec.outputs)["gamma_td"]
    g = sp.lambdify([sym for _, sym in spec.inputs], out, "math")
    rng = np.random.default_rng(14)
    for x in _liftoff_states(rng, 20):
        args = dict(SM, **x)
        assert f(*[args[n] for n in names]) == pytest.approx(g(*[args[n] for n, _ in spec.inputs]),
                                                              abs=1e-12)


def test_every_derived_verification_row_shows_a_formula(all_sections):
    """A 'derived' row must show an expression, not a bare symbol."""
    rows = [c for s in all_sections for c in s.checks if c.status == DERIVED]
    assert rows
    for c in rows:
        assert not c.derived.is_Atom and c.derived.free_symbols, c.item
