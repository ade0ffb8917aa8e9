"""monopod.functions: compiled cache keyed by the manifest, fallback without a compiler,
rebuild of a corrupt cache, parameter names, errors.

The cache mechanics are exercised on a tiny generated/ folder written by derive.emit (one
small function) so that each rebuild costs a fraction of a second; the real generated/ is
used for the contract (names, Jacobians, fallback).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import warnings

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derive import emit
from derive.section import FunctionSpec, Section
from monopod import functions
from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.pd import FixedPDController
from monopod.params import FIG4_GROUND, TABLE4_ROBOT

Q, QD = [0.28, 0.1, 0.0, 0.01], [0.1, -0.3, 0.5, 0.2]
P = [4.0, 0.5, 0.00325, 0.3, 12000.0, 3.0, 0.2, 9.81]


@pytest.fixture(autouse=True)
def _forget_loaded_functions():
    functions.reset()
    yield
    functions.reset()


@pytest.fixture(scope="module")
def tiny_generated(tmp_path_factory):
    """A generated/ folder with one function spring(x, p) = p[0] x² / 2."""
    x = sp.Symbol("x", real=True)
    p = sp.Matrix([sp.Symbol("k", positive=True)])
    spec = FunctionSpec("spring", [("x", x), ("p", p)], [("energy", p[0] * x**2 / 2)], "test",
                        {"p": ["k"]})
    target = tmp_path_factory.mktemp("tiny") / "generated"
    emit.write([Section("tiny", functions=[spec])], target)
    return target


@pytest.fixture
def tiny(tiny_generated, tmp_path, monkeypatch):
    """Use the tiny generated/ with an empty cache of its own; returns the cache folder."""
    monkeypatch.setenv("MONOPOD_GENERATED", str(tiny_generated))
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _in_fresh_process(cache, generated) -> tuple[str, float, int]:
    """(backend, spring(3, [2]), library size) from a new interpreter: a library that is
    already dlopen-ed in this process would be reused by the loader, hiding corruption."""
    code = ("import monopod.functions as f; e = float(f.load('spring')(3.0, [2.0])); "
            "print(f.backend(), e, f.library_path().stat().st_size)")
    env = dict(os.environ, MONOPOD_CACHE=str(cache), MONOPOD_GENERATED=str(generated))
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    backend, energy, size = run.stdout.split()
    return backend, float(energy), int(size)


def _replace_library(library, data: bytes) -> None:
    """Overwrite through a new file (never in place: the library may be mapped)."""
    tmp = library.with_suffix(".tmp")
    tmp.write_bytes(data)
    tmp.replace(library)


def test_compiles_into_cache_keyed_by_manifest_hash(tiny):
    with warnings.catch_warnings():
        warnings.simplefilter("error", functions.CompilerFallbackWarning)
        f = functions.load("spring")
    assert functions.backend() == "compiled" and f.class_name() == "External"
    assert functions.library_path().parent == tiny / functions.manifest_hash()[:16]
    assert float(f(3.0, [2.0])) == 9.0


def test_corrupt_cached_library_is_rebuilt(tiny, tiny_generated):
    library = functions.library_path()
    good_size = library.stat().st_size
    _replace_library(library, b"not a shared library")
    assert _in_fresh_process(tiny, tiny_generated) == ("compiled", 9.0, good_size)


def test_truncated_library_is_rebuilt_without_loading_it(tiny, tiny_generated):
    """The stamp (sha256 of the built library) catches a truncated file before dlopen,
    which could otherwise crash the process."""
    library = functions.library_path()
    good_size = library.stat().st_size
    _replace_library(library, library.read_bytes()[: good_size // 3])
    assert _in_fresh_process(tiny, tiny_generated) == ("compiled", 9.0, good_size)


def test_missing_stamp_triggers_rebuild(tiny, tiny_generated):
    library = functions.library_path()
    (library.parent / "library.sha256").unlink()
    assert _in_fresh_process(tiny, tiny_generated)[0] == "compiled"
    assert (library.parent / "library.sha256").exists()


def test_new_generated_gets_a_new_cache_folder(tiny, tiny_generated, tmp_path, monkeypatch):
    first = functions.library_path().parent
    other = tmp_path / "other"
    x = sp.Symbol("x", real=True)
    k = sp.Matrix([sp.Symbol("k")])
    emit.write([Section("t", functions=[FunctionSpec("spring", [("x", x), ("p", k)],
                                                     [("energy", x**2)], "changed")])], other)
    monkeypatch.setenv("MONOPOD_GENERATED", str(other))
    assert functions.library_path().parent != first
    assert float(functions.load("spring")(3.0, [2.0])) == 9.0  # the new function, x²


def test_falls_back_to_serialized_with_a_warning_without_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(functions.CompilerFallbackWarning, match="serialized") as record:
        f = functions.load("dm_terms")
        functions.load("sm_stance")
    assert len(record) == 1  # one warning, not one per function
    assert "\n" not in str(record[0].message)
    assert functions.backend() == "serialized"
    assert f.class_name() != "External"
    serialized = functions.load_serialized("dm_terms")
    assert np.allclose(f(Q, QD, P)[0].full(), serialized(Q, QD, P)[0].full())


def test_compiled_dm_functions_and_jacobian_equal_serialized():
    f, s = functions.load("dm_residual"), functions.load_serialized("dm_residual")
    assert f.name_in() == ["q", "qdot", "qddot", "tau", "F_t", "F_g", "params"]
    assert f.name_out() == ["res"]
    jc, js = f.jacobian(), s.jacobian()
    assert jc.class_name() == "External"  # jac_dm_residual from the library, not finite differences
    args = [Q, QD, [1, 2, 3, 4], 0.5, -2.0, 30.0, P, 0]
    for a, b in zip(jc.call(args), js.call(args), strict=True):
        assert np.allclose(a.full(), b.full(), rtol=1e-13, atol=1e-13)
    terms = functions.load("dm_terms")
    assert terms.name_in() == ["q", "qdot", "params"] and terms.name_out() == ["H", "V"]
    for a, b in zip(terms(Q, QD, P), functions.load_serialized("dm_terms")(Q, QD, P), strict=True):
        assert np.allclose(a.full(), b.full(), rtol=1e-14, atol=0)


def test_param_names_and_errors():
    """The manifest's param_names is the ordered list of the one parameter vector,
    param_input names that input, and it is an input of the function with that many rows."""
    assert functions.param_names("dm_terms") == ["M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g"]
    assert functions.param_names("sm_stance") == ["m_b", "L", "k", "b", "g"]
    assert functions.param_names("viscoplastic_force") == ["k_g", "b_g", "n"]
    assert functions.param_input("dm_terms") == "params"
    assert functions.param_input("viscoplastic_force") == "terrain"
    for name, entry in functions.manifest()["functions"].items():
        if "param_names" not in entry:
            assert "param_input" not in entry
            continue
        assert isinstance(entry["param_names"], list)
        shapes = {io["name"]: io["shape"] for io in entry["inputs"]}
        assert shapes[entry["param_input"]] == [len(entry["param_names"]), 1], name
    with pytest.raises(ValueError, match="not a generated function"):
        functions.load("no_such_function")
    with pytest.raises(ValueError, match="takes no parameter vector"):
        functions.param_names("xmp2_touchdown_angle")


def test_missing_manifest_is_reported(tmp_path, monkeypatch):
    monkeypatch.setenv("MONOPOD_GENERATED", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="make derive"):
        functions.load("dm_terms")


def test_runtime_does_not_import_sympy():
    code = ("import sys, monopod.functions as f; f.load('dm_terms'); "
            "sys.exit(1 if 'sympy' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code], timeout=120).returncode == 0


def _probe_functions():
    x = ca.SX.sym("x", 2)
    f = ca.Function("probe_f", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[0] ** 3)])
    return [f, f.map(3)]


def test_runtime_functions_compile_once_into_the_cache_and_equal_the_sx_ones(tmp_path,
                                                                           monkeypatch):
    """functions.compiled: the simulator's guards and signals as compiled C, the library in
    $MONOPOD_CACHE/runtime/<sha256 of the C source>/, built once, values as on the SX VM."""
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    sx = _probe_functions()
    ext = functions.compiled(sx, "probe")
    assert [e.class_name() for e in ext] == ["External", "External"]
    (library,) = (tmp_path / "cache" / "runtime").glob("*/libprobe.so")
    built = library.stat().st_mtime_ns
    x = np.array([0.3, -1.7])
    assert np.allclose(ext[0](x).full(), sx[0](x).full(), rtol=1e-15, atol=0)
    X = np.random.default_rng(0).normal(size=(2, 3))
    assert np.allclose(ext[1](X).full(), sx[1](X).full(), rtol=1e-15, atol=0)
    functions.reset()
    functions.compiled(_probe_functions(), "probe")
    assert library.stat().st_mtime_ns == built          # loaded, not rebuilt


def test_runtime_functions_fall_back_to_sx_with_a_warning_without_compiler(tmp_path,
                                                                         monkeypatch):
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    sx = _probe_functions()
    with pytest.warns(functions.CompilerFallbackWarning, match="SX virtual machine") as record:
        got = functions.compiled(sx, "probe")
        again = functions.compiled(sx, "probe")
        other = functions.compiled(sx[:1], "probe_other")
    assert got == sx and again == sx and other == sx[:1]
    assert len(record) == 1 and "\n" not in str(record[0].message)


def test_a_simulation_without_compiler_warns_once_and_runs(tmp_path, monkeypatch):
    """No compiler: the generated library and the simulator's runtime functions both fall
    back (serialized Functions, SX virtual machine) under a single one-line warning, and the
    run gives the same touchdown as with the compiler."""

    def run():
        S.clear_structure_cache()
        ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
        return S.simulate(TABLE4_ROBOT, FIG4_GROUND.with_(fixed_lambda=None),
                          FixedPDController(gamma_td=0.06), ini, 0.15, Targets(0.33, 0.8))

    with_cc = run().event_times("touchdown")
    functions.reset()
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(functions.CompilerFallbackWarning) as record:
        without = run().event_times("touchdown")
    S.clear_structure_cache()
    assert len(record) == 1 and "\n" not in str(record[0].message)
    assert len(with_cc) == len(without) == 1
    assert abs(with_cc[0] - without[0]) < 1e-9


def test_a_stamped_runtime_library_that_does_not_load_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    functions.compiled(_probe_functions(), "probe")
    (library,) = (tmp_path / "cache" / "runtime").glob("*/libprobe.so")
    library.write_bytes(b"not a shared library")
    stamp = library.with_suffix(".sha256")
    # the stamp matches the garbage
    stamp.write_text(hashlib.sha256(library.read_bytes()).hexdigest() + "\n")
    functions.reset()
    ext = functions.compiled(_probe_functions(), "probe")
    assert ext[0].class_name() == "External"
    assert np.allclose(ext[0]([0.3, -1.7]).full(), _probe_functions()[0]([0.3, -1.7]).full())
    assert library.read_bytes()[:4] == b"\x7fELF"


# --- a corrupt cache heals itself -------------------------------------------------------
def test_truncated_library_with_a_matching_stamp_is_rebuilt(tiny, tiny_generated):
    """dlopen of a truncated ELF library crashes with SIGBUS: the library is checked to be
    whole before it is loaded, whatever its stamp says (in a fresh process, which survives
    only if the check works)."""
    library = functions.library_path()
    good_size = library.stat().st_size
    truncated = library.read_bytes()[: good_size // 3]
    _replace_library(library, truncated)
    (library.parent / "library.sha256").write_text(hashlib.sha256(truncated).hexdigest() + "\n")
    assert _in_fresh_process(tiny, tiny_generated) == ("compiled", 9.0, good_size)


def test_a_garbage_stamp_is_rebuilt(tiny):
    library = functions.library_path()
    stamp = library.parent / "library.sha256"
    stamp.write_bytes(bytes(range(256)) * 4)          # not UTF-8, not a hash
    functions.reset()
    with warnings.catch_warnings():
        warnings.simplefilter("error", functions.CompilerFallbackWarning)
        assert functions.library_path() == library
    assert stamp.read_text().strip() == hashlib.sha256(library.read_bytes()).hexdigest()
    assert float(functions.load("spring")(3.0, [2.0])) == 9.0


def test_an_empty_folder_in_place_of_the_library_is_replaced(tiny, tiny_generated):
    library = functions.library_path()
    good_size = library.stat().st_size
    library.unlink()
    library.mkdir()
    assert _in_fresh_process(tiny, tiny_generated) == ("compiled", 9.0, good_size)
    assert library.is_file()


def test_a_folder_with_contents_in_place_of_the_library_is_named(tiny):
    library = functions.library_path()
    library.unlink()
    library.mkdir()
    (library / "someone's file").write_text("kept")
    functions.reset()
    with pytest.warns(functions.CompilerFallbackWarning) as record:
        assert functions.backend() == "serialized"
    (warning,) = record
    assert str(library) in str(warning.message) and "remove it" in str(warning.message)
    assert (library / "someone's file").read_text() == "kept"
    assert float(functions.load("spring")(3.0, [2.0])) == 9.0


def test_a_cache_that_cannot_be_written_is_named(tiny_generated, tmp_path, monkeypatch):
    """Rebuilding is impossible (here: $MONOPOD_CACHE is a file): one warning naming the
    path, the serialized Functions, no traceback."""
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    monkeypatch.setenv("MONOPOD_GENERATED", str(tiny_generated))
    monkeypatch.setenv("MONOPOD_CACHE", str(blocker))
    with pytest.warns(functions.CompilerFallbackWarning) as record:
        assert float(functions.load("spring")(3.0, [2.0])) == 9.0
        functions.compiled(_probe_functions(), "probe")
    assert functions.backend() == "serialized"
    assert len(record) == 2            # one per path that cannot be written
    assert all(str(blocker) in str(w.message) for w in record)


def test_a_failing_compiler_is_tried_once_per_process(tiny, tmp_path, monkeypatch):
    log = tmp_path / "cc.log"
    fake = tmp_path / "failing-cc"
    fake.write_text(f"#!/bin/sh\necho called >> {log}\necho 'fake: broken' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    with pytest.warns(functions.CompilerFallbackWarning, match="fake: broken") as record:
        assert functions.backend() == "serialized"
        functions.compiled(_probe_functions(), "probe")
        functions.compiled(_probe_functions()[:1], "probe_other")
    assert log.read_text().splitlines() == ["called"]
    assert len(record) == 1 and "\n" not in str(record[0].message)


@pytest.mark.parametrize("cc", ["", "   "])
def test_an_empty_cc_means_no_compiler(tiny, monkeypatch, cc):
    monkeypatch.setenv("CC", cc)
    with pytest.warns(functions.CompilerFallbackWarning, match="CC is set but empty") as record:
        assert functions.backend() == "serialized"
        got = functions.compiled(_probe_functions(), "probe")
    assert len(record) == 1
    assert "External" not in [f.class_name() for f in got]
    assert float(functions.load("spring")(3.0, [2.0])) == 9.0
