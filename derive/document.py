"""generated/DERIVATION.md: every section's formulas in LaTeX, notes, checks and functions.

Written by `make derive` (derive.emit.write) next to the generated functions.
"""
from __future__ import annotations

import sympy as sp

from derive.section import DERIVED, DIFFERS, MATCH, Section


def _latex(expr) -> str:
    return sp.latex(expr, symbol_names=_symbol_names(expr))


def _symbol_names(expr) -> dict:
    """Render x_dot as \\dot{x}, lambda_c as \\lambda_{c}, … in LaTeX."""
    names = {}
    free = expr.free_symbols if hasattr(expr, "free_symbols") else set()
    for s in free:
        name = s.name
        for suffix, accent in (("_ddot", r"\ddot"), ("_dot", r"\dot")):
            if name.endswith(suffix):
                base = sp.latex(sp.Symbol(name[: -len(suffix)]))
                names[s] = f"{accent}{{{base}}}"
                break
    return names


def _cell(expr) -> str:
    """Inline LaTeX for a Markdown table cell (a bare | would end the cell)."""
    return "$" + _latex(expr).replace("|", r"\vert ") + "$"


def derivation_markdown(sections: list[Section]) -> str:
    """generated/DERIVATION.md: formulas in LaTeX, notes, verification table, functions."""
    statuses = [c.status for s in sections for c in s.checks]
    out = ["# Derivation", "",
           f"Written by `make derive` from derive/ (SymPy {sp.__version__}); do not edit. Every "
           "formula below is derived; the paper's printed versions are used only in the "
           "verification tables.", "",
           f"Verification: {statuses.count(MATCH)} items match the paper, "
           f"{statuses.count(DIFFERS)} differ, {statuses.count(DERIVED)} are derived where the "
           "paper's copy is not legible.", ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        for label, expr in s.formulas:
            out += [f"**{label}**", "", "$$", _latex(expr), "$$", ""]
        for note in s.notes:
            out += [f"- {note}"]
        if s.notes:
            out.append("")
        if s.checks:
            out += ["| item | printed | derived | status | note |", "|---|---|---|---|---|"]
            for c in s.checks:
                printed = "—" if c.printed is None else _cell(c.printed)
                out.append(f"| {c.item} | {printed} | {_cell(c.derived)} | {c.status} | {c.note} |")
            out.append("")
        if s.functions:
            out += ["Generated functions:", ""]
            for f in s.functions:
                ins = ", ".join(n for n, _ in f.inputs)
                outs = ", ".join(n for n, _ in f.outputs)
                out.append(f"- `{f.name}({ins}) → ({outs})`: {f.doc}")
            out.append("")
    return "\n".join(out) + "\n"
