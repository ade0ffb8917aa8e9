"""monopod.functions: compiled cache keyed by the manifest, fallback without a compiler,
rebuild of a corrupt cache, parameter names, errors."""
from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

from monopod import functions

Q, QD = [0.28, 0.1, 0.0, 0.01], [0.1, -0.3, 0.5, 0.2]
P = [4.0, 0.5, 0.00325, 0.3, 12000.0, 3.0, 0.2, 9.81]


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder of its own."""
    monkeypatch.setenv("MONOPOD_CACHE", str(tmp_path / "cache"))
    functions.reset()
    yield tmp_path / "cache"
    functions.reset()


@pytest.fixture(scope="module")
def built_cache(tmp_path_factory):
    """A cache with the library compiled once for this module."""
    cache = tmp_path_factory.mktemp("built") / "cache"
    mp = pytest.MonkeyPatch()
    mp.setenv("MONOPOD_CACHE", str(cache))
    functions.reset()
    functions.library_path()
    mp.undo()
    functions.reset()
    return cache


@pytest.fixture
def copied_cache(built_cache, fresh_cache):
    """A private copy of the compiled cache (to corrupt)."""
    import shutil

    shutil.copytree(built_cache, fresh_cache)
    return fresh_cache


def test_compiles_into_cache_keyed_by_manifest_hash(fresh_cache):
    with warnings.catch_warnings():
        warnings.simplefilter("error", functions.CompilerFallbackWarning)
        f = functions.load("dm_terms")
    assert functions.backend() == "compiled"
    assert functions.library_path().parent == fresh_cache / functions.manifest_hash()[:16]
    assert f.name_in() == ["q", "qdot", "params"] and f.name_out() == ["H", "V"]
    H, V = functions.load_serialized("dm_terms")(Q, QD, P)
    assert np.allclose(f(Q, QD, P)[0].full(), H.full(), rtol=1e-14, atol=0)
    assert np.allclose(f(Q, QD, P)[1].full(), V.full(), rtol=1e-14, atol=0)


def test_falls_back_to_serialized_with_a_warning_without_compiler(fresh_cache, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(functions.CompilerFallbackWarning, match="serialized") as record:
        f = functions.load("dm_terms")
        functions.load("sm_stance")
    assert len(record) == 1  # one warning, not one per function
    assert "\n" not in str(record[0].message)
    assert functions.backend() == "serialized"
    assert "External" not in str(f)
    assert np.allclose(f(Q, QD, P)[0].full(), functions.load_serialized("dm_terms")(Q, QD, P)[0].full())


def _in_fresh_process(code: str, cache) -> str:
    """Run `code` in a new interpreter (a library already dlopen-ed here would be reused)."""
    import os
    import subprocess

    env = dict(os.environ, MONOPOD_CACHE=str(cache))
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout


_REPORT = ("import monopod.functions as f; "
           "e = float(f.load('sm_energy')([0, 0.3, 1, 0], 0.0, [4, 0.3, 12000, 3, 9.81])[0]); "
           "print(f.backend(), e, f.library_path().stat().st_size)")


def _replace_library(library, data: bytes) -> None:
    """Overwrite through a new file (never in place: the library may be mapped)."""
    tmp = library.with_suffix(".tmp")
    tmp.write_bytes(data)
    tmp.replace(library)


def test_corrupt_cached_library_is_rebuilt(copied_cache):
    library = functions.library_path()
    good_size = library.stat().st_size
    _replace_library(library, b"not a shared library")
    backend, energy, size = _in_fresh_process(_REPORT, copied_cache).split()
    assert backend == "compiled" and float(energy) == pytest.approx(2.0) and int(size) == good_size


def test_truncated_library_is_rebuilt_without_loading_it(copied_cache):
    """The stamp (sha256 of the built library) catches a truncated file before dlopen,
    which could otherwise crash the process."""
    library = functions.library_path()
    good_size = library.stat().st_size
    _replace_library(library, library.read_bytes()[:1000])
    backend, energy, size = _in_fresh_process(_REPORT, copied_cache).split()
    assert backend == "compiled" and float(energy) == pytest.approx(2.0) and int(size) == good_size


def test_missing_stamp_triggers_rebuild(copied_cache):
    library = functions.library_path()
    (library.parent / "library.sha256").unlink()
    backend, _, _ = _in_fresh_process(_REPORT, copied_cache).split()
    assert backend == "compiled" and (library.parent / "library.sha256").exists()


def test_compiled_jacobian_is_exact_and_named(copied_cache):
    f, s = functions.load("dm_residual"), functions.load_serialized("dm_residual")
    jc, js = f.jacobian(), s.jacobian()
    assert "External" in str(jc)  # jac_dm_residual from the library, not finite differences
    args = [Q, QD, [1, 2, 3, 4], 0.5, -2.0, 30.0, P, 0]
    for a, b in zip(jc.call(args), js.call(args)):
        assert np.allclose(a.full(), b.full(), rtol=1e-13, atol=1e-13)


def test_param_names_and_errors():
    assert functions.param_names("dm_terms", "params") == ["M", "m_l", "I_l", "L", "k", "b_l", "b_h", "g"]
    assert functions.param_names("sm_stance", "params") == ["m_b", "L", "k", "b", "g"]
    assert functions.param_names("viscoplastic_force", "terrain") == ["k_g", "b_g", "n"]
    with pytest.raises(ValueError, match="not a generated function"):
        functions.load("no_such_function")
    with pytest.raises(ValueError, match="not a parameter vector"):
        functions.param_names("dm_terms", "q")


def test_runtime_does_not_import_sympy():
    import subprocess

    code = ("import sys, monopod.functions as f; f.load('dm_terms'); "
            "sys.exit(1 if 'sympy' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code], timeout=120).returncode == 0
