"""The numbers a guide page quotes, read from reproduction/summary.json at build time.

``{summary}`fig10.xmp2.soft.apex_error_m:.1e``` (MyST) or
``:summary:`fig10.xmp2.soft.apex_error_m:.1e``` (reST) renders the value at that
dotted path with the format after the colon (Python's format mini-language; none: as
stored); ``path*1000:.2f`` scales it first (metres to millimetres, a fraction to %).
A path that summary.json does not have is a build error, so a page cannot quote a number
that the reproduction no longer writes.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

from docutils import nodes
from sphinx.util import logging

SUMMARY = Path(__file__).resolve().parents[2] / "reproduction" / "summary.json"
LOGGER = logging.getLogger(__name__)


def summary_value(path: str, summary: dict | None = None):
    """The value at a dotted `path` of summary.json (list items by their index)."""
    node = json.loads(SUMMARY.read_text()) if summary is None else summary
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def render(spec: str, summary: dict | None = None) -> str:
    """The text a role `spec` ("path" or "path:format") renders."""
    path, _, fmt = spec.partition(":")
    path, _, factor = path.partition("*")
    value = summary_value(path.strip(), summary)
    if factor:
        value = value * float(factor)
    return format(value, fmt) if fmt else str(value)


def summary_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    """The ``summary`` role: a number from summary.json, in place."""
    try:
        rendered = render(text, inliner.document.settings.env.app.summary)
    except (KeyError, IndexError, ValueError, TypeError) as err:
        message = inliner.reporter.error(
            f"summary.json has no value {text!r} ({type(err).__name__}: {err})", line=lineno)
        return [inliner.problematic(rawtext, rawtext, message)], [message]
    return [nodes.Text(rendered)], []


def setup(app):
    """Register the role; summary.json is read once per build."""
    app.summary = json.loads(SUMMARY.read_text())
    app.add_role("summary", summary_role)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


HEADLINES = (
    ("x-MP-II exactly per Table 2 (`xmp2`), Fig. 10's soft ground: apex error, mean-speed "
     "error", "{fig10.xmp2.soft.apex_error_m*1000:.1f} mm, "
     "{fig10.xmp2.soft.speed_error_mps:.3f} m/s", "fig10.xmp2.soft"),
    ("the same with the full energies (43), (44) (`xmp2_full`)",
     "{fig10.xmp2_full_energy.soft.apex_error_m*1000:.1f} mm, "
     "{fig10.xmp2_full_energy.soft.speed_error_mps:.3f} m/s", "fig10.xmp2_full_energy.soft"),
    ("the project's `xmp2_robust` (the default)",
     "{fig10.xmp2_robust.soft.apex_error_m*1000:.2f} mm, "
     "{fig10.xmp2_robust.soft.speed_error_mps:.4f} m/s", "fig10.xmp2_robust.soft"),
    ("the map (`map_xmp2`): falls / acceptances of {map_xmp2.xmp2.points} points, "
     "`xmp2`, `xmp2_full`, `xmp2_robust`",
     "{map_xmp2.xmp2.fell} / {map_xmp2.xmp2.accepted}, "
     "{map_xmp2.xmp2_full.fell} / {map_xmp2.xmp2_full.accepted}, "
     "{map_xmp2.xmp2_robust.fell} / {map_xmp2.xmp2_robust.accepted}", "map_xmp2.<controller>"),
    ("held gaits at a set point with no stride in the feasibility envelope",
     "{envelope.held_outside}", "envelope.held_outside"),
    ("Fig. 6 drop: recompressions (paper {fig6.paper_recompressions}), residual depth "
     "(paper {fig6.paper_residual_depth_m*1000:.2f} mm)",
     "{fig6.recompressions}, {fig6.residual_depth_m*1000:.2f} mm", "fig6"),
    ("effort ∫τ² dt of x-MP-II's steady stride over the optimal stride's, soft ground",
     "{ocp.soft.effort.ratio:.2f}", "ocp.soft.effort.ratio"),
    ("largest Floquet multiplier \\|μ\\| on soft ground, `xmp2` / `xmp2_robust`",
     "{stability.xmp2.soft.max_abs_multiplier:.2f} / "
     "{stability.xmp2_robust.soft.max_abs_multiplier:.2f}", "stability.<controller>.soft"),
)
"""The README's headline results: what, the values (role specs in braces), the key."""


def fill(template: str, summary: dict | None = None) -> str:
    """`template` with every {spec} replaced by its value from summary.json."""
    summary = json.loads(SUMMARY.read_text()) if summary is None else summary
    return re.sub(r"\{([^{}]+)\}", lambda m: render(m.group(1), summary), template)


def headline_table(summary: dict | None = None) -> str:
    """The README's table of headline results, made from summary.json (a test keeps the
    README equal to it)."""
    summary = json.loads(SUMMARY.read_text()) if summary is None else summary
    rows = ["| result | ours | summary.json |", "|---|---|---|"]
    rows += [f"| {fill(what, summary)} | {fill(values, summary)} | `{key}` |"
             for what, values, key in HEADLINES]
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(headline_table(), end="")
