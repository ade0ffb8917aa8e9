"""The pipeline: staleness, determinism, atomic swap on failure, verify's exit codes."""
from __future__ import annotations

import json
import shutil

import pytest
import sympy as sp

from derive import __main__ as derive_command
from derive import emit, verify
from derive.section import DIFFERS, MATCH, Check, FunctionSpec, Section


def test_generated_is_current(all_sections):
    """The committed manifest matches the current derive/ sources and tool versions."""
    assert verify.staleness(all_sections) == []


def test_changed_source_is_detected(all_sections, tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(emit.GENERATED, gen)
    manifest = json.loads((gen / emit.MANIFEST).read_text())
    manifest["sources"]["detailed_model.py"] = "0" * 64
    (gen / emit.MANIFEST).write_text(json.dumps(manifest))
    reasons = verify.staleness(all_sections, gen)
    assert any("detailed_model.py changed" in r for r in reasons)
    assert verify.exit_code(all_sections, gen, out=lambda *_: None) == verify.EXIT_STALE


def test_hand_edited_generated_file_is_detected(all_sections, tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(emit.GENERATED, gen)
    with open(gen / emit.C_SOURCE, "a") as f:
        f.write("/* edited */\n")
    (gen / "dm_terms.casadi").unlink()
    reasons = verify.staleness(all_sections, gen)
    assert f"{emit.C_SOURCE} was modified after `make derive` wrote it" in reasons
    assert "dm_terms.casadi is missing" in reasons


def test_missing_manifest_is_stale(all_sections, tmp_path):
    assert verify.staleness(all_sections, tmp_path) != []


def test_differs_sets_the_differs_bit(all_sections, tmp_path):
    a = sp.Symbol("a")
    bad = Section("bad", checks=[Check("(Z.1)", a, 2 * a, DIFFERS, "deliberately wrong")])
    good = Section("good", checks=[Check("(Z.2)", a, a, MATCH)])
    lines = []
    code = verify.exit_code([bad, good], tmp_path, out=lines.append)
    assert code == verify.EXIT_DIFFERS | verify.EXIT_STALE
    assert any("differs: (Z.1)" in line for line in lines)


@pytest.mark.slow
def test_write_is_deterministic_and_equals_committed(all_sections, tmp_path):
    """Writing generated/ again (another process, another hash seed) gives identical bytes."""
    emit.write(all_sections, tmp_path / "generated")
    new, old = tmp_path / "generated", emit.GENERATED
    assert sorted(p.name for p in new.iterdir()) == sorted(p.name for p in old.iterdir())
    for path in new.iterdir():
        assert path.read_bytes() == (old / path.name).read_bytes(), path.name


def test_failed_derivation_leaves_old_generated_intact(tmp_path):
    target = tmp_path / "generated"
    target.mkdir()
    (target / "marker").write_text("old")
    x, y = sp.symbols("x y")
    broken = Section("broken", functions=[FunctionSpec("broken", [("x", x)], [("out", x * y)],
                                                       "y is no input")])
    with pytest.raises(ValueError, match="symbol y is not among"):
        emit.write([broken], target)
    assert [p.name for p in target.iterdir()] == ["marker"]
    assert [p.name for p in tmp_path.iterdir()] == ["generated"]  # no temporary folder left


def test_numerical_self_check_catches_a_wrong_function():
    x = sp.Symbol("x", positive=True)
    spec = FunctionSpec("f", [("x", x)], [("out", sp.sin(x))], "")
    wrong = emit.to_casadi(FunctionSpec("f", [("x", x)], [("out", sp.cos(x))], ""))
    with pytest.raises(ArithmeticError):
        emit.check_numerically(spec, wrong)


def test_converter_handles_piecewise_max_atan2_and_powers():

    x, y, n = sp.Symbol("x", real=True), sp.Symbol("y", real=True), sp.Symbol("n", positive=True)
    exprs = [sp.Piecewise((x**2, x > 0), (-x, True)), sp.Max(x, y, 0), sp.atan2(y, x),
             sp.Abs(x) ** n, sp.sqrt(x**2 + 1) ** -1, sp.Rational(3, 2) * sp.pi]
    spec = FunctionSpec("g", [("x", x), ("y", y), ("n", n)],
                        [(f"o{i}", e) for i, e in enumerate(exprs)], "")
    f = emit.to_casadi(spec)
    emit.check_numerically(spec, f, points=20)
    assert float(f(-0.5, 0.2, 1.5)[0]) == 0.5


@pytest.mark.slow
def test_verify_command_exits_zero_on_current_tree(all_sections, monkeypatch, capsys):
    """`python -m derive verify` through its main(), on the session's derivation instead of
    a second one (derive_sections is the only step replaced: the conversion checks, the
    table, the staleness verdict and the exit code are the command's own)."""
    monkeypatch.setattr(emit, "derive_sections", lambda: all_sections)
    assert derive_command.main(["verify"]) == 0
    out = capsys.readouterr().out
    assert "(A.1) H[1,1]" in out and "generated/ is current." in out
    legible = [r for r in verify.table_rows(all_sections) if r[3] in (MATCH, DIFFERS)]
    assert len(legible) >= 48      # Appendices A and B, and (5) with its generalisation
    assert f"{len(legible)} match, 0 differ" in out
    assert out.rstrip().endswith("exit code 0 (0 ok, 1 an item differs from the paper, 2 "
                                 "generated/ stale, 3 both)")

