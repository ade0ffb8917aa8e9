"""Shared configuration of the test suite.

Tiers (markers declared in pyproject.toml): `make test` runs the fast tier, every test not
marked `slow`; `make test-all` (CI) runs everything. A test is `slow` when it takes seconds:
the full derivation, dask clusters, the fuzzing property, long closed-loop runs, Ctrl-C
timing. The fast tier still imports and exercises every module.
"""
import pytest

# assertions inside the shared helpers report their values as the tests' own do
pytest.register_assert_rewrite("tests.helpers")
