"""Shared configuration of the test suite.

Tiers (markers declared in pyproject.toml): `make test` runs the fast tier, every test not
marked `slow`; `make test-all` (CI) runs everything. A test is `slow` when it takes more
than a few seconds and what it checks is also touched, more cheaply, by a fast test of the
same module; nothing is checked only in a tier that CI skips.
"""
import pytest

# assertions inside the shared helpers report their values as the tests' own do
pytest.register_assert_rewrite("tests.helpers")
