"""The verification table, the staleness check of generated/, and `python -m derive verify`.

Exit-code policy of `python -m derive verify` (bit flags, so both can be reported):
  0  every legible printed item matches its derivation and generated/ is current;
  1  at least one legible item differs from the paper (see its note);
  2  generated/ is stale or missing (its manifest does not match the current derive/
     sources, the SymPy/CasADi versions, or the current set of functions);
  3  both.
Items the paper does not print legibly have status "derived" and never fail.
`python -m derive` (writing generated/) does not fail on "differs": a difference from the
paper is a finding reported in the table, the model is always the derived one. It fails
(and leaves generated/ untouched) when a derivation raises or a generated function does
not reproduce its SymPy expression numerically.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import sympy as sp

from derive import emit
from derive.section import DERIVED, DIFFERS, MATCH, Section

EXIT_DIFFERS, EXIT_STALE = 1, 2


def _plain(expr, width: int = 60) -> str:
    text = "—" if expr is None else sp.sstr(expr)
    return text if len(text) <= width else text[: width - 1] + "…"


def table_rows(sections: list[Section]) -> list[tuple[str, str, str, str, str]]:
    """(item, printed, derived, status, note) for every check of every section."""
    return [(c.item, _plain(c.printed), _plain(c.derived), c.status, c.note)
            for s in sections for c in s.checks]


def format_table(sections: list[Section]) -> str:
    rows = table_rows(sections)
    header = ("item", "printed", "derived", "status")
    widths = [max(len(header[i]), *(len(r[i]) for r in rows)) if rows else len(header[i])
              for i in range(4)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))
    out = [line, "-" * len(line)]
    for r in rows:
        out.append("  ".join(v.ljust(w) for v, w in zip(r[:4], widths, strict=True)))
    counts = {st: sum(r[3] == st for r in rows) for st in (MATCH, DIFFERS, DERIVED)}
    out.append(f"{counts[MATCH]} match, {counts[DIFFERS]} differ, {counts[DERIVED]} derived "
               "(not legible in the paper)")
    for r in rows:
        if r[3] == DIFFERS:
            out.append(f"differs: {r[0]}: {r[4]}")
    return "\n".join(out)


def staleness(sections: list[Section], generated: Path = emit.GENERATED) -> list[str]:
    """Reasons why generated/ does not correspond to the current derive/ (empty if current)."""
    path = Path(generated) / emit.MANIFEST
    if not path.exists():
        return [f"{path} is missing"]
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        return [f"{path} is not valid JSON: {err}"]
    reasons = []
    files = list(manifest.get("sources", {}))
    current = emit.provenance(files)
    for name, digest in current.pop("sources").items():
        if manifest["sources"][name] != digest:
            reasons.append(f"derive/{name} changed since generated/ was written")
    for key, value in current.items():
        if manifest.get(key) != value:
            reasons.append(f"{key}: manifest has {manifest.get(key)!r}, current is {value!r}")
    names = sorted(f.name for s in sections for f in s.functions)
    if sorted(manifest.get("functions", {})) != names:
        reasons.append("the set of functions differs from the current derivation")
    for name, digest in manifest.get("file_sha256", {}).items():
        path = Path(generated) / name
        if not path.exists():
            reasons.append(f"{name} is missing")
        elif hashlib.sha256(path.read_bytes()).hexdigest() != digest:
            reasons.append(f"{name} was modified after `make derive` wrote it")
    if "file_sha256" not in manifest:
        reasons.append("the manifest lists no file checksums")
    return reasons


def exit_code(sections: list[Section], generated: Path = emit.GENERATED, out=print) -> int:
    """Print the table and the staleness verdict; return the exit code (module docstring)."""
    out(format_table(sections))
    code = 0
    if any(c.status == DIFFERS for s in sections for c in s.checks):
        code |= EXIT_DIFFERS
    reasons = staleness(sections, generated)
    if reasons:
        out("generated/ is stale (run `make derive`):")
        for r in reasons:
            out(f"  {r}")
        code |= EXIT_STALE
    else:
        out("generated/ is current.")
    out(f"exit code {code} (0 ok, 1 an item differs from the paper, 2 generated/ stale, 3 both)")
    return code


def main(generated: Path = emit.GENERATED) -> int:
    """Re-derive in memory, check every function converts, print the table.

    Parameters
    ----------
    generated : Path
        The generated/ folder whose staleness is checked.

    Returns
    -------
    int
        The exit code of the module docstring.
    """
    sections = emit.derive_sections()
    emit.build(sections)  # every function converts and reproduces its SymPy expression
    return exit_code(sections, generated)
