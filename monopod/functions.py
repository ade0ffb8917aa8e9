"""Load the generated CasADi Functions: compiled C when a compiler exists, else serialized.

generated/ (written by `make derive`) holds the C source of every function with its
Jacobian and forward/reverse derivatives, the serialized `.casadi` Functions, and
manifest.json. On first use the C source is compiled with the system C compiler ($CC, else
`cc`) into a cache folder keyed by the manifest's sha256,
``$MONOPOD_CACHE/<hash>/`` (default ``~/.cache/monopod/<hash>/``), and loaded with
``casadi.external``; a stale or corrupt library is rebuilt. Without a working compiler the
serialized Functions are used instead, with a one-line warning.

generated/ is the source tree's (an editable install, `make`), or monopod/generated inside
an installed wheel (pyproject ships it as package data); $MONOPOD_GENERATED overrides both.

The simulator's own guard and signal functions, built at run time, are compiled the same
way by ``compiled(fns, name)``, into ``$MONOPOD_CACHE/runtime/<sha256 of their C>/``.

Public API: ``load(name)``, ``load_serialized(name)``, ``compiled(fns, name)``,
``manifest()``, ``param_input(name)``, ``param_names(name)``, ``backend()``,
``library_path()``, ``GENERATED``. Never imports SymPy.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import subprocess
import tempfile
import threading
import warnings
from collections.abc import Callable
from pathlib import Path

import casadi as ca


def _installed_or_source_tree() -> Path:
    """generated/ as a wheel installs it (monopod/generated), else the source tree's."""
    here = Path(__file__).resolve().parent
    installed = here / "generated"
    return installed if (installed / "manifest.json").exists() else here.parent / "generated"


GENERATED = _installed_or_source_tree()
LIBRARY = "libmonopod_functions.so"
_STAMP = "library.sha256"
_lock = threading.RLock()
_cache: dict[tuple[str, str], ca.Function] = {}
_state: dict[str, object] = {}


class CompilerFallbackWarning(RuntimeWarning):
    """No working C compiler: the slower serialized Functions are used."""


def _generated_dir() -> Path:
    return Path(os.environ.get("MONOPOD_GENERATED", GENERATED))


def _read_manifest() -> tuple[dict, str]:
    """(parsed manifest, sha256 of its bytes), re-read only when the file changed."""
    path = _generated_dir() / "manifest.json"
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path} is missing: run `make derive`") from None
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    with _lock:
        if _state.get("manifest_key") != key:
            data = path.read_bytes()
            _state.update(manifest_key=key, manifest=json.loads(data),
                          manifest_hash=hashlib.sha256(data).hexdigest())
        return _state["manifest"], _state["manifest_hash"]  # type: ignore[return-value]


def manifest() -> dict:
    """The parsed generated/manifest.json (functions, inputs/outputs, param_names, provenance)."""
    return _read_manifest()[0]


def manifest_hash() -> str:
    """sha256 of manifest.json (it contains the C source's sha256): the cache key."""
    return _read_manifest()[1]


def _entry(name: str) -> dict:
    functions = manifest()["functions"]
    if name not in functions:
        raise ValueError(f"name = {name!r} is not a generated function; valid: {sorted(functions)}")
    return functions[name]


def param_input(name: str) -> str:
    """The parameter-vector input of a generated function (manifest `param_input`).

    Parameters
    ----------
    name : str
        A generated function.

    Returns
    -------
    str
        The input's name, e.g. "params" or "terrain".

    Raises
    ------
    ValueError
        If the function takes no parameter vector (or does not exist).
    """
    entry = _entry(name)
    if "param_input" not in entry:
        with_vector = sorted(k for k, v in manifest()["functions"].items() if "param_input" in v)
        raise ValueError(f"name = {name!r} takes no parameter vector; functions that do: "
                         f"{with_vector}")
    return entry["param_input"]


def param_names(name: str) -> list[str]:
    """The elements of a generated function's parameter vector (manifest `param_names`).

    Parameters
    ----------
    name : str
        A generated function.

    Returns
    -------
    list of str
        The element names, in order (e.g. M, m_l, I_l, L, k, b_l, b_h, g for dm_terms).

    Raises
    ------
    ValueError
        If the function takes no parameter vector (or does not exist).
    """
    param_input(name)
    return list(_entry(name)["param_names"])


def _cache_root() -> Path:
    return Path(os.environ.get("MONOPOD_CACHE", Path.home() / ".cache" / "monopod"))


def cache_dir() -> Path:
    """Folder of the compiled library for the current generated/."""
    return _cache_root() / manifest_hash()[:16]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _compile(source: Path, folder: Path, library_name: str = LIBRARY,
             stamp_name: str = _STAMP) -> Path:
    """Compile `source` into folder/library_name atomically, with the library's sha256 in
    folder/stamp_name; raise OSError/CalledProcessError on failure."""
    folder.mkdir(parents=True, exist_ok=True)
    compiler = shlex.split(os.environ.get("CC", "cc"))
    fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=folder)
    os.close(fd)
    try:
        subprocess.run([*compiler, "-O2", "-fPIC", "-shared", str(source), "-o", tmp, "-lm"],
                       check=True, capture_output=True, timeout=300)
        library = folder / library_name
        stamp_tmp = Path(tmp + ".stamp")
        stamp_tmp.write_text(_sha256(Path(tmp)) + "\n")
        os.replace(tmp, library)
        os.replace(stamp_tmp, folder / stamp_name)
        return library
    finally:
        for leftover in (tmp, tmp + ".stamp"):
            if os.path.exists(leftover):
                os.remove(leftover)


def _library_ok(folder: Path, library_name: str = LIBRARY, stamp_name: str = _STAMP) -> bool:
    library, stamp = folder / library_name, folder / stamp_name
    if not (library.exists() and stamp.exists()):
        return False
    return stamp.read_text().strip() == _sha256(library)


def compiled(fns: list[ca.Function], name: str) -> list[ca.Function]:
    """Runtime-built SX Functions (the simulator's guards and signals) as compiled C.

    CasADi generates their C code, which is compiled once into the cache under its own
    sha256 (``$MONOPOD_CACHE/runtime/<hash>/``) and loaded with casadi.external; evaluating
    them is then ~7× faster than on the SX virtual machine.

    Parameters
    ----------
    fns : list of casadi.Function
        SX Functions with distinct names.
    name : str
        The library's name (file names in the cache).

    Returns
    -------
    list of casadi.Function
        The compiled Functions, in the order of `fns`; without a working compiler the
        Functions themselves (after one warning per session).
    """
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for fn in fns:
        gen.add(fn)
    code = gen.dump()
    folder = _cache_root() / "runtime" / hashlib.sha256(code.encode()).hexdigest()[:16]

    def source() -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{name}.c"
        path.write_text(code)
        return path

    key = ("runtime", str(folder), name)
    with _lock:
        if key not in _state:
            _state[key] = _built_library(folder, f"lib{name}.so", f"lib{name}.sha256", source,
                                         fns[0].name(), "the runtime functions",
                                         "evaluating them on CasADi's SX virtual machine")
        library = _state[key]
    if library is None:
        return list(fns)
    return [ca.external(fn.name(), str(library)) for fn in fns]


def library_path() -> Path | None:
    """The compiled library for the current generated/ (built if missing, stale or corrupt),
    or None (after one warning) when no compiler works."""
    with _lock:
        key = (manifest_hash(), str(cache_dir()), os.environ.get("CC", "cc"))
        if _state.get("key") != key:
            library = _built_library(
                cache_dir(), LIBRARY, _STAMP, lambda: _generated_dir() / manifest()["c_source"],
                next(iter(manifest()["functions"])), "generated C",
                "using the slower serialized CasADi Functions")
            _state.update(key=key, library=library)
        return _state["library"]  # type: ignore[return-value]


def _built_library(folder: Path, lib_name: str, stamp_name: str, source: Callable[[], Path],
                   probe: str, what: str, fallback: str) -> Path | None:
    """folder/lib_name, reused when its stamp matches, else compiled from source(); rebuilt
    once if casadi cannot open it (probe: a function it exports). None when the compiler
    fails (one warning per session: `what` could not be compiled, `fallback` is used)."""
    library: Path | None = folder / lib_name
    if not _library_ok(folder, lib_name, stamp_name):
        library = _compile_or_warn(source, folder, lib_name, stamp_name, what, fallback)
    if library is None:
        return None
    try:
        ca.external(probe, str(library))
    except RuntimeError:   # stamped but not loadable
        library = _compile_or_warn(source, folder, lib_name, stamp_name, what, fallback)
        if library is not None:
            ca.external(probe, str(library))
    return library


def _compile_or_warn(source: Callable[[], Path], folder: Path, lib_name: str,
                     stamp_name: str, what: str, fallback: str) -> Path | None:
    try:
        return _compile(source(), folder, lib_name, stamp_name)
    except (OSError, subprocess.SubprocessError) as err:
        if not _state.get("compiler_warned"):   # one warning per session, for every library
            warnings.warn(f"monopod: cannot compile {what} (CC={os.environ.get('CC', 'cc')!r}: "
                          f"{_reason(err)}); {fallback}", CompilerFallbackWarning, stacklevel=5)
            _state["compiler_warned"] = True
        return None


def _reason(err: Exception) -> str:
    """The first line of a failed compile's error output (or of the error itself)."""
    detail = getattr(err, "stderr", b"") or b""
    lines = detail.decode(errors="replace").strip().splitlines() or str(err).splitlines()
    return lines[0] if lines else type(err).__name__


def backend() -> str:
    """'compiled' or 'serialized': what `load` returns for the current generated/."""
    return "compiled" if library_path() is not None else "serialized"


def load_serialized(name: str) -> ca.Function:
    """The serialized (.casadi) Function `name`."""
    entry = _entry(name)
    with _lock:
        key = ("serialized", manifest_hash() + name)
        if key not in _cache:
            _cache[key] = ca.Function.load(str(_generated_dir() / entry["files"]["casadi"]))
        return _cache[key]


def load(name: str) -> ca.Function:
    """A generated Function, loaded once.

    Parameters
    ----------
    name : str
        A function of generated/manifest.json.

    Returns
    -------
    casadi.Function
        Named inputs and outputs as in the manifest: the compiled C via casadi.external, with
        exact Jacobians; the serialized Function if no compiler works.
    """
    _entry(name)
    library = library_path()
    if library is None:
        return load_serialized(name)
    with _lock:
        key = ("compiled", manifest_hash() + name)
        if key not in _cache:
            _cache[key] = ca.external(name, str(library))
        return _cache[key]


def reset() -> None:
    """Forget loaded Functions and the chosen library (after generated/ or $CC changed)."""
    with _lock:
        _cache.clear()
        _state.clear()
