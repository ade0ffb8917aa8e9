"""Comparing summary.json entries: every number to a relative tolerance, timings skipped."""
from __future__ import annotations

import importlib
import json
import math
import shutil
from pathlib import Path

TIMING_KEYS = frozenset({"time_s", "search_s", "wall_s", "solve_time_s"})
"""Keys of summary.json that hold wall-clock times (s): they vary from run to run."""


def differences(committed, fresh, rel: float = 1e-9, path: str = "") -> list[str]:
    """Where `fresh` differs from `committed` (nested dicts and lists of JSON values):
    numbers beyond `rel` relative, other values unequal, keys or items missing."""
    if isinstance(committed, dict) and isinstance(fresh, dict):
        found = []
        for key in sorted(set(committed) | set(fresh)):
            if key in TIMING_KEYS:
                continue
            if key not in committed or key not in fresh:
                found.append(f"{path}.{key}: only in {'fresh' if key in fresh else 'committed'}")
            else:
                found += differences(committed[key], fresh[key], rel, f"{path}.{key}")
        return found
    if isinstance(committed, list) and isinstance(fresh, list):
        if len(committed) != len(fresh):
            return [f"{path}: {len(committed)} items committed, {len(fresh)} fresh"]
        return [d for k, (a, b) in enumerate(zip(committed, fresh, strict=True))
                for d in differences(a, b, rel, f"{path}[{k}]")]
    numbers = (int, float)
    if (isinstance(committed, numbers) and isinstance(fresh, numbers)
            and not isinstance(committed, bool) and not isinstance(fresh, bool)):
        same = (committed == fresh or (math.isnan(committed) and math.isnan(fresh))
                or abs(committed - fresh) <= rel * max(abs(committed), abs(fresh)))
        return [] if same else [f"{path}: committed {committed!r}, fresh {fresh!r}"]
    return [] if committed == fresh else [f"{path}: committed {committed!r}, fresh {fresh!r}"]


def rerun_differences(key: str, published: Path, out_dir: Path) -> list[str]:
    """Run reproduction `key` into out_dir (beside a copy of the published summary.json: a
    key may read another's entry, as stability reads ocp's optimum) and list where its
    summary differs from the published one (differences)."""
    from monopod.reproduce import runner

    committed = json.loads(published.read_text())[key]
    shutil.copy(published, out_dir / "summary.json")
    result = importlib.import_module(runner.FIGURES[key]).run(out_dir)
    fresh = json.loads(json.dumps(result.summary))   # as the runner writes it
    return differences(committed, fresh)
