"""Symbolic equalities with the printed paper: Appendix A, (1)–(4), (18), (22).

Each check compares the paper's printed formula (derive/paper.py) with the derivation by
simplify(printed − derived) == 0; here the same equality is re-asserted independently.
"""
from __future__ import annotations

import pytest
import sympy as sp

from derive.section import DIFFERS, MATCH, compare


def _assert_all_match(section, prefix):
    checks = [c for c in section.checks if c.item.startswith(prefix)]
    assert checks, f"no checks labelled {prefix}"
    for c in checks:
        assert c.status == MATCH, f"{c.item}: printed {c.printed} vs derived {c.derived} ({c.note})"
        assert sp.simplify(sp.expand(c.printed - c.derived)) == 0, c.item
    return checks


def test_appendix_a_every_entry_matches(dm_section):
    assert len(_assert_all_match(dm_section, "(A.1)")) == 16
    assert len(_assert_all_match(dm_section, "(A.2)")) == 4
    assert len(_assert_all_match(dm_section, "(A.3)")) == 4


@pytest.mark.parametrize("label", ["(1)", "(2)", "(3)", "(4)"])
def test_simple_model_equations_match(sm_section, label):
    _assert_all_match(sm_section, label)


def test_residual_depth_22_follows_from_21(terrain_section):
    _assert_all_match(terrain_section, "(22)")
    _assert_all_match(terrain_section, "(18)")


def test_a_wrong_printed_entry_is_reported_as_differs():
    """compare() flags a difference (guards against a check that always says match)."""

    a, b = sp.symbols("a b", positive=True)
    assert compare("x", a + b, a + 2 * b).status == DIFFERS
    assert compare("x", sp.sin(a) ** 2 + sp.cos(a) ** 2, sp.S.One).status == MATCH
