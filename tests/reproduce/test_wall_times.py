"""The wall-time record a reproduction reads (reproduce.runner.wall_times)."""
from __future__ import annotations

import json

from monopod.reproduce.runner import WALL_TIMES, wall_times


def test_the_record_is_named_with_every_run_of_the_key(tmp_path):
    record = {"date": "2026-12-24", "load": "3.1", "workers": 2,
              "runs": [{"label": "before", "commit": "abc1234", "integrator": "idas",
                        "map_xmp2": {"wall_s": 133.5}, "robustness": {"wall_s": 92.1}},
                       {"label": "after", "commit": "def5678", "integrator": "cvodes",
                        "map_xmp2": {"wall_s": 101.0}}]}
    (tmp_path / WALL_TIMES).write_text(json.dumps(record))
    text = wall_times("map_xmp2", tmp_path)
    assert "before (commit abc1234, idas) 133.5 s" in text
    assert "after (commit def5678, cvodes) 101 s" in text
    assert "load average 3.1" in text and "2 worker processes" in text
    assert "def5678" not in wall_times("robustness", tmp_path)
    assert wall_times("fig4", tmp_path) == ""


def test_no_record_no_sentence(tmp_path):
    assert wall_times("map_xmp2", tmp_path) == ""
