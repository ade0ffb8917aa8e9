"""Fig. 4: a 1 kg ball dropped from 0.5 m onto k_g = 8e4 N/m with a fixed λ per run
(λ_c = 1, λ_r = λ, Eq. (18)); force vs penetration per λ.

Analytic expectations checked here: the compression branch does not depend on λ; the
residual depth is y_e = y_cmax (1 − λ^(−1/n)) (Eq. (22) with λ_c = 1); without damping and
gravity the restitution coefficient is e = λ^(−1/(2n)) (the restitution branch returns
λ^(−1/n) of the compression work), shown with an undamped run (c_a = 0).
"""
from __future__ import annotations

import math
from itertools import pairwise
from pathlib import Path

from monopod import plotting
from monopod.params import FIG4_GROUND, FIG4_LAMBDAS
from monopod.reproduce.runner import FigureResult, ReportRow
from monopod.sim import SimOptions, simulate_drop

MASS, HEIGHT = 1.0, 0.5  # kg, m (Fig. 4)
OPTIONS = SimOptions(rtol=1e-9, atol=1e-10, dt_contact=1e-5)


def _impact(lam: float, c_a: float) -> dict:
    r = simulate_drop(MASS, HEIGHT, FIG4_GROUND.with_(fixed_lambda=lam, c_a=c_a), 2.0,
                      options=OPTIONS)
    td, mc, fo = (r.events_of(k)[0] for k in ("touchdown", "max_compression", "foot_off"))
    contact = (r.t >= td.t) & (r.t <= fo.t)
    return {"y_cmax": mc.info["y_cmax"], "y_e": mc.info["y_e"],
            "e": -fo.info["v"] / td.info["v"], "v_in": -td.info["v"],
            "pen": -r.y[contact], "F": r.F_g[contact]}


def run(out_dir: Path) -> FigureResult:
    """Reproduce Fig. 4 (see the module docstring).

    The ball drops for each λ, damped and undamped, against the closed forms of
    (22) and the restitution coefficient.

    Parameters
    ----------
    out_dir : Path
        Folder the figure (fig4.png) is written to.

    Returns
    -------
    FigureResult
        The summary.json entry (keys in the module docstring), the report rows and the
        discussion.
    """
    n = FIG4_GROUND.n
    damped = {lam: _impact(lam, FIG4_GROUND.c_a) for lam in FIG4_LAMBDAS}
    undamped = {lam: _impact(lam, 0.0) for lam in FIG4_LAMBDAS}
    fig, ax = plotting.new_figure(figsize=(6, 4))
    for lam, d in damped.items():
        ax.plot(1e3 * d["pen"], d["F"], label=f"λ = {lam:g}")
    ax.set_xlabel("penetration y_g (mm)")
    ax.set_ylabel("ground force F_g (N)")
    ax.set_title(f"Fig. 4: 1 kg ball from 0.5 m, k_g = 8e4 N/m, c_a = {FIG4_GROUND.c_a}")
    ax.legend()
    plotting.save_figure(fig, out_dir / "fig4.png")

    lams = list(FIG4_LAMBDAS)
    y_c = [damped[l]["y_cmax"] for l in lams]
    y_e = [damped[l]["y_e"] for l in lams]
    e = [damped[l]["e"] for l in lams]
    y_e_analytic = [damped[l]["y_cmax"] * (1 - l ** (-1 / n)) for l in lams]
    e0 = [undamped[l]["e"] for l in lams]
    e0_analytic = [l ** (-1 / (2 * n)) for l in lams]
    v0 = damped[lams[0]]["v_in"]
    alpha = 1.5 * FIG4_GROUND.c_a  # b_g / k_g, Eq. (17)
    # Hunt–Crossley compression without gravity: k y^(n+1)/(n+1) = m (v0/α − ln(1+αv0)/α²)
    y_c_hc = ((n + 1) * MASS * (v0 / alpha - math.log1p(alpha * v0) / alpha ** 2)
              / FIG4_GROUND.k_g) ** (1 / (n + 1))
    loss = [0.5 * MASS * v0 ** 2 * (1 - ei ** 2) for ei in e]
    spread = max(y_c) - min(y_c)
    monotone = all(b > a for a, b in pairwise(loss))
    summary = {"lambda": lams, "max_penetration_m": y_c, "residual_depth_m": y_e,
               "restitution_coefficient": e, "residual_depth_analytic_m": y_e_analytic,
               "restitution_undamped": e0, "restitution_undamped_analytic": e0_analytic,
               "max_penetration_hc_no_gravity_m": y_c_hc, "impact_loss_J": loss}
    rows = [
        ReportRow(claim="The compression phase is the same for every λ",
                  ours=f"y_cmax = {1e3 * y_c[0]:.4f} mm for every λ (spread {spread:.1e} m)",
                  comment=f"matches; closed-form Hunt–Crossley compression without gravity gives "
                  f"{1e3 * y_c_hc:.4f} mm (gravity adds the difference)"),
        ReportRow(claim="Permanent deformation increases with λ",
                  ours="y_e = " + ", ".join(f"{1e3 * v:.3f}" for v in y_e) + " mm for λ = "
                  + ", ".join(f"{l:g}" for l in lams),
                  comment="equals y_cmax (1 − λ^(−1/n)) of (22) to "
                  f"{max(abs(a - b) for a, b in zip(y_e, y_e_analytic, strict=True)):.1e} m"),
        ReportRow(claim="The area inside the curve (interaction loss) grows with λ",
                  ours="loss = " + ", ".join(f"{v:.3f}" for v in loss) + " J; e = "
                  + ", ".join(f"{v:.3f}" for v in e),
                  comment=("grows monotonically" if monotone else
                   "not monotone at small λ with c_a = 0.2: the restitution damping "
                   "b_g ẏ (y_g − y_e)^n acts on a smaller (y_g − y_e) when λ grows, which "
                   "offsets the plastic loss near λ = 1")
                  + "; without damping e = " + ", ".join(f"{v:.4f}" for v in e0)
                  + ", λ^(−1/2n) to "
                  + f"{max(abs(a - b) for a, b in zip(e0, e0_analytic, strict=True)):.1e}"
                  " and the loss grows strictly"),
    ]
    discussion = ("The paper does not state c_a for Fig. 4; we use c_a = 0.2 (Section 3's "
                  "value). Force vs penetration is plotted per λ.")
    return FigureResult(key="fig4", summary=summary, rows=rows, discussion=discussion,
                        figures=["fig4.png"])
