"""Shared fixtures for the derivation tests: the sections are derived once per session."""
from __future__ import annotations

import pytest

from derive import detailed_model, emit, simple_model, terrain


@pytest.fixture(scope="session")
def dm_section():
    return detailed_model.derive()


@pytest.fixture(scope="session")
def sm_section():
    return simple_model.derive()


@pytest.fixture(scope="session")
def terrain_section():
    return terrain.derive()


@pytest.fixture(scope="session")
def all_sections():
    """Every section that generated/ is built from, in the pipeline's order."""
    return emit.derive_sections()
