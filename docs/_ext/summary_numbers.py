"""The numbers a guide page quotes, read from reproduction/summary.json at build time.

``{summary}`fig10.terrains.soft.apex_error_m:.1e``` (MyST) or
``:summary:`fig10.terrains.soft.apex_error_m:.1e``` (reST) renders the value at that
dotted path with the format after the colon (Python's format mini-language; none: as
stored); ``path*1000:.2f`` scales it first (metres to millimetres, a fraction to %). A path that summary.json does not have is a build error, so a page cannot quote
a number that the reproduction no longer writes.
"""
from __future__ import annotations

import json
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
