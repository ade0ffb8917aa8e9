"""Deforming ground: a stance that recompresses is modelled with more phases, not lost."""
import numpy as np
import pytest

from monopod import ocp
from monopod.cli import parse_terrain
from monopod.ocp.envelope import EnvelopePoint
from monopod.ocp.problem import (
    MAX_RECOMPRESSIONS,
    impact_instance,
    on_compression_branch,
    stride_phases,
)
from monopod.ocp.stride import solve_by_replay
from monopod.params import TABLE4_ROBOT

ROBOT = TABLE4_ROBOT
CLAY = parse_terrain("kg=200000,mu_s=0.6,mu_c=0.5,max_lambda=3")


def test_phases_and_impact_instances():
    phases = stride_phases(False, 1)
    assert phases == ("flight_down", "compression", "unloading_1", "recompression_1",
                      "restitution", "flight_up")
    assert [impact_instance(phases, p) for p in phases[1:5]] == [1, 1, 2, 2]
    assert [on_compression_branch(p) for p in phases[1:5]] == [True, False, True, False]
    with pytest.raises(ValueError, match="recompressions"):
        stride_phases(False, MAX_RECOMPRESSIONS + 1)
    guess = ocp.slip_guess(ROBOT, CLAY, 0.34, 1.0)
    mapped = guess.durations_for(phases)
    assert mapped.sum() == pytest.approx(guess.durations.sum(), rel=1e-12)
    assert mapped[-2] == guess.durations[2]           # the restitution is kept


def test_recompressing_stance_is_modelled_and_resimulates():
    """With one impact instance per stance the optimum's replay recompresses and misses the
    stride (defect 0.17 on the default mesh); modelled with one recompression it does not."""
    s = ocp.solve_stride(ROBOT, CLAY, 0.34, 1.0, objective="effort", guess="crude")
    assert "recompression_1" in s.phases and s.guess_source.endswith("+replay")
    assert s.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    events = s.resimulation_detail["events"]
    assert events["recompression"] == 1 and events["max_compression"] == 2
    # the replay's own craters deepen with the second compression (Eq. (22))
    _, detail = ocp.resimulate(s, ROBOT, CLAY)
    depths = [e.info["y_e"] for e in detail["result"].events if e.kind == "max_compression"]
    assert depths[1] > depths[0] > 0
    assert s.y_e == pytest.approx(depths[1], rel=0.05)
    assert np.all(np.diff(s.t) >= 0)


@pytest.mark.slow
def test_a_stance_without_recompressions_starts_from_the_elastic_stride():
    """On soft deforming ground the elastic stride's replay does not recompress: the replay
    route solves the deforming stance from the elastic stride itself, one impact instance,
    and the stride digs a crater the simulator reproduces."""
    terrain = EnvelopePoint(5e4, 2.0, 0.335).terrain()
    s = solve_by_replay(ocp.StrideProblem(
        ROBOT, terrain, 0.335, 1.3, settings=ocp.OcpSettings(max_iter=150, max_wall_time_s=600.0)))
    assert s.guess_source == "slip+elastic"
    assert not any(p.startswith("recompression") for p in s.phases)
    assert s.resimulation_defect < ocp.OcpSettings().max_resimulation_defect
    assert s.resimulation_detail["events"]["recompression"] == 0
    assert s.y_e > 0                                   # a permanent crater, Eq. (22)
