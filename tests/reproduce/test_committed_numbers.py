"""The numbers published in reproduction/summary.json are what the code gives today: each
reproduction, run again into a scratch folder, gives its committed summary to 1e-9 relative
(wall-clock times aside; fig12 in test_committed_fig12.py). A change that moves a number
must regenerate its key (`make reproduce FIGS=<key>`) and say why in the commit. The
envelope, the controller maps, the robustness study and the co-design take minutes on the
sweep engine and are left to `make reproduce`."""
import importlib
from pathlib import Path

import pytest

from monopod.reproduce import runner
from tests.helpers.summaries import differences, rerun_differences

ROOT = Path(__file__).resolve().parents[2]
PUBLISHED = ROOT / "reproduction" / "summary.json"
FAST_KEYS = ("fig2", "fig4", "fig6", "fig7", "fig11", "fig13")          # about 1 s each
SLOW_KEYS = ("fig10", "ocp", "ocp_transition", "stability")            # 15-60 s each
OWN_FILE_KEYS = ("fig12",)
"""Rerun in test_committed_fig12.py: the suite's longest test (minutes), in a file of its own
so that the suite's workers (--dist loadfile) run it beside this file, not after it."""
NOT_RERUN = ("envelope", "map_xmp2", "map_xmp2_quick", "map_xmp2_ablation", "robustness",
             "codesign")


def test_every_key_is_rerun_or_named_as_not():
    assert sorted((*FAST_KEYS, *SLOW_KEYS, *OWN_FILE_KEYS, *NOT_RERUN)) == sorted(
        runner.FIGURES)


@pytest.mark.parametrize("key", sorted(runner.FIGURES))
def test_every_reproduction_module_loads_and_runs_into_a_folder(key):
    module = importlib.import_module(runner.FIGURES[key])
    assert callable(module.run) and module.run.__code__.co_varnames[0] == "out_dir"


@pytest.mark.parametrize("key", [*FAST_KEYS,
                                 *(pytest.param(k, marks=pytest.mark.slow) for k in SLOW_KEYS)])
def test_a_reproduction_gives_its_committed_numbers(key, tmp_path):
    found = rerun_differences(key, PUBLISHED, tmp_path)
    assert not found, f"{key} differs from reproduction/summary.json:\n" + "\n".join(found)


def test_the_comparison_sees_a_changed_number_and_skips_timings():
    committed = {"a": [1.0, {"b": 2.0, "wall_s": 3.0}], "c": "x"}
    assert differences(committed, {"a": [1.0, {"b": 2.0, "wall_s": 9.0}], "c": "x"}) == []
    assert differences(committed, {"a": [1.0, {"b": 2.0 + 1e-12, "wall_s": 3.0}], "c": "x"}) == []
    assert differences(committed, {"a": [1.0, {"b": 2.001, "wall_s": 3.0}], "c": "x"}) == [
        ".a[1].b: committed 2.0, fresh 2.001"]
    assert differences(committed, {"a": [1.0], "c": "y"}) == [
        ".a: 2 items committed, 1 fresh", ".c: committed 'x', fresh 'y'"]
