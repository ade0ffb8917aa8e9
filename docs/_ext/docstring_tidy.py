"""The docstrings and help texts are written to be read as plain text (`help()`, an
editor, `--help`): lists start right after their paragraph, |x| is an absolute value and an
indented block may follow a paragraph line directly. These functions let
reStructuredText read them as written, without changing them in the code.
"""
from __future__ import annotations

import argparse
import re

_LITERAL = re.compile(r"(``.*?``)")
_BULLET = re.compile(r"[-*•] \S")


def _escape_bars(line: str) -> str:
    """|x| (an absolute value) is not a substitution: escape the bars outside literals."""
    stripped = line.strip()
    if (stripped.startswith("|") and stripped.endswith("|")) or stripped.startswith(
            ("+-", "+=", ">>>")):
        return line             # a table row or a doctest
    parts = _LITERAL.split(line)
    return "".join(part if part.startswith("``") else re.sub(r"(?<!\\)\|", r"\\|", part)
                   for part in parts)


def tidy_docstring(lines: list[str], *, module: bool) -> list[str]:
    """The docstring's lines with the blank lines reStructuredText needs around lists and
    indented blocks, and bars escaped."""
    out: list[str] = []
    list_indent = None          # the indent of the list being read, None outside a list
    block_indent = None         # the indent of the paragraph an indented block follows
    previous = ""
    for raw in lines:
        line = _escape_bars(raw)
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        previous_indent = len(previous) - len(previous.lstrip())
        if block_indent is not None and stripped and indent <= block_indent:
            out.append("")
            block_indent = None
        if _BULLET.match(stripped) and block_indent is None:
            if previous.strip() and list_indent is None:
                out.append("")
            list_indent = indent if list_indent is None else min(list_indent, indent)
        elif list_indent is not None and stripped and indent <= list_indent:
            out.append("")
            list_indent = None
        elif (module and list_indent is None and block_indent is None and stripped
              and previous.strip() and indent > previous_indent):
            if out[-1].endswith(":") and not out[-1].endswith("::"):
                out[-1] += ":"
            out.append("")
            block_indent = previous_indent
        out.append(line)
        previous = line
    return out




def _tidy_text(text: str | None, *, module: bool) -> str | None:
    if not text or text is argparse.SUPPRESS:
        return text
    return "\n".join(tidy_docstring(text.splitlines(), module=module))


def tidy_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with every description, epilog and help text tidied (in place)."""
    parser.description = _tidy_text(parser.description, module=True)
    parser.epilog = _tidy_text(parser.epilog, module=True)
    for action in parser._actions:
        action.help = _tidy_text(action.help, module=False)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _tidy_text(choice.help, module=False)
            for sub in dict.fromkeys(action.choices.values()):
                tidy_parser(sub)
    return parser


def monopod_parser() -> argparse.ArgumentParser:
    """The `monopod` command's parser, `monopod.cli.build_parser()`, tidied for the CLI
    reference page."""
    from monopod.cli import build_parser
    return tidy_parser(build_parser())
