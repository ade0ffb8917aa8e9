"""`xmp2_stride` does what its docstring says: where x-MP-II falls after a complete stride
it returns that stride marked (status, verdict), it does not raise; the example compares
costs only with a comparable stride."""
import ast
from pathlib import Path

from monopod import ocp
from monopod.params import SOFT, TABLE4_ROBOT

ROOT = Path(__file__).resolve().parents[2]


def test_a_stride_before_a_fall_is_returned_marked_as_documented():
    fallen = ocp.xmp2_stride(TABLE4_ROBOT, SOFT, 0.35, 0.3)  # falls after about a second
    assert fallen.status.startswith("fell at t = ")
    assert fallen.verdict(0.35, 0.3) == "fell"
    doc = " ".join(ocp.xmp2_stride.__doc__.split())
    assert "returned whether or not x-MP-II held the set point" in doc
    assert "'fell at t = ...'" in doc and 'verdict(h_des, xdot_des) == "comparable"' in doc


def test_the_example_prints_a_ratio_only_for_a_comparable_stride():
    tree = ast.parse((ROOT / "examples" / "optimal_stride.py").read_text())
    guarded = [node for node in ast.walk(tree) if isinstance(node, ast.If)
               and "verdict" in ast.unparse(node.test)]
    assert guarded and "ratio" in ast.unparse(guarded[0].body)
    outside = [ast.unparse(n) for n in tree.body if not isinstance(n, ast.If)]
    assert not any("ratio" in text for text in outside)
