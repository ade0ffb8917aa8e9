"""Generic Euler–Lagrange equations with Rayleigh dissipation.

For generalised coordinates q with velocities q̇ and accelerations q̈,

    d/dt(∂L/∂q̇) − ∂L/∂q + ∂D/∂q̇ = Q,      L = T − U,

where T is the kinetic energy, U the potential energy, D the Rayleigh dissipation
function and Q the generalised forces, Q_i = ∂P/∂q̇_i of the power P that the external
forces and torques deliver. The left side is linear in q̈, so it splits into
H(q) q̈ + V(q, q̇) — the form of the paper's Eq. (26).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Coordinates:
    """Generalised coordinates and their first and second time derivatives (column vectors)."""

    q: sp.Matrix
    qdot: sp.Matrix
    qddot: sp.Matrix

    @classmethod
    def named(cls, names: list[str], **assumptions) -> Coordinates:
        """Coordinates named e.g. ['l', 'gamma'] → l, l_dot, l_ddot, gamma, gamma_dot, …"""
        q = sp.Matrix([sp.Symbol(n, **assumptions) for n in names])
        qdot = sp.Matrix([sp.Symbol(f"{n}_dot", real=True) for n in names])
        qddot = sp.Matrix([sp.Symbol(f"{n}_ddot", real=True) for n in names])
        return cls(q, qdot, qddot)

    def time_derivative(self, expr: sp.Expr) -> sp.Expr:
        """Total time derivative of an expression in q, q̇ (chain rule)."""
        return sum((sp.diff(expr, qi) * vi
                    for qi, vi in zip(self.q, self.qdot, strict=True)), sp.S.Zero) + sum(
            (sp.diff(expr, vi) * ai for vi, ai in zip(self.qdot, self.qddot, strict=True)),
            sp.S.Zero
        )

    def velocity(self, position: sp.Matrix) -> sp.Matrix:
        """Velocity of a point whose position is given in terms of q."""
        return position.jacobian(self.q) * self.qdot


def kinetic_energy_point(mass: sp.Expr, velocity: sp.Matrix) -> sp.Expr:
    """½ m |v|² of a point mass."""
    return sp.Rational(1, 2) * mass * (velocity.T * velocity)[0, 0]


def generalized_forces(power: sp.Expr, coords: Coordinates) -> sp.Matrix:
    """Q_i = ∂P/∂q̇_i of the power P = Σ F·v + Σ τ ω delivered by the external forces."""
    return sp.Matrix([sp.diff(power, v) for v in coords.qdot])


def euler_lagrange(kinetic: sp.Expr, potential: sp.Expr, dissipation: sp.Expr,
                   coords: Coordinates) -> tuple[sp.Matrix, sp.Matrix]:
    """Return (H, V) with d/dt(∂L/∂q̇) − ∂L/∂q + ∂D/∂q̇ = H q̈ + V, simplified entry by entry."""
    lagrangian = kinetic - potential
    lhs = []
    for qi, vi in zip(coords.q, coords.qdot, strict=True):
        dl_dv = sp.diff(lagrangian, vi)
        lhs.append(coords.time_derivative(dl_dv) - sp.diff(lagrangian, qi)
                   + sp.diff(dissipation, vi))
    lhs = sp.Matrix(lhs)
    H = lhs.jacobian(coords.qddot).applyfunc(sp.simplify)
    at_rest = {a: 0 for a in coords.qddot}
    V = lhs.subs(at_rest).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    # H q̈ + V must reproduce the equations exactly (they are linear in q̈).
    rest = (H * coords.qddot + V - lhs).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    if rest != sp.zeros(*lhs.shape):
        raise ArithmeticError(f"equations of motion are not linear in q̈: remainder {rest}")
    return H, V
