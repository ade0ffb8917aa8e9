"""An independent Simple-Model stance (Eqs. (1)-(2), foot pinned at the origin), integrated
with scipy for reference values in the controller tests. Not used by monopod/."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def sm_stance(m, L, k, b, g, gamma_td, xdot_td, ydot_td, tau=0.0):
    """Integrate one stance from touchdown at leg angle gamma_td (rad) with body velocity
    (xdot_td, ydot_td) until the leg force k(L − l) − b l̇ reaches zero.

    Returns a dict: t (s), x, y, xdot, ydot arrays, the stance time, lowest body height, the
    damping loss ∫ b l̇² dt (J) and the actuator work ∫ τ γ̇ dt (J).
    """
    def rates(t, s):
        x, y, vx, vy, _, _ = s
        l = np.hypot(x, y)
        sg, cg = -x / l, y / l                      # x = x_ft − l sin γ, x_ft = 0
        ldot = (x * vx + y * vy) / l
        gdot = -(vx * y - vy * x) / l ** 2           # γ = atan2(−x, y)
        force = k * (L - l) - b * ldot
        ax = (-force * sg - tau * cg / l) / m        # Eq. (1)
        ay = (force * cg - tau * sg / l) / m - g     # Eq. (2)
        return [vx, vy, ax, ay, b * ldot ** 2, tau * gdot]

    def leg_force(t, s):
        x, y, vx, vy = s[:4]
        l = np.hypot(x, y)
        return k * (L - l) - b * (x * vx + y * vy) / l if t > 1e-6 else 1.0
    leg_force.terminal, leg_force.direction = True, -1

    s0 = [-L * np.sin(gamma_td), L * np.cos(gamma_td), xdot_td, ydot_td, 0.0, 0.0]
    sol = solve_ivp(rates, (0.0, 1.0), s0, events=leg_force, rtol=1e-11, atol=1e-13,
                    dense_output=True, max_step=1e-4)
    t = sol.t
    return {"t": t, "x": sol.y[0], "y": sol.y[1], "xdot": sol.y[2], "ydot": sol.y[3],
            "stance_time": t[-1], "y_min": sol.y[1].min(), "damping_loss": sol.y[4, -1],
            "actuator_work": sol.y[5, -1], "gamma_lo": np.arctan2(-sol.y[0, -1], sol.y[1, -1])}
