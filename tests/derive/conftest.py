"""Shared fixtures for the derivation tests: the sections are derived once per session."""
from __future__ import annotations

import pytest

from derive import emit


@pytest.fixture(scope="session")
def all_sections():
    """Every section that generated/ is built from, in the pipeline's order."""
    return emit.derive_sections()


def _section(all_sections, module):
    return all_sections[emit.SECTION_MODULES.index(module)]


@pytest.fixture(scope="session")
def dm_section(all_sections):
    return _section(all_sections, "detailed_model")


@pytest.fixture(scope="session")
def sm_section(all_sections):
    return _section(all_sections, "simple_model")


@pytest.fixture(scope="session")
def terrain_section(all_sections):
    return _section(all_sections, "terrain")


@pytest.fixture(scope="session")
def xmp2_section(all_sections):
    return _section(all_sections, "xmp2")


@pytest.fixture(scope="session")
def mp_section(all_sections):
    return _section(all_sections, "mp")
