"""The co-design reproduction starts once per stride family of its fixed-k sweep
(monopod.reproduce.codesign.family_starts), from the family's least-effort stride."""
import numpy as np
import pandas as pd

from monopod.ocp.problem import PHASES
from monopod.reproduce.codesign import family_starts

THREE = ("flight_down", "compression", "unloading_1", "recompression_1", "unloading_2",
         "recompression_2", "unloading_3", "recompression_3", "restitution", "flight_up")


def test_each_family_of_the_sweep_starts_once_from_its_cheapest_stride(tmp_path):
    rows = pd.DataFrame({"key": ["a", "b", "c", "d", "e"],
                         "robot_k": [4000.0, 12000.0, 19000.0, 24000.0, 30000.0],
                         "optimal_cost": [0.67, 0.43, 0.40, 0.61, np.nan],
                         "success": [True, True, True, True, False]})
    phases = {"a": THREE, "b": THREE, "c": PHASES, "d": PHASES}
    for key, names in phases.items():
        np.savez(tmp_path / f"{key}.npz", phases=np.array(names), in_place=False)
    starts = family_starts(rows, tmp_path)
    assert list(starts) == ["no slip, 0 recompressions", "no slip, 3 recompressions"]
    assert starts["no slip, 0 recompressions"]["k"] == 19000.0
    assert starts["no slip, 3 recompressions"]["k"] == 12000.0
    assert starts["no slip, 3 recompressions"]["file"] == tmp_path / "b.npz"
    assert not any(s["slip"] for s in starts.values())
