"""MultiPart controller (MP), Section 2: explicit f of (14) and g of (15) from (10)–(13), (1).

Notation (SI units): m_b body mass (kg), k leg spring (N/m), b leg damping (Ns/m), L leg free
length (m), g gravity (m/s²) — the nominal Simple Model values (MP knows no terrain and no
equivalent parameters). v = ẋ_des (m/s), ω = v/L (rad/s), T = dt_stance the stance-time
estimate (s, e.g. π √(m_b/k) or the measured last stance), γ_td (rad), t time since
touchdown (s). The liftoff state of the previous gait is (ẋ_lo, y_lo, ẏ_lo) of the body.

(14) f: the stance prediction (11) is (34) with (m_b, k, b) in place of (M', k', b') and the
foot on rigid ground (y_ft,lo = 0), with the apex estimate (37) from the liftoff state; so f
is the x-MP-II closed form (42) (derive/xmp2.py) under that substitution.

(15) g: the horizontal equation (1), linearised as follows. With (12) y = l cos γ and
(13) ẏ ≈ l̇ cos γ, the radial leg force F_r = k (L − l) − b l̇ satisfies, by (11),
F_r cos γ = m_b (ÿ + g) (τ_s not affecting vertical motion), so (1) is exactly
m_b ẍ = −m_b (ÿ + g) tan γ − τ_s cos γ / l. Linearised: tan γ ≈ γ, cos γ / l ≈ 1/L:

    m_b ẍ = −m_b (ÿ + g) γ(t) − τ_s / L,     γ(t) = γ_td − ω t   (10).

Integrated over the stance by parts, ∫ ÿ γ dt = [ẏ γ]_0^T + ω [y]_0^T, so only the predicted
(38) touchdown and liftoff values of y, ẏ enter; ẋ(0) = ẋ_lo^{j−1} (ballistic flight) and
ẋ(T) = ẋ_des give τ_s.
"""
from __future__ import annotations

import sympy as sp

from derive import xmp2
from derive.section import DERIVED, Check, FunctionSpec, Section


def symbols() -> dict[str, sp.Symbol]:
    """MP's symbols by name: the nominal robot (m_b, k, b, L, g), the set points, the
    nominal stance time and the liftoff state."""
    real = ("xdot_des", "ydot_lo", "xdot_lo", "gamma_td")
    return xmp2.symbol_table(("m_b", "k", "b", "L", "g", "h_des", "dt_stance", "y_lo", *real),
                             set(real))


def substitution(s: dict[str, sp.Symbol]) -> dict[sp.Symbol, sp.Expr]:
    """The x-MP-II inputs of (42) -> MP's: M' -> m_b, k' -> k, b' -> b, y_ft,lo -> 0 (rigid
    ground), y_apex,est -> y_lo + ẏ_lo²/(2g) (37); L, g, ẋ_des, h_des, Δt_s unchanged."""
    x = xmp2.Inputs.xmp2()
    return {x.M: s["m_b"], x.k: s["k"], x.b: s["b"], x.y_ft_lo: sp.S.Zero,
            x.y_apex_est: s["y_lo"] + s["ydot_lo"] ** 2 / (2 * s["g"]),          # (37)
            x.L: s["L"], x.g: s["g"], x.xdot_des: s["xdot_des"], x.h_des: s["h_des"],
            x.dt_stance: s["dt_stance"]}


def prediction(s: dict[str, sp.Symbol]) -> xmp2.Prediction:
    """(11) solved as (34) with the nominal parameters, rigid ground, apex from (37)."""
    x, sub = xmp2.Inputs.xmp2(), substitution(s)
    return xmp2.Prediction(xmp2.Inputs(**{f: sub[getattr(x, f)] for f in (
        "M", "k", "b", "L", "g", "xdot_des", "h_des", "dt_stance", "y_apex_est", "y_ft_lo")}))


P_MP, Q_MP, r_MP, R_MP, theta_MP = sp.symbols("P_MP Q_MP r_MP R_MP theta_MP", real=True)
"""θ, r, R, P, Q of (42) (x-MP-II section) under `substitution`: MP's (14) in their terms."""


def touchdown_formulas(s: dict[str, sp.Symbol]) -> list[tuple[str, sp.Basic]]:
    """(14) f as the x-MP-II closed form (42) with the nominal parameters substituted."""
    sub = {k: v for k, v in substitution(s).items() if k != v}
    keys, values = tuple(sub), tuple(sub.values())
    return [
        ("(14) f", sp.Eq(s["gamma_td"], theta_MP - sp.acos(r_MP / R_MP))),
        *((f"{name}_MP", sp.Eq(mp_sym, sp.Subs(x_sym, keys, values)))
          for name, mp_sym, x_sym in (("P", P_MP, xmp2.P_), ("Q", Q_MP, xmp2.Q_),
                                      ("r", r_MP, xmp2.r_))),
        ("R_MP, θ_MP", sp.Tuple(sp.Eq(R_MP, sp.sqrt(P_MP**2 + Q_MP**2)),
                                      sp.Eq(theta_MP, sp.atan2(Q_MP, P_MP)))),
    ]


def stance_torque(s: dict[str, sp.Symbol], pred: xmp2.Prediction) -> tuple[sp.Expr, dict]:
    """(15): τ_s from the linearised (1) integrated over the stance; returns (τ_s, parts)."""
    m, L, g, T = s["m_b"], s["L"], s["g"], s["dt_stance"]
    tau = sp.Symbol("tau_s", real=True)
    w = s["xdot_des"] / L
    y = pred.y(exact_td=True).xreplace({xmp2.gam: s["gamma_td"]})             # (38), (35), (36)
    yd = y.diff(xmp2.t)
    y0, yT = sp.Symbol("y_0"), sp.Symbol("y_T")
    yd0, ydT = sp.Symbol("ydot_0"), sp.Symbol("ydot_T")
    gamma_T = s["gamma_td"] - w * T                                            # (10) at t = T
    # ∫_0^T (ÿ + g) γ dt, by parts:
    integral = ydT * gamma_T - yd0 * s["gamma_td"] + w * (yT - y0) \
        + g * (s["gamma_td"] * T - w * T**2 / 2)
    dxdot = -integral - tau * T / (m * L)                                      # linearised (1)
    tau_sol = sp.solve(sp.Eq(s["xdot_lo"] + dxdot, s["xdot_des"]), tau)[0]
    ends = {y0: s["L"] * sp.cos(s["gamma_td"]),                                 # (35)
            yd0: yd.subs(xmp2.t, 0),
            yT: y.subs(xmp2.t, T), ydT: yd.subs(xmp2.t, T)}
    return tau_sol.xreplace(ends), {"tau_s(y_0, y_T, ydot_0, ydot_T)": tau_sol}


def derive() -> Section:
    s = symbols()
    pred = prediction(s)
    sec = Section("MP: touchdown angle f (14) and stance torque g (15), derived from "
                  "(10)–(13), (1)")
    td_inputs = [(n, s[n]) for n in ("m_b", "k", "b", "L", "g", "xdot_des", "h_des",
                                      "dt_stance", "y_lo", "ydot_lo")]
    sec.functions.append(xmp2.touchdown_spec(
        pred, "mp_touchdown_angle", td_inputs,
        doc="Eq. (14) f, derived: touchdown angle γ_td (rad) from the liftoff state, as the "
            "x-MP-II closed form (42) with the nominal SM m_b (kg), k (N/m), b (Ns/m) and rigid "
            "ground (y_ft,lo = 0). L (m), g (m/s²), xdot_des (m/s), h_des apex target (m), "
            "dt_stance stance-time estimate (s, e.g. π√(m_b/k) or the last measured stance), "
            "y_lo, ydot_lo body height (m) and vertical speed (m/s) at the last liftoff "
            "(apex estimate (37)). Output r_over_R as in xmp2_touchdown_angle (|.| > 1: clipped). "
            "Domain: y_lo + ydot_lo²/(2g) > L, h_des > L, b² < 4 m_b k."))
    tau_s, parts = stance_torque(s, pred)
    tq_inputs = [(n, s[n]) for n in ("m_b", "k", "b", "L", "g", "xdot_des", "dt_stance",
                                      "gamma_td", "xdot_lo", "y_lo", "ydot_lo")]
    sec.functions.append(FunctionSpec(
        "mp_stance_torque", inputs=tq_inputs,
        outputs=[("tau_s", xmp2.underdamped_only(tau_s, pred.inp))],
        doc="Eq. (15) g, derived: constant stance torque τ_s (Nm, unsaturated) such that the "
            "linearised (1), m_b ẍ = −m_b (ÿ + g) γ − τ_s/L with γ = γ_td − ẋ_des t/L (10) and "
            "y(t) from (11)/(38), takes the forward speed from xdot_lo (m/s, the last liftoff "
            "speed, kept in flight) to xdot_des (m/s) over dt_stance (s). gamma_td (rad): the "
            "touchdown angle of this gait (from mp_touchdown_angle); y_lo (m), ydot_lo (m/s): "
            "the last liftoff's body height and vertical speed (touchdown speed (36), (37)); "
            "m_b (kg), k (N/m), b (Ns/m), L (m), g (m/s²) the nominal SM. h_des does not enter. "
            "NaN unless b² < 4 m_b k (underdamped) and y_lo + ydot_lo²/(2g) > L cos γ_td."))
    sec.formulas += [
        *touchdown_formulas(s),
        ("(1) linearised", sp.Eq(sp.Symbol("m_b") * sp.Symbol("\\ddot{x}"),
                                 -s["m_b"] * (sp.Symbol("\\ddot{y}") + s["g"])
                                 * (s["gamma_td"] - s["xdot_des"] * xmp2.t / s["L"])
                                 - sp.Symbol("tau_s") / s["L"])),
        ("(15) g", sp.Eq(sp.Symbol("tau_s"), next(iter(parts.values())))),
    ]
    sec.checks += [
        Check("(14) f (not printed)", None, xmp2.Prediction.touchdown_angle(theta_MP, r_MP / R_MP),
              DERIVED, "x-MP-II (42) with P, Q, r (B.7)–(B.11) evaluated at M' = m_b, k' = k, "
              "b' = b, y_ft,lo = 0, y_apex,est = y_lo + ẏ_lo²/(2g) (37): P_MP, Q_MP, r_MP, "
              "R_MP = √(P_MP² + Q_MP²), θ_MP = atan2(Q_MP, P_MP) (MP section of DERIVATION.md)"),
        Check("(15) g (not printed)", None, next(iter(parts.values())), DERIVED,
              "y_0 = L cos γ_td (35); ẏ_0, y_T, ẏ_T from (38) with the exact (36)"),
    ]
    sec.notes.append(
        "MP (14), (15) are not printed; derived here. f is the x-MP-II closed form (42) with the "
        "nominal m_b, k, b, y_ft,lo = 0. g linearises (1) as m_b ẍ = −m_b (ÿ + g) γ − τ_s/L "
        "(tan γ ≈ γ, cos γ / l ≈ 1/L; the radial force from (11) with (12), (13)) and integrates "
        "it over the stance-time estimate dt_stance by parts, so that ẋ(T) = ẋ_des.")
    return sec
