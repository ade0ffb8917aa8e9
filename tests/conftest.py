"""Shared configuration of the test suite.

Tiers (markers declared in pyproject.toml): `make test` runs the fast tier, every test not
marked `slow`; `make test-all` (CI) runs everything. A test is `slow` when it takes seconds:
the full derivation, dask clusters, the fuzzing property, long closed-loop runs, Ctrl-C
timing. The fast tier still imports and exercises every module.
"""
import pytest

# assertions inside the shared helpers report their values as the tests' own do
pytest.register_assert_rewrite("tests.helpers")

LONGEST_FIRST = ("tests/reproduce/test_committed_fig12.py",)
"""The suite's longest file (minutes, `pytest --durations`), collected first: the workers of
`make test-all` (-n 2 --dist loadfile) take whole files in collection order, so it runs on
one worker while the other takes the rest, instead of starting half-way and running on alone
at the end."""


def pytest_collection_modifyitems(session, config, items):
    first = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: first.get(item.nodeid.split("::")[0], len(first)))
