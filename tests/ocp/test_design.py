"""Co-design: robot parameters as decision variables of the stride OCP (monopod.ocp.design)."""
import math

import numpy as np
import pytest

from monopod import ocp
from monopod.ocp.design import normalise_design, parse_design
from monopod.ocp.envelope import cost_of_transport
from monopod.ocp.problem import StrideProblem
from monopod.ocp.transcription import collocation_nlp, load_functions
from monopod.params import STIFF, TABLE4_ROBOT
from tests.helpers.hostile import refused

H_DES, SPEED = 0.32, 0.8   # Fig. 10's set point on stiff ground


@pytest.mark.parametrize("design, name", [
    ({"tau_max": (1, 5)}, "tau_max"), ({"g": (9, 10)}, "g"), ({"spring": (1, 2)}, "spring"),
    ({"k": (5000, 2000)}, "design k"), ({"k": (0, 2000)}, "design k"),
    ({"b_l": (-1, 2)}, "design b_l"), ({"k": (1, math.inf)}, "design k"),
    ({"k": 2000}, "design k"), ({"k": (1, 2, 3)}, "design k"), ({"L": (0.2, 0.4)}, "L"),
])
def test_bad_designs_name_the_parameter(design, name):
    with pytest.raises(ValueError, match=name):
        StrideProblem(TABLE4_ROBOT, STIFF, H_DES, SPEED, design=design)


def test_bad_objectives_and_regularisation_name_the_parameter():
    with pytest.raises(ValueError, match="design_regularization"):
        StrideProblem(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"k": (1e3, 2e4)},
                      design_regularization=-1.0)
    with pytest.raises(ValueError, match="xdot_des"):
        StrideProblem(TABLE4_ROBOT, STIFF, H_DES, 0.0, objective="effort_per_m")
    with pytest.raises(ValueError, match="design"):
        parse_design("k=2000")
    with pytest.raises(ValueError, match="numbers"):
        parse_design("k=a:b")
    assert parse_design("k=2000:20000") == ("k", (2000.0, 20000.0))
    assert normalise_design({"b_l": (0, 4), "k": (1, 2)}) == (("k", 1.0, 2.0), ("b_l", 0.0, 4.0))


@pytest.mark.parametrize("design", ["q=1:2", "k=5:1", "k=1:", "tau_max=1:5", "k=-1:3"])
def test_the_cli_refuses_a_bad_design_with_exit_2(design, capsys):
    assert "design" in refused(["optimize", "--design", design], capsys)


def test_without_a_design_the_nlp_has_no_design_variables():
    plain = StrideProblem(TABLE4_ROBOT, STIFF, H_DES, SPEED)
    designed = StrideProblem(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"k": (1e3, 4e4)})
    functions = load_functions()
    assert collocation_nlp(plain, functions).design is None
    extra = collocation_nlp(designed, functions).opti.nx - collocation_nlp(plain, functions).opti.nx
    assert extra == 1


@pytest.fixture(scope="module")
def spring_design():
    """The stiff ground's stride with the leg spring free in (6 kN/m, 30 kN/m), from three
    starts (the effort has more than one local minimum in k there)."""
    return ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"k": (6000.0, 30000.0)},
                            design_starts=3)


@pytest.mark.slow
def test_a_fixed_k_grid_brackets_the_co_designed_spring(spring_design):
    ks = np.array([6000.0, 9000.0, 13500.0, 20000.0, 30000.0])
    efforts = np.array([ocp.solve_stride(TABLE4_ROBOT.with_(k=k), STIFF, H_DES, SPEED).effort
                        for k in ks])
    best = int(np.argmin(efforts))
    assert ks[max(best - 1, 0)] <= spring_design.robot.k <= ks[min(best + 1, len(ks) - 1)]
    assert spring_design.effort <= efforts.min() * 1.01
    assert spring_design.on_bounds() == {}


@pytest.mark.slow
def test_the_stride_carries_its_robot_and_replays_with_it(spring_design):
    robot = spring_design.robot
    assert robot.k != TABLE4_ROBOT.k and robot.b_l == TABLE4_ROBOT.b_l
    assert robot.tau_max == TABLE4_ROBOT.tau_max
    assert spring_design.resimulation_defect <= ocp.OcpSettings().max_resimulation_defect
    nominal_defect, _ = ocp.resimulate(spring_design, TABLE4_ROBOT, STIFF)
    assert nominal_defect > 10 * spring_design.resimulation_defect


@pytest.mark.slow
def test_damping_free_sits_on_its_lower_bound_and_says_so():
    stride = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED,
                              design={"k": (6000.0, 30000.0), "b_l": (0.0, 40.0)})
    assert stride.on_bounds() == {"b_l": "lower"}
    assert stride.robot.b_l == 0.0


@pytest.mark.slow
def test_one_start_can_end_in_a_worse_local_minimum(spring_design):
    single = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"k": (6000.0, 30000.0)})
    assert single.effort >= spring_design.effort


@pytest.mark.slow
def test_regularisation_pulls_the_design_towards_the_nominal_robot(spring_design):
    pulled = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"k": (6000.0, 30000.0)},
                              design_regularization=100.0, design_starts=3)
    assert abs(pulled.robot.k - TABLE4_ROBOT.k) < abs(spring_design.robot.k - TABLE4_ROBOT.k)
    assert pulled.effort >= spring_design.effort


@pytest.mark.slow
def test_leg_inertia_follows_the_leg_mass():
    stride = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, design={"m_l": (0.3, 0.8)})
    r = stride.robot
    assert r.I_l == pytest.approx(TABLE4_ROBOT.I_l * r.m_l / TABLE4_ROBOT.m_l, rel=1e-12)
    assert stride.resimulation_defect <= ocp.OcpSettings().max_resimulation_defect


@pytest.mark.slow
def test_per_metre_objectives_are_what_they_say():
    per_m = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, objective="effort_per_m")
    assert per_m.cost == pytest.approx(per_m.effort / per_m.stride_length, rel=1e-12)
    cot = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, objective="cost_of_transport")
    assert cot.cost == pytest.approx(cost_of_transport(cot, TABLE4_ROBOT), rel=1e-12)
    # the mean speed fixes the stride's period × speed = length; the per-metre optimum
    # trades a longer stride against its effort, so it is no worse per metre than the
    # per-stride optimum
    effort = ocp.solve_stride(TABLE4_ROBOT, STIFF, H_DES, SPEED, objective="effort")
    assert per_m.effort_per_m <= effort.effort_per_m * (1 + 1e-6)


def test_strides_fall_into_the_families_the_transcription_tells_apart():
    from monopod.ocp.design import best_per_family, stride_family
    from monopod.ocp.problem import PHASES, SLIP_PHASES

    three = ("flight_down", "compression", *(f"{kind}_{i}" for i in (1, 2, 3)
                                             for kind in ("unloading", "recompression")),
             "restitution", "flight_up")
    assert stride_family(PHASES) == "no slip, 0 recompressions"
    assert stride_family(three) == "no slip, 3 recompressions"
    assert stride_family(SLIP_PHASES) == "slip"
    assert stride_family(PHASES, in_place=True) == "in place"
    # the cheapest of each family, families by that cost
    best = best_per_family([("a", 2.0, "a2"), ("b", 1.5, "b1"), ("a", 1.0, "a1"),
                            ("b", 3.0, "b3")])
    assert best == {"a": "a1", "b": "b1"} and list(best) == ["a", "b"]
