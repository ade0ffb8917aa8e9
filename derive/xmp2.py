"""x-MP-II (Section 4): stance prediction (34)–(38), touchdown angle (39)–(42), Appendix B,
equivalent parameters (27), (30), (31) and the constant stance torque (45)–(50), plus its
full-energy variant (43), (44) that counts the leg mass (xmp2_stance_torque_full).

Notation (SI units): M, k, b = the equivalent M', k', b' of the Simple Model (kg, N/m, Ns/m);
L leg free length (m); g gravity (m/s²); v = ẋ_des desired forward speed (m/s); ω = v/L the
leg sweep rate of (10) (rad/s); T = Δt_s^{j−1} the stance-time estimate (s); γ = γ_td^j the
touchdown angle (rad, from the vertical, positive with the foot ahead); t time since
touchdown (s). y is the body height (m); y_ft,lo the foot height at the previous liftoff
(m, negative = penetration); y_apex the apex estimate (37) (m); h_des the apex target (m).

The prediction (38) is solved by hand (homogeneous + particular solution) and checked by
substitution; the touchdown angle (42) is the root of the Taylor-linearised (41), written as
P cos γ + Q sin γ = r, i.e. R cos(γ − θ) = r with R = √(P² + Q²), θ = atan2(Q, P).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from derive import paper, paper_appendix_b
from derive.lagrangian import Coordinates, kinetic_energy_point
from derive.section import DERIVED, Check, FunctionSpec, Section, compare

_pos = dict(positive=True)


def symbol_table(names: tuple[str, ...], real: set[str]) -> dict[str, sp.Symbol]:
    """Symbols by name, in order: real for the names in `real`, positive for the others."""
    return {n: sp.Symbol(n, real=True) if n in real else sp.Symbol(n, **_pos) for n in names}


def _energy_balance_torque(E_des: sp.Expr, E_lo: sp.Expr,
                           s: dict[str, sp.Symbol]) -> tuple[sp.Expr, sp.Expr]:
    """E_m,s^j of (47) and τ_s^j = E_m,s / (γ_lo^{j−1} − γ_td^{j−1}) of (50)."""
    E_ms = (E_des - E_lo) + s["E_gdis"] + s["E_damp"] - s["E_mf"]                        # (47)
    return E_ms, E_ms / (s["gamma_lo"] - s["gamma_td_prev"])                             # (50)


@dataclass(frozen=True)
class Inputs:
    """The base symbols of the prediction (M, k, b are the equivalent or nominal parameters)."""

    M: sp.Symbol
    k: sp.Symbol
    b: sp.Symbol
    L: sp.Symbol
    g: sp.Symbol
    xdot_des: sp.Symbol
    h_des: sp.Symbol
    dt_stance: sp.Symbol
    y_apex_est: sp.Symbol
    y_ft_lo: sp.Symbol | sp.Expr

    @classmethod
    def xmp2(cls) -> Inputs:
        s = symbol_table(("M_eq", "k_eq", "b_eq", "L", "g", "xdot_des", "h_des", "dt_stance",
                          "y_apex_est", "y_ft_lo"), {"xdot_des", "y_ft_lo"})
        return cls(M=s["M_eq"], k=s["k_eq"], b=s["b_eq"], L=s["L"], g=s["g"],
                   xdot_des=s["xdot_des"], h_des=s["h_des"], dt_stance=s["dt_stance"],
                   y_apex_est=s["y_apex_est"], y_ft_lo=s["y_ft_lo"])


# Named intermediate quantities (symbols); their definitions are kept in Prediction.defs.
a1, a2, A, B, w = sp.symbols("a_1 a_2 A B omega", real=True)
c1, c2 = sp.symbols("c_1 c_2", real=True)
d1, d2, d3, d4 = sp.symbols("delta_1:5", real=True)
e1, e2, e3, e4, e5, e6 = sp.symbols("epsilon_1:7", real=True)
P_, Q_, r_ = sp.symbols("P Q r", real=True)
gam = sp.Symbol("gamma_td", real=True)
t = sp.Symbol("t", nonnegative=True)
ydot_td = sp.Symbol("ydot_td", real=True)
_Cs, _Sn = sp.symbols("C_gamma S_gamma", real=True)  # stand-ins for cos γ, sin γ


class Prediction:
    """The derivation of (34)–(42) and Appendix B for one set of base symbols."""

    def __init__(self, inp: Inputs):
        self.inp = inp
        M, k, b, L, g = inp.M, inp.k, inp.b, inp.L, inp.g
        T = inp.dt_stance
        self.defs: dict[sp.Symbol, sp.Expr] = {}  # intermediate symbol -> definition

        # Homogeneous part of (34): M s² + b s + k = 0, roots s = a1 ± i a2 (underdamped,
        # 4 M k > b²). Vieta: s1 + s2 = 2 a1 = −b/M, s1 s2 = a1² + a2² = k/M.
        self.defs[a1] = -b / (2 * M)                                      # (B.1)
        self.defs[a2] = sp.sqrt(sp.factor(k / M - self.defs[a1] ** 2))    # (B.2)
        self.defs[w] = inp.xdot_des / L                                   # (10): γ = γ_td − ω t

        # Particular part: ansatz A cos φ + B sin φ − M g / k with φ = γ − ω t.
        phi = gam - w * t
        Ap, Bp = sp.symbols("A_p B_p")
        y_p = Ap * sp.cos(phi) + Bp * sp.sin(phi) - M * g / k
        lhs = M * y_p.diff(t, 2) + b * y_p.diff(t) + k * y_p - (k * L * sp.cos(phi) - M * g)
        lhs = sp.expand(lhs).subs({sp.cos(phi): _Cs, sp.sin(phi): _Sn})
        sol = sp.solve([lhs.coeff(_Cs), lhs.coeff(_Sn)], [Ap, Bp], dict=True)[0]
        den = (k - M * w**2) ** 2 + (b * w) ** 2                           # written as in (B.3)
        self.defs[A] = k * L * (k - M * w**2) / den                        # (B.3)
        self.defs[B] = -k * L * b * w / den                                # (B.4)
        assert sp.simplify(sol[Ap] - self.defs[A]) == 0 and sp.simplify(sol[Bp] - self.defs[B]) == 0

        # General solution (38) with symbolic c1, c2, then the touchdown conditions (35), (36).
        self.y_general = (c1 * sp.exp(a1 * t) * sp.cos(a2 * t)
                          + c2 * sp.exp(a1 * t) * sp.sin(a2 * t)
                          + A * sp.cos(phi) + B * sp.sin(phi) - M * g / k)   # (38)
        yd_general = self.y_general.diff(t)
        y_td = L * sp.cos(gam)                                           # (35)
        ics = sp.solve([self.y_general.subs(t, 0) - y_td, yd_general.subs(t, 0) - ydot_td],
                       [c1, c2], dict=True)[0]
        self.c1_expr = sp.collect(sp.expand(ics[c1]), [sp.cos(gam), sp.sin(gam)])   # (B.5)
        self.c2_expr = sp.collect(sp.expand(ics[c2].subs(c1, ics[c1])),
                                  [ydot_td, sp.cos(gam), sp.sin(gam)])              # (B.6)

        # Exact touchdown and desired liftoff speeds, (36), (37), (39), (40).
        self.ydot_td_exact = -sp.sqrt(2 * g * (inp.y_apex_est - y_td))            # (36)
        y_lo_est = inp.y_ft_lo + L * sp.cos(gam - w * T)                          # (39)
        self.ydot_lo_des_exact = sp.sqrt(2 * g * (inp.h_des - y_lo_est))          # (40)

        # ẏ(T) = δ1 c1 + δ2 c2 + δ3 cos γ + δ4 sin γ.
        yd_T = sp.expand(sp.expand_trig(yd_general.subs(t, T)))
        yd_T = yd_T.subs({sp.cos(gam): _Cs, sp.sin(gam): _Sn})
        self.defs[d1] = sp.factor(yd_T.coeff(c1))                               # (B.12)
        self.defs[d2] = sp.factor(yd_T.coeff(c2))                               # (B.13)
        self.defs[d3] = sp.collect(yd_T.coeff(_Cs), [A, B]).subs(w, self.defs[w])  # (B.14)
        self.defs[d4] = sp.collect(yd_T.coeff(_Sn), [A, B]).subs(w, self.defs[w])  # (B.15)
        rest = yd_T - sum(yd_T.coeff(s) * s for s in (c1, c2, _Cs, _Sn))
        assert sp.expand(rest) == 0, "ẏ(T) is not linear in c1, c2, cos γ, sin γ"

        # First-order Taylor expansions in the cosines about cosine = 1 (the ε of App. B).
        u = sp.Symbol("u", positive=True)
        f_td = -sp.sqrt(2 * g * (inp.y_apex_est - L * u))           # (36) with u = cos γ
        f_lo = sp.sqrt(2 * g * (inp.h_des - inp.y_ft_lo - L * u))  # (40) with u = cos(γ − ωT)
        lin_td = sp.expand(f_td.subs(u, 1) + f_td.diff(u).subs(u, 1) * (u - 1))
        lin_lo = sp.expand(f_lo.subs(u, 1) + f_lo.diff(u).subs(u, 1) * (u - 1))
        self.defs[e1] = lin_lo.subs(u, 0)                                        # (B.16)
        self.defs[e2] = lin_lo.coeff(u)                                          # (B.17)
        self.defs[e3] = e2 * sp.cos(w * T)                                       # (B.18)
        self.defs[e4] = e2 * sp.sin(w * T)                                       # (B.19)
        self.defs[e5] = lin_td.subs(u, 0)                                        # (B.20)
        self.defs[e6] = lin_td.coeff(u)                                          # (B.21)
        # ε3, ε4 come from cos(γ − ωT) = cos γ cos ωT + sin γ sin ωT:
        lo_lin_gamma = sp.expand(sp.expand_trig(e1 + e2 * sp.cos(gam - w * T)))
        assert sp.expand(lo_lin_gamma - (e1 + e3 * sp.cos(gam) + e4 * sp.sin(gam))
                         .subs({e3: e2 * sp.cos(w * T), e4: e2 * sp.sin(w * T)})) == 0
        self.ydot_td_lin = e5 + e6 * sp.cos(gam)
        self.ydot_lo_lin = e1 + e3 * sp.cos(gam) + e4 * sp.sin(gam)

        # Linearised (41): δ1 c1 + δ2 c2 + δ3 cos γ + δ4 sin γ = ε1 + ε3 cos γ + ε4 sin γ,
        # with c2 taken at the linearised touchdown speed ẏ_td ≈ ε5 + ε6 cos γ.
        c1_g = self.c1_expr
        c2_g = self.c2_expr.subs(ydot_td, self.ydot_td_lin)
        lhs41 = d1 * c1_g + d2 * c2_g + d3 * sp.cos(gam) + d4 * sp.sin(gam)
        D = sp.expand((lhs41 - self.ydot_lo_lin).subs({sp.cos(gam): _Cs, sp.sin(gam): _Sn}))
        P = sp.collect(D.coeff(_Cs), [d1, d2])
        Q = sp.collect(D.coeff(_Sn), [d1, d2])
        r = sp.collect(-D.subs({_Cs: 0, _Sn: 0}), [d1, d2])
        assert sp.expand(D - (P * _Cs + Q * _Sn - r)) == 0
        self.defs[P_], self.defs[Q_], self.defs[r_] = P, Q, r                    # (B.7)–(B.11)
        self.R = sp.sqrt(P_**2 + Q_**2)
        self.theta = sp.atan2(Q_, P_)
        self.ratio = r_ / self.R
        # The physical root (small, positive for forward hopping): θ − acos(r/R). |r/R| > 1
        # (no solution of the linearised (41)) is clipped: γ then minimises |R cos(γ−θ) − r|.
        self.gamma_td = self.touchdown_angle(self.theta, self.ratio)
        self.gamma_td_printed = paper_appendix_b.touchdown_angle_printed(self.theta, r_, self.R)

    @staticmethod
    def touchdown_angle(theta: sp.Expr, ratio: sp.Expr) -> sp.Expr:
        """θ − acos(clip(r/R, −1, 1)), built unevaluated (Max/Min of big arguments is slow)."""
        clipped = sp.Max(-1, sp.Min(1, ratio, evaluate=False), evaluate=False)
        return theta - sp.acos(clipped)

    def gamma_td_base(self) -> sp.Expr:
        """The closed form (42) (physical root) in base symbols."""
        return self.touchdown_angle(self.expand_all(self.theta), self.expand_all(self.ratio))

    # --- substitution of the intermediate quantities ---------------------------------------
    _order = (w, a1, a2, A, B, d1, d2, d3, d4, e1, e2, e3, e4, e5, e6, P_, Q_, r_)

    def expand_all(self, expr: sp.Expr) -> sp.Expr:
        """expr with every intermediate symbol replaced by its definition (in base symbols)."""
        for s in reversed(self._order):
            expr = expr.xreplace({s: self.defs[s]})
        return expr

    def base(self, s: sp.Symbol) -> sp.Expr:
        return self.expand_all(self.defs[s])

    def y(self, exact_td: bool = True) -> sp.Expr:
        """(38) with c1, c2 from (35), (36) (exact or linearised ẏ_td), in base symbols."""
        ytd = self.ydot_td_exact if exact_td else self.ydot_td_lin
        expr = self.y_general.xreplace({c2: self.c2_expr.xreplace({ydot_td: ytd}),
                                        c1: self.c1_expr})
        return self.expand_all(expr)


def underdamped_only(expr: sp.Expr, inp: Inputs) -> sp.Expr:
    """expr where 4 M k > b² (the regime of (B.2)), NaN elsewhere — explicitly, because SymPy
    would otherwise continue (38) analytically (sin(a2 t)/a2 → sinh) where CasADi gives NaN."""
    return sp.Piecewise((expr, 4 * inp.M * inp.k - inp.b**2 > 0), (sp.nan, True))


def _printed_items(pred: Prediction) -> dict[str, sp.Expr]:
    i = pred.inp
    return paper_appendix_b.appendix_b(
        M=i.M, k=i.k, b=i.b, L=i.L, g=i.g, xdot_des=i.xdot_des, dt_s=i.dt_stance,
        h_des=i.h_des, y_ft_lo=i.y_ft_lo, y_apex=i.y_apex_est, a1=a1, a2=a2, A=A, B=B)


def appendix_b_checks(pred: Prediction) -> list[Check]:
    """Every legible Appendix B item against the derivation; the lost ones as derived."""
    printed = _printed_items(pred)
    D = pred.defs
    # (B.13)–(B.15) are printed in terms of a1, a2, A, B (and the speed ω = v/L): compare as such.
    legible = {
        "(B.1) a1": pred.base(a1), "(B.2) a2": pred.base(a2), "(B.3) A": pred.base(A),
        "(B.13) δ2": D[d2], "(B.14) δ3": D[d3], "(B.15) δ4": D[d4],
        "(B.16) ε1": pred.base(e1), "(B.17) ε2": pred.base(e2), "(B.18) ε3": pred.base(e3),
        "(B.19) ε4": pred.base(e4), "(B.20) ε5": pred.base(e5), "(B.21) ε6": pred.base(e6),
    }
    checks = [compare(item, printed[item], expr) for item, expr in legible.items()]
    lost_note = ("lost in the extraction; numbering inferred from the order a1, a2, A, B, c1, c2, "
                 "…, δ1, δ2")
    checks += [
        compare("(B.4) B", None, pred.base(B), lost_note),
        compare("(B.5) c1", None, pred.c1_expr, "from y(0) = L cos γ_td (35); " + lost_note),
        compare("(B.6) c2", None, pred.c2_expr, "from ẏ(0) = ẏ_td,est (36); " + lost_note),
        compare("(B.7–B.11) P (cos γ_td coefficient)", None, D[P_], lost_note),
        compare("(B.7–B.11) Q (sin γ_td coefficient)", None, D[Q_], lost_note),
        compare("(B.7–B.11) r", None, D[r_],
                "P cos γ + Q sin γ = r is (41) linearised; " + lost_note),
        compare("(B.7–B.11) R", None, pred.R, lost_note),
        compare("(B.7–B.11) θ", None, pred.theta, "quadrant-correct atan2; " + lost_note),
        compare("(B.12) δ1", None, D[d1], lost_note),
        Check("(42) γ_td", None, pred.gamma_td, DERIVED,
              "printed θ + acos(r/R) (θ, r, R lost) picks the non-physical root with "
              "θ = atan2(Q, P);"
              " the physical root is θ − acos(r/R), see notes"),
    ]
    return checks


# --- numerical sweep: closed form (42) vs the root of the unlinearised (41) ------------------

def sweep(pred: Prediction, n: int = 2000, seed: int = 20180102) -> dict[str, float]:
    """Worst |γ_closed − γ_root| (deg) over realistic inputs; the root of (41) with the square
    roots of (36) and (40) kept exact, found by a grid scan + bisection (vectorised numpy)."""
    i = pred.inp
    args = (i.M, i.k, i.b, i.L, i.g, i.xdot_des, i.h_des, i.dt_stance, i.y_apex_est, i.y_ft_lo)
    closed = sp.lambdify(args, pred.gamma_td_base(), "numpy")
    printed = sp.lambdify(args, pred.expand_all(pred.gamma_td_printed), "numpy")
    ratio = sp.lambdify(args, pred.expand_all(pred.ratio), "numpy")
    yd_T = pred.y(exact_td=True).diff(t).subs(t, i.dt_stance)
    F = sp.lambdify((*args, gam), pred.expand_all(yd_T - pred.ydot_lo_des_exact), "numpy")

    rng = np.random.default_rng(seed)
    M = np.full(n, 4.0)                               # Table 4: M' = M = 4 kg
    L, g = np.full(n, 0.3), np.full(n, 9.81)
    v = rng.uniform(0.4, 1.2, n)
    b = rng.uniform(5.0, 40.0, n)
    T = rng.uniform(0.04, 0.09, n)
    k = (np.pi / T) ** 2 * M                          # (27)
    y_apex = rng.uniform(0.32, 0.35, n)
    h = y_apex + rng.uniform(-0.02, 0.02, n)
    h = np.maximum(h, 0.31)                           # at least 1 cm of flight clearance
    y_ft = -rng.uniform(0.0, 0.005, n)                # up to 5 mm of penetration
    X = (M, k, b, L, g, v, h, T, y_apex, y_ft)
    gc = closed(*X)
    # Grid scan of the exact residual on γ ∈ [−0.5, 1.0] rad, then bisection of the sign
    # change nearest to the closed form.
    grid = np.linspace(-0.5, 1.0, 151)
    Fg = np.array([F(*X, gg) for gg in grid])       # (151, n)
    s = np.sign(Fg)
    change = (s[:-1] * s[1:] < 0) & np.isfinite(Fg[:-1]) & np.isfinite(Fg[1:])
    mid = 0.5 * (grid[:-1] + grid[1:])
    dist = np.where(change, np.abs(mid[:, None] - gc[None, :]), np.inf)
    j = np.argmin(dist, axis=0)
    found = np.isfinite(dist[j, np.arange(n)])
    lo, hi = grid[j], grid[j + 1]
    flo = F(*X, lo)
    for _ in range(50):
        m = 0.5 * (lo + hi)
        fm = F(*X, m)
        left = np.sign(fm) == np.sign(flo)
        lo, flo = np.where(left, m, lo), np.where(left, fm, flo)
        hi = np.where(left, hi, m)
    root = 0.5 * (lo + hi)
    abs_err = np.degrees(np.abs(gc - root))
    err = abs_err[found]
    bands = {lim: float(abs_err[found & (np.abs(root) <= np.radians(lim))].max())
             for lim in (10, 15, 20, 30)}
    worst = int(np.argmax(np.where(found, abs_err, -1.0)))
    printed_deg = np.degrees(printed(*X))
    return {
        "bands": bands,
        "worst_case": f"ẋ_des = {v[worst]:.2f} m/s, b' = {b[worst]:.0f} Ns/m, Δt_s = "
                      f"{T[worst]:.3f} s, y_apex,est = {y_apex[worst]:.3f} m, "
                      f"h_des = {h[worst]:.3f} m",
        "n": n, "found": int(found.sum()), "clipped": int((np.abs(ratio(*X)) > 1).sum()),
        "worst_deg": float(err.max()), "median_deg": float(np.median(err)),
        "root_min_deg": float(np.degrees(root[found]).min()),
        "root_max_deg": float(np.degrees(root[found]).max()),
        "printed_min_deg": float(printed_deg.min()),
        "printed_max_deg": float(printed_deg.max()),
    }


# --- equivalent parameters (27), (30), (31) --------------------------------------------------

def equivalent_params() -> tuple[FunctionSpec, list[tuple[str, sp.Basic]]]:
    M, T = sp.Symbol("M_eq", **_pos), sp.Symbol("dt_stance", **_pos)
    dl, E = sp.Symbol("dl_max", **_pos), sp.Symbol("E_loss", nonnegative=True)
    k_eq = sp.Symbol("k_eq", **_pos)
    b_eq, tt = sp.Symbol("b_eq", nonnegative=True), sp.Symbol("t", nonnegative=True)
    omega_s = sp.sqrt(k_eq / M)
    k_sol = sp.solve(sp.Eq(T, sp.pi / omega_s), k_eq)[0]                  # (27)
    w_s = sp.pi / T
    l_nd = sp.Symbol("L", **_pos) - dl * sp.sin(w_s * tt)                      # (30)
    work = sp.integrate(b_eq * l_nd.diff(tt) ** 2, (tt, 0, T))             # (31), left side
    b_sol = sp.solve(sp.Eq(work, E), b_eq)[0]
    spec = FunctionSpec(
        "xmp2_equivalent_params",
        inputs=[("M_eq", M), ("dt_stance", T), ("dl_max", dl), ("E_loss", E)],
        outputs=[("k_eq", k_sol), ("b_eq", b_sol)],
        doc="Eq. (27), (30), (31): equivalent SM stiffness k' (N/m) and damping b' (Ns/m) of the "
            "last stance. M_eq: equivalent mass M' = M (kg); dt_stance: last stance duration "
            "Δt_s^{j−1} (s); dl_max: maximum leg compression L − y_min (29) (m); E_loss: "
            "E_gdis + E_damp,s of (32)–(33) (J), equated to ∫ b' l̇_nd² dt over the stance.")
    formulas = [("k' \\; (27)", sp.Eq(k_eq, k_sol)), ("l_{nd}(t) \\; (30)", l_nd),
                ("b' \\; (31)", sp.Eq(b_eq, b_sol))]
    return spec, formulas


# --- constant stance torque (45)–(50) --------------------------------------------------------

def stance_torque() -> tuple[FunctionSpec, list[tuple[str, sp.Basic]]]:
    names = ("M", "I_l", "k", "L", "g", "xdot_des", "h_des", "xdot_lo", "ydot_lo", "y_lo",
             "gammadot_lo", "l_lo", "gamma_lo", "gamma_td_prev", "E_gdis", "E_damp", "E_mf")
    real = {"xdot_des", "h_des", "xdot_lo", "ydot_lo", "y_lo", "gammadot_lo", "gamma_lo",
            "gamma_td_prev", "E_mf"}
    s = symbol_table(names, real)
    E_des = s["M"] * s["xdot_des"] ** 2 / 2 + s["M"] * s["g"] * s["h_des"]             # (45)
    E_lo = (s["M"] / 2 * (s["xdot_lo"] ** 2 + s["ydot_lo"] ** 2)                        # (46)
            + s["I_l"] / 2 * s["gammadot_lo"] ** 2 + s["M"] * s["g"] * s["y_lo"]
            + s["k"] / 2 * (s["L"] - s["l_lo"]) ** 2)
    E_ms, tau_s = _energy_balance_torque(E_des, E_lo, s)                         # (47), (50)
    spec = FunctionSpec(
        "xmp2_stance_torque",
        inputs=[(n, s[n]) for n in names],
        outputs=[("tau_s", tau_s)],
        doc="Eq. (45)–(50): constant stance torque τ_s^j (Nm, unsaturated; negative = positive "
            "actuator work, γ decreases in stance) = E_m,s / (γ_lo^{j−1} − γ_td^{j−1}). "
            "Robot: M body mass (kg), I_l leg inertia (kg m²), k leg spring (N/m), L leg free "
            "length (m), g (m/s²). Targets: xdot_des (m/s), h_des (m). Liftoff state of gait "
            "j−1: xdot_lo, ydot_lo (m/s), y_lo (m) body; gammadot_lo (rad/s); l_lo (m); "
            "gamma_lo (rad) and gamma_td_prev = γ_td^{j−1} (rad). Energies of gait j−1 (J): "
            "E_gdis (32) ground dissipation in stance, E_damp (49) leg + hip damping over the "
            "whole gait, E_mf (48) the actuator work the caller integrates (the reading of "
            "(48)'s limits is the caller's choice: open point 2 of docs/OPEN_POINTS.md). "
            "Domain: gamma_lo ≠ gamma_td_prev (the caller must reject a zero sweep).")
    formulas = [("E_{des} \\; (45)", E_des), ("E_{lo} \\; (46)", E_lo),
                ("E_{m,s} \\; (47)", E_ms), ("\\tau_s \\; (50)", tau_s)]
    return spec, formulas


# --- full-energy variant of the stance torque, (43), (44), (47), (50) -------------------------

def dm_mechanical_energy(q: sp.Matrix, qdot: sp.Matrix, M, m_l, I_l, L, k, g) -> sp.Expr:
    """Kinetic + potential energy of the Detailed Model (J) at the state (q, q̇), from its
    kinematics: body (point mass M) at the hip, Eqs. (24)–(25); leg rod of mass m_l, inertia
    I_l, CoM half-way between foot and hip; leg spring k on L − l; gravity zero at y = 0 (as
    the generated dm_energy)."""
    coords = Coordinates.named(["l", "gamma", "x_ft", "y_ft"], real=True)
    l, gam_, x_ft, y_ft = coords.q
    body = sp.Matrix([x_ft - l * sp.sin(gam_), y_ft + l * sp.cos(gam_)])          # (24), (25)
    leg = sp.Matrix([x_ft - l / 2 * sp.sin(gam_), y_ft + l / 2 * sp.cos(gam_)])
    energy = (kinetic_energy_point(M, coords.velocity(body))
              + kinetic_energy_point(m_l, coords.velocity(leg)) + I_l * coords.qdot[1] ** 2 / 2
              + M * g * body[1] + m_l * g * leg[1] + k * (L - l) ** 2 / 2)
    state = dict(zip(list(coords.q) + list(coords.qdot), list(q) + list(qdot), strict=True))
    return energy.xreplace(state)


def stance_torque_full() -> tuple[FunctionSpec, list[tuple[str, sp.Basic]]]:
    """τ_s^j from (47), (50) with the full energies (43), (44) in place of (45), (46).

    E_lo^{j−1} (44) is the DM's mechanical energy at the measured liftoff state; E_des^j (43)
    is its energy in the desired apex state: body at height h_des moving at ẋ_des, leg at free
    length L held at the new touchdown angle γ_td^j, no leg rotation or extension, the foot
    moving with the body. Both count the leg (m_l), which (45), (46) drop."""
    names = ("M", "m_l", "I_l", "k", "L", "g", "xdot_des", "h_des", "gamma_td",
             "l_lo", "gamma_lo", "y_ft_lo", "ldot_lo", "gammadot_lo", "xdot_ft_lo",
             "ydot_ft_lo", "gamma_td_prev", "E_gdis", "E_damp", "E_mf")
    real = {"xdot_des", "h_des", "gamma_td", "gamma_lo", "y_ft_lo", "ldot_lo", "gammadot_lo",
            "xdot_ft_lo", "ydot_ft_lo", "gamma_td_prev", "E_mf"}
    s = symbol_table(names, real)
    robot = [s[n] for n in ("M", "m_l", "I_l", "L", "k", "g")]
    x_ft = sp.Symbol("x_ft", real=True)  # the energy does not depend on it (translation)
    E_lo = dm_mechanical_energy(                                                      # (44)
        sp.Matrix([s["l_lo"], s["gamma_lo"], x_ft, s["y_ft_lo"]]),
        sp.Matrix([s["ldot_lo"], s["gammadot_lo"], s["xdot_ft_lo"], s["ydot_ft_lo"]]), *robot)
    E_des = dm_mechanical_energy(                                                     # (43)
        sp.Matrix([s["L"], s["gamma_td"], x_ft, s["h_des"] - s["L"] * sp.cos(s["gamma_td"])]),
        sp.Matrix([0, 0, s["xdot_des"], 0]), *robot)
    E_lo, E_des = sp.simplify(sp.expand(E_lo)), sp.simplify(sp.expand(E_des))
    if E_lo.has(x_ft) or E_des.has(x_ft):
        raise ArithmeticError("x-MP-II full energy depends on the foot's x position")
    _E_ms, tau_s = _energy_balance_torque(E_des, E_lo, s)                         # (47), (50)
    spec = FunctionSpec(
        "xmp2_stance_torque_full",
        inputs=[(n, s[n]) for n in names],
        outputs=[("tau_s", tau_s), ("E_des", E_des), ("E_lo", E_lo)],
        doc="Eq. (43), (44), (47), (50): constant stance torque τ_s^j (Nm, unsaturated) with the "
            "full energies, leg mass included: E_des (43) the DM energy in the desired apex "
            "state (J), E_lo (44) the DM energy at the liftoff of gait j−1 (J), both with gravity "
            "zero at y = 0. Robot: M body mass, m_l leg mass (kg), I_l leg inertia (kg m²), k leg "
            "spring (N/m), L leg free length (m), g (m/s²). Targets: xdot_des (m/s), h_des (m), "
            "gamma_td = the new γ_td^j (rad). Liftoff state of gait j−1: l_lo (m), gamma_lo "
            "(rad), y_ft_lo (m), their rates ldot_lo (m/s), gammadot_lo (rad/s), xdot_ft_lo, "
            "ydot_ft_lo (m/s); gamma_td_prev = γ_td^{j−1} (rad). Energies of gait j−1 (J) as in "
            "xmp2_stance_torque. Domain: gamma_lo ≠ gamma_td_prev.")
    formulas = [("E_{des} \\; (43)", E_des), ("E_{lo} \\; (44)", E_lo),
                ("\\tau_s \\; (47), (50) \\text{ full}", tau_s)]
    return spec, formulas


# --- the exact (41) with the stance torque's work, for the robust controller -----------------

PREDICTION_NODES = 24
"""Midpoint-rule nodes of the stance torque's vertical work along the predicted stance."""


def torque_vertical_force() -> tuple[sp.Expr, sp.Symbol, sp.Symbol, sp.Symbol]:
    """The vertical force (N) of a hip torque τ on the body of the Simple Model in stance,
    from its generalized force: γ = atan((x_ft − x) / y) (foot pinned at (x_ft, 0), body at
    (x, y)), Q_y = τ ∂γ/∂y = −τ sin γ / l, written with l = y / cos γ (12) in the body height
    y and the leg angle φ: −τ sin φ cos φ / y. Returns (force, τ, y, φ)."""
    x, x_ft, tau_ = sp.symbols("x x_ft tau", real=True)
    y_ = sp.Symbol("y", positive=True)
    Q_y = tau_ * sp.diff(sp.atan((x_ft - x) / y_), y_)
    phi = sp.Symbol("phi", real=True)
    # on the stance, x_ft − x = y tan φ (the leg at angle φ from the vertical)
    force = sp.simplify(Q_y.subs(x_ft - x, y_ * sp.tan(phi)).subs(x_ft, x + y_ * sp.tan(phi)))
    force = sp.simplify(sp.trigsimp(force))
    expected = -tau_ * sp.sin(phi) * sp.cos(phi) / y_
    if sp.simplify(force - expected) != 0:
        raise ArithmeticError(f"torque's vertical force {force} is not −τ sin φ cos φ / y")
    return expected, tau_, y_, phi


def touchdown_residual(pred: Prediction, inputs: list[tuple[str, sp.Basic]]
                       ) -> tuple[FunctionSpec, list[Check], list[tuple[str, sp.Basic]]]:
    """(41) unlinearised, with the stance torque's work, as a residual of γ_td.

    ẏ_lo = ẏ(Δt_s) of (38) with (35), (36) exact, corrected by the vertical work of the
    stance torque along the predicted stance: W = ∫ F_τ ẏ dt with F_τ = −τ sin φ cos φ / y
    (torque_vertical_force), φ = γ_td − ω t (10), τ = slip_torque for the first
    slip_duration, then tau_s (Table 2 (c)); midpoint rule on PREDICTION_NODES nodes. Then
    ẏ_lo = sign(ẏ(Δt_s)) √(ẏ(Δt_s)² + 2 W / M'), and the residual is ẏ_lo − ẏ_lo,des of
    (40) with y_lo,est of (39). Its derivative in γ_td, which Newton's method needs, is the
    generated C's jac_xmp2_touchdown_residual."""
    i = pred.inp
    T, omega = i.dt_stance, pred.defs[w]
    tau_s, slip_torque = sp.symbols("tau_s slip_torque", real=True)
    slip_duration = sp.Symbol("slip_duration", nonnegative=True)
    force, tau_sym, y_sym, phi_sym = torque_vertical_force()
    y_t = pred.y(exact_td=True)
    yd_t = y_t.diff(t)
    work = sp.S.Zero
    for node in range(PREDICTION_NODES):
        t_i = T * sp.Rational(2 * node + 1, 2 * PREDICTION_NODES)
        tau_i = sp.Piecewise((slip_torque, t_i < slip_duration), (tau_s, True))
        f_i = force.xreplace({tau_sym: tau_i, y_sym: y_t.xreplace({t: t_i}),
                              phi_sym: gam - omega * t_i})
        work += f_i * yd_t.xreplace({t: t_i}) * T / PREDICTION_NODES
    yd_T = yd_t.xreplace({t: T})
    # Built unevaluated: evaluating Max asks SymPy's assumptions about the sign of the huge
    # argument (≈2.7 s) and keeps both arguments anyway.
    ydot_lo = sp.sign(yd_T) * sp.sqrt(sp.Max(yd_T ** 2 + 2 * work / i.M, 0, evaluate=False))
    y_lo_est = i.y_ft_lo + i.L * sp.cos(gam - omega * T)                          # (39)
    ydot_lo_des = sp.sqrt(2 * i.g * (i.h_des - y_lo_est))                         # (40)
    residual = ydot_lo - ydot_lo_des                                              # (41)
    printed = paper_appendix_b.liftoff_estimates(
        L=i.L, g=i.g, xdot_des=i.xdot_des, dt_s=T, h_des=i.h_des, y_ft_lo=i.y_ft_lo,
        gamma_td=gam)
    derived_39 = pred.expand_all(i.y_ft_lo + i.L * sp.cos(gam - w * T))
    checks = [compare("(39) y_lo,est", printed["(39) y_lo,est"], derived_39),
              compare("(40) ẏ_lo,des", printed["(40) ẏ_lo,des"], ydot_lo_des),
              compare("(2) vertical force of τ", sm_torque_term_printed(), force.xreplace(
                  {phi_sym: sp.atan(sp.Symbol("x_rel", real=True) / y_sym)}),
                  "−τ sin γ / l of (2) with l = y / cos γ (12), tan γ = (x_ft − x) / y")]
    names = [n for n, _ in inputs]
    spec = FunctionSpec(
        "xmp2_touchdown_residual",
        inputs=[("gamma_td", gam)] + [(n, s_) for n, s_ in inputs]
        + [("tau_s", tau_s), ("slip_torque", slip_torque), ("slip_duration", slip_duration)],
        outputs=[("residual", underdamped_only(residual, i))],
        doc="Eq. (41) unlinearised with the stance torque's work: residual (m/s) = predicted "
            "liftoff vertical speed − ẏ_lo,des (40) at y_lo,est (39); its Jacobian (jac_) "
            "is Newton's derivative in gamma_td (m/s/rad). The prediction is ẏ(Δt_s) of "
            "(38) with (35), (36) exact, plus the vertical work of the stance torque "
            f"(−τ sin φ cos φ / y of (2), (12) against ẏ(t) of (38), midpoint rule on "
            f"{PREDICTION_NODES} nodes). "
            f"Inputs gamma_td (rad), {', '.join(names)} as in xmp2_touchdown_angle; tau_s "
            "the stance torque (Nm), slip_torque (Nm) applied for the first slip_duration (s) "
            "of the stance (Table 2 (c)). NaN unless b_eq² < 4 M_eq k_eq (underdamped) and "
            "where (40)'s square root has no real value.")
    formulas = [("\\text{vertical force of } \\tau \\; (2), (12)", force),
                ("(39)", sp.Eq(sp.Symbol("y_lo_est"), y_lo_est)),
                ("(40)", sp.Eq(sp.Symbol("ydot_lo_des"), ydot_lo_des))]
    return spec, checks, formulas


def sm_torque_term_printed() -> sp.Expr:
    """The τ term of (2) as printed, m_b ÿ ∋ −τ sin γ / l, with the body at (x, y) above the
    foot: sin γ = x_rel / l, l = √(x_rel² + y²), x_rel = x_ft − x."""
    tau_, x_rel = sp.Symbol("tau", real=True), sp.Symbol("x_rel", real=True)
    y_ = sp.Symbol("y", positive=True)
    l_ = sp.sqrt(x_rel ** 2 + y_ ** 2)
    gamma_ = sp.atan(x_rel / y_)
    m_b = sp.Symbol("m_b", positive=True)
    _, yddot = paper.sm_stance_accelerations(l=l_, gamma=gamma_, l_dot=0, m_b=m_b, L=l_,
                                             k=0, b=0, g=0, tau=tau_)
    return sp.simplify(m_b * yddot)


def touchdown_spec(pred: Prediction, name: str, inputs: list[tuple[str, sp.Basic]],
                   doc: str = "") -> FunctionSpec:
    """A FunctionSpec of the closed form (42) (plus the unclipped r/R as a flag)."""
    gamma_td = pred.gamma_td_base()
    ratio = pred.expand_all(pred.ratio)
    return FunctionSpec(name, inputs=inputs, outputs=[("gamma_td", gamma_td), ("r_over_R", ratio)],
                        doc=doc)


_TD_DOC = (
    "Eq. (42), App. B: touchdown angle γ_td^j (rad) = θ − acos(r/R), the physical root of the "
    "Taylor-linearised (41) (the printed '+' root is not physical, see DERIVATION.md). "
    "Inputs: M_eq, k_eq, b_eq equivalent mass (kg), stiffness (N/m), damping (Ns/m) from (27), "
    "(31); L leg free length (m); g (m/s²); xdot_des (m/s); h_des apex target (m); dt_stance "
    "stance-time estimate Δt_s^{j−1} (s); y_apex_est (37) (m); y_ft_lo foot height at the "
    "previous liftoff (m, negative = penetration). Output r_over_R: the unclipped r/R; "
    "|r_over_R| > 1 means the linearised (41) has no root and gamma_td is the clipped best "
    "angle (flag it). Domain (the caller must check, NaN otherwise): y_apex_est > L, "
    "h_des > L + y_ft_lo, b_eq² < 4 M_eq k_eq.")


def derive() -> Section:
    inp = Inputs.xmp2()
    pred = Prediction(inp)
    sec = Section("x-MP-II: stance prediction (34)–(38), touchdown angle (42), Appendix B, "
                  "equivalent parameters (27)–(31), stance torque (43)–(50)")
    y_sym = sp.Function("y")(t)
    sec.formulas += [
        ("(34)", sp.Eq(inp.M * y_sym.diff(t, 2) + inp.b * y_sym.diff(t) + inp.k * y_sym,
                       inp.k * inp.L * sp.cos(gam - inp.xdot_des * t / inp.L) - inp.M * inp.g)),
        ("(38)", sp.Eq(y_sym, pred.y_general)),
        ("\\omega", sp.Eq(w, pred.defs[w])),
    ]
    for s, label in [(a1, "(B.1)"), (a2, "(B.2)"), (A, "(B.3)"), (B, "(B.4)")]:
        sec.formulas.append((label, sp.Eq(s, pred.defs[s])))
    sec.formulas += [("(B.5)", sp.Eq(c1, pred.c1_expr)), ("(B.6)", sp.Eq(c2, pred.c2_expr))]
    for s, label in [(d1, "(B.12)"), (d2, "(B.13)"), (d3, "(B.14)"), (d4, "(B.15)")]:
        sec.formulas.append((label, sp.Eq(s, pred.defs[s])))
    for s, label in [(e1, "(B.16)"), (e2, "(B.17)"), (e3, "(B.18)"), (e4, "(B.19)"),
                     (e5, "(B.20)"), (e6, "(B.21)")]:
        sec.formulas.append((label, sp.Eq(s, pred.defs[s])))
    sec.formulas += [
        ("(41) linearised", sp.Eq(P_ * sp.cos(gam) + Q_ * sp.sin(gam), r_)),
        ("P", sp.Eq(P_, pred.defs[P_])), ("Q", sp.Eq(Q_, pred.defs[Q_])),
        ("r", sp.Eq(r_, pred.defs[r_])),
        ("R, \\theta", sp.Tuple(sp.Eq(sp.Symbol("R"), pred.R),
                                sp.Eq(sp.Symbol("theta"), pred.theta))),
        ("(42) physical root", sp.Eq(gam, pred.theta - sp.acos(r_ / pred.R))),
    ]
    sec.checks += appendix_b_checks(pred)

    inputs = [(n, getattr(inp, f)) for n, f in [
        ("M_eq", "M"), ("k_eq", "k"), ("b_eq", "b"), ("L", "L"), ("g", "g"),
        ("xdot_des", "xdot_des"), ("h_des", "h_des"), ("dt_stance", "dt_stance"),
        ("y_apex_est", "y_apex_est"), ("y_ft_lo", "y_ft_lo")]]
    sec.functions.append(touchdown_spec(pred, "xmp2_touchdown_angle", inputs, doc=_TD_DOC))
    eq_spec, eq_formulas = equivalent_params()
    torque_spec, torque_formulas = stance_torque()
    full_spec, full_formulas = stance_torque_full()
    sec.functions += [eq_spec, torque_spec, full_spec]
    sec.formulas += eq_formulas + torque_formulas + full_formulas
    y_exact = pred.y(exact_td=True)
    sec.functions.append(FunctionSpec(
        "xmp2_stance_prediction",
        inputs=[(n, s) for n, s in inputs if n not in ("h_des", "y_ft_lo", "dt_stance")]
        + [("gamma_td", gam), ("t", t)],
        outputs=[("y", underdamped_only(y_exact, inp)),
                 ("ydot", underdamped_only(y_exact.diff(t), inp))],
        doc="Eq. (38) with (35), (36) exact: predicted body height y (m) and vertical speed ydot "
            "(m/s) at time t (s) after touchdown, for touchdown angle gamma_td (rad); other inputs "
            "as in xmp2_touchdown_angle. NaN unless b_eq² < 4 M_eq k_eq (underdamped)."))

    residual_spec, residual_checks, residual_formulas = touchdown_residual(pred, inputs)
    sec.functions.append(residual_spec)
    sec.checks += residual_checks
    sec.formulas += residual_formulas

    res = sweep(pred)
    sec.notes += [
        "(42) as printed, γ_td = θ + acos(r/R), with θ = atan2(Q, P) the phase of "
        "P cos γ + Q sin γ = R cos(γ − θ), gives angles of "
        f"{res['printed_min_deg']:.0f}°…{res['printed_max_deg']:.0f}° over the sweep below: not a "
        "touchdown angle. The physical root, small and positive for forward hopping, is "
        "θ − acos(r/R); it is the one generated. (θ, r, R are lost in the extraction, so the "
        "paper's '+' may belong to a different definition of θ.)",
        "Closed form (42) vs a numerical root of the unlinearised (41) (square roots of (36), "
        f"(40) exact), {res['n']} seeded samples: Table 4 robot, M' = 4 kg, xdot_des 0.4–1.2 m/s, "
        "b' 5–40 Ns/m, k' = (π/Δt_s)² M' with Δt_s 0.04–0.09 s, y_apex_est 0.32–0.35 m, "
        "h_des = y_apex_est ± 2 cm (at least 0.31 m), y_ft_lo 0–5 mm of penetration. "
        f"Root found in {res['found']}/{res['n']}; exact roots span {res['root_min_deg']:.1f}°…"
        f"{res['root_max_deg']:.1f}°; worst error {res['worst_deg']:.2f}°, median "
        f"{res['median_deg']:.3f}°. Worst error by size of the exact root: "
        + ", ".join(f"|γ*| ≤ {lim}°: {e:.2f}°" for lim, e in res["bands"].items())
        + f". |r/R| > 1 (clipped) in {res['clipped']} samples. The error is the Taylor "
        "remainder of the square roots of (36), (40) about cos = 1, growing like (1 − cos γ_td)²; "
        f"the worst case ({res['worst_case']}) is slow hopping that must gain apex height "
        "against a large b', which only a large touchdown angle can deliver.",
    ]
    return sec
