"""An independent reference for vertical hops of the Detailed Model: scipy's Radau on the
two-coordinate model (γ ≡ 0), written here from the model's geometry, not from monopod.

With γ = 0 the leg stays vertical and q reduces to (l, y_ft): body at y_ft + l, the leg's
CoM at y_ft + l/2 (a rod, CoM mid-leg). Kinetic energy ½ M (ẏ_ft + l̇)² + ½ m_l (ẏ_ft +
l̇/2)², potential (M + m_l) g y_ft + (M + m_l/2) g l + ½ k (L − l)², leg damping ½ b_l l̇²;
ground force F_g = (λ k_g + b_g ẏ_g) max(y_g − y_e, 0)^n on y_ft, y_g = −y_ft (Eq. (18)),
with the instances of Eqs. (19), (20), (22) typed from the paper.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def lambda_r(a: float, beta: float, i: int) -> float:
    """Eq. (20)."""
    return 1.0 + a * (1.0 - math.exp(-i * beta))


def residual_depth(y_cmax: float, y_e_prev: float, lam_c: float, lam_r: float,
                   n: float) -> float:
    """Eq. (22)."""
    ratio = (lam_c / lam_r) ** (1.0 / n)
    return y_cmax * (1.0 - ratio) + y_e_prev * ratio


def vertical_hops(robot, k_g: float, b_g: float, n: float, a: float, beta: float,
                  body_height: float, contacts: int, rtol: float = 1e-10,
                  atol: float = 1e-12) -> list[tuple[float, str, float]]:
    """Events (t (s), kind, value) of a vertical drop from rest with the body at
    `body_height` (m) and the leg at free length, for `contacts` contacts: touchdown,
    max_compression (value: the new y_e, m), foot_off (value: the CoM's vertical speed),
    apex (value: body height). Raises if a recompression occurs (not modelled here)."""
    M, m, L, k, b_l, g = robot.M, robot.m_l, robot.L, robot.k, robot.b_l, robot.g
    H = np.array([[M + m / 4, M + m / 2], [M + m / 2, M + m]])
    state = {"contact": False, "phase": "compression", "lam": 1.0, "y_e": 0.0, "i": 0,
             "lam_r_prev": 1.0}

    def force(y_ft, yd_ft):
        pen = max(-y_ft - state["y_e"], 0.0)
        return (state["lam"] * k_g + b_g * (-yd_ft)) * pen ** n if state["contact"] else 0.0

    def rhs(t, s):
        l, y, ld, yd = s
        Q = np.array([-(M + m / 2) * g + k * (L - l) - b_l * ld,
                      -(M + m) * g + force(y, yd)])
        acc = np.linalg.solve(H, Q)
        return [ld, yd, acc[0], acc[1]]

    def touchdown(t, s):
        return s[1] + state["y_e"]
    touchdown.terminal, touchdown.direction = True, -1

    def max_compression(t, s):
        return s[3]                 # ẏ_ft rises through 0: ẏ_g falls through 0
    max_compression.terminal, max_compression.direction = True, 1

    def separation(t, s):
        return s[1] + state["y_e"]  # foot back at the crater surface
    separation.terminal, separation.direction = True, 1

    def recompression(t, s):
        return s[3]
    recompression.terminal, recompression.direction = True, -1

    def apex(t, s):
        return s[3] + s[2]
    apex.terminal, apex.direction = True, -1

    s = np.array([L, body_height - L, 0.0, 0.0])
    t, events, done = 0.0, [], 0
    while done < contacts:
        if not state["contact"]:
            # the drop starts at rest, at its apex; a flight has one apex
            guards = [touchdown, apex] if events and events[-1][1] == "foot_off" else [touchdown]
        elif state["phase"] == "compression":
            guards = [max_compression, separation]
        else:
            guards = [separation, recompression]
        sol = solve_ivp(rhs, (t, t + 5.0), s, method="Radau", rtol=rtol, atol=atol,
                        events=guards, dense_output=False)
        hit = [j for j, te in enumerate(sol.t_events) if len(te)]
        assert hit, "no event within 5 s"
        j = min(hit, key=lambda j: sol.t_events[j][0])
        t, s = sol.t_events[j][0], sol.y_events[j][0].copy()
        name = guards[j].__name__
        if name == "touchdown":
            state["i"] += 1
            i = state["i"]
            state.update(contact=True, phase="compression",
                         lam=1.0 if i == 1 else state["lam_r_prev"])   # Eq. (19)
            events.append((t, "touchdown", s[1]))
        elif name == "max_compression":
            lam_r = lambda_r(a, beta, state["i"])
            y_e = residual_depth(-s[1], state["y_e"], state["lam"], lam_r, n)
            state.update(phase="restitution", lam=lam_r, y_e=y_e, lam_r_prev=lam_r)
            events.append((t, "max_compression", y_e))
        elif name == "separation":
            state["contact"] = False
            com_speed = (M * (s[3] + s[2]) + m * (s[3] + s[2] / 2)) / (M + m)
            events.append((t, "foot_off", com_speed))
            done += 1
        elif name == "recompression":
            raise AssertionError("a recompression: not modelled by this reference")
        else:
            events.append((t, "apex", s[1] + s[0]))
    return events
