"""What every derivation module returns: formulas, checks against the paper, functions to emit.

Each module (detailed_model, simple_model, terrain, xmp2, mp) exposes `derive() -> Section`;
derive/emit.py turns the sections into generated/ and the verification table.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import sympy as sp

MATCH, DIFFERS, DERIVED = "match", "differs", "derived"


@dataclass
class Check:
    """One row of the verification table.

    item: the paper's label, e.g. "(A.1) H[1,2]" or "(B.7) c1"; printed: the printed
    expression (None where the paper's copy is lost); derived: our expression; status:
    match (printed − derived simplifies to 0), differs, or derived (nothing legible to
    compare with); note: a word on a difference or on how the item was checked.
    """

    item: str
    printed: sp.Expr | None
    derived: sp.Expr
    status: str
    note: str = ""


@dataclass
class FunctionSpec:
    """A CasADi Function to generate: named symbolic inputs and outputs.

    inputs/outputs: (name, sympy Symbol or Matrix) in order; param_names: for inputs that
    are parameter vectors, the element names in order (written to the manifest);
    derivative_order: derivatives emitted in C — 0: none; 1: jac_, fwd1_, adj1_; 2: also
    their derivatives, which forward sensitivities through an integrator (IDAS, CVODES) need.
    compose, reference: for a numerical scheme over derived functions (e.g. an integrator
    over the derived model), which has no SymPy form: `compose()` builds the CasADi Function
    (inputs/outputs then name it, their values are None) and `reference(fn)` checks it
    against an independent computation (raises ArithmeticError).
    """

    name: str
    inputs: list[tuple[str, sp.Basic]]
    outputs: list[tuple[str, sp.Basic]]
    doc: str
    param_names: dict[str, list[str]] = field(default_factory=dict)
    derivative_order: int = 1
    compose: Callable[[], ca.Function] | None = None
    reference: Callable[[ca.Function], None] | None = None


def inside_integrators(specs: list[FunctionSpec]) -> None:
    """Mark model functions, which may sit inside an integrator whose sensitivities are
    needed: derivative_order 2 for each."""
    for spec in specs:
        spec.derivative_order = 2


@dataclass
class Section:
    """A derivation's result: LaTeX formulas for DERIVATION.md, checks, functions, notes."""

    title: str
    formulas: list[tuple[str, sp.Basic]] = field(default_factory=list)
    checks: list[Check] = field(default_factory=list)
    functions: list[FunctionSpec] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def compare(item: str, printed: sp.Expr | None, derived: sp.Expr, note: str = "") -> Check:
    """Check one item: match iff simplify(printed − derived) == 0; printed None → derived."""
    if printed is None:
        return Check(item, None, derived, DERIVED, note)
    same = sp.simplify(sp.expand(printed - derived)) == 0
    return Check(item, printed, derived, MATCH if same else DIFFERS, note)
