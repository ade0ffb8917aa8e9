"""Fig. 12's published numbers are what the code gives today (as test_committed_numbers.py
checks the other keys): in a file of its own, the suite's longest test (OWN_FILE_KEYS)."""
import pytest

from tests.helpers.summaries import rerun_differences
from tests.reproduce.test_committed_numbers import PUBLISHED


@pytest.mark.slow
def test_fig12_gives_its_committed_numbers(tmp_path):
    found = rerun_differences("fig12", PUBLISHED, tmp_path)
    assert not found, "fig12 differs from reproduction/summary.json:\n" + "\n".join(found)
