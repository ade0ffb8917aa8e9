"""Load the generated CasADi Functions: compiled C when a compiler exists, else serialized.

generated/ (written by `make derive`) holds the C source of every function with its
Jacobian and forward/reverse derivatives, the serialized `.casadi` Functions, and
manifest.json. On first use the C source is compiled with the system C compiler ($CC, else
`cc`) into a cache folder keyed by the manifest's sha256,
``$MONOPOD_CACHE/<hash>/`` (default ``~/.cache/monopod/<hash>/``), and loaded with
``casadi.external``.

The cache heals itself: every library's stamp (``library.sha256`` beside it) records the
sha256 of the library as built, and a library is loaded only if it is a regular file with
that hash and, being ELF, whole (no segment or section table past its end: dlopen of a
truncated library crashes the process with SIGBUS, whatever its stamp says); otherwise it is
rebuilt, after removing a symlink or an empty folder in its place. Without a working
compiler ($CC, else ``cc``; ``CC=""`` means none), which is tried once per process, the
serialized Functions are used, with one one-line warning for every library; a cache that
cannot hold a library (read-only, a folder with contents in its place) gives the same
fallback with a warning naming the path.

generated/ is the source tree's (an editable install, `make`), or monopod/generated inside
an installed wheel (pyproject ships it as package data); $MONOPOD_GENERATED overrides both.

The simulator's own guard and signal functions, built at run time, are compiled the same
way by ``compiled(fns, name)``, into ``$MONOPOD_CACHE/runtime/<sha256 of their C>/``.

Threads: the libraries are compiled and checked once per process (under ``_lock``, which
guards this module's own state and the cache folder, not CasADi); the Functions loaded from
them are kept per thread (``PerThread``), so that threads of one process never share a
CasADi Function object, nor the work memory of one (docs/ARCHITECTURE.md, "Threads and
processes").

Public API: ``load(name)``, ``load_serialized(name)``, ``compiled(fns, name)``,
``manifest()``, ``param_input(name)``, ``param_names(name)``, ``backend()``,
``library_path()``, ``PerThread``, ``GENERATED``. Never imports SymPy.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import struct
import subprocess
import tempfile
import threading
import warnings
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

import casadi as ca


def _installed_or_source_tree() -> Path:
    """generated/ as a wheel installs it (monopod/generated), else the source tree's."""
    here = Path(__file__).resolve().parent
    installed = here / "generated"
    return installed if (installed / "manifest.json").exists() else here.parent / "generated"


GENERATED = _installed_or_source_tree()
LIBRARY = "libmonopod_functions.so"
_STAMP = "library.sha256"
_lock = threading.RLock()   # this module's process-wide state (_state) and the cache folder
_state: dict[str, object] = {}


class PerThread:
    """Values built once per thread and key: every thread builds and keeps its own.

    CasADi Functions called through a buffer (`Function.buffer()`, one work memory each),
    the integrators with their counters and the Opti NLPs with their initial values and
    parameters are mutable while they run, so threads of one process must not share them
    (docs/ARCHITECTURE.md, "Threads and processes"). A thread's values live in a
    `threading.local`, so looking one up takes no lock; `clear` forgets the values of every
    thread (each thread drops its own at its next look-up).
    """

    def __init__(self) -> None:
        self._local = threading.local()
        self._generation = 0
        self._clearing = threading.Lock()   # makes `clear` one atomic increment

    def mine(self) -> dict:
        """The values of the calling thread by key (a plain dict only it uses)."""
        local = self._local
        if getattr(local, "generation", None) != self._generation:
            local.values, local.generation = {}, self._generation
        return local.values

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The calling thread's value under `key`, built by `build()` at its first use."""
        values = self.mine()
        if key not in values:
            values[key] = build()
        return values[key]

    def clear(self) -> None:
        """Forget every thread's values."""
        with self._clearing:
            self._generation += 1


_cache = PerThread()   # the loaded Functions of this thread, by backend and name


class CompilerFallbackWarning(RuntimeWarning):
    """No working C compiler, or a cache that cannot hold the compiled library: the slower
    serialized Functions (SX virtual machine for the runtime functions) are used."""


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


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class _CompilerFailed(Exception):
    """The C compiler is missing, empty ($CC=""), failed or timed out (the reason)."""


class _CacheUnusable(Exception):
    """A path of the cache cannot be written or replaced (the path and the reason)."""


def _compiler() -> list[str]:
    """The compiler command: shlex-split $CC, else `cc`; _CompilerFailed if $CC is empty."""
    text = os.environ.get("CC", "cc")
    try:
        command = shlex.split(text)
    except ValueError as err:   # unbalanced quotes
        raise _CompilerFailed(f"CC={text!r} cannot be parsed: {err}") from None
    if not command:
        raise _CompilerFailed("CC is set but empty: no C compiler")
    return command


def _compile(source: Path, folder: Path, library_name: str = LIBRARY,
             stamp_name: str = _STAMP) -> Path:
    """Compile `source` into folder/library_name atomically, with the library's sha256 in
    folder/stamp_name.

    Raises _CompilerFailed when the compiler does, _CacheUnusable when the folder or the
    library's path cannot be written (naming the path).
    """
    compiler = _compiler()
    library = folder / library_name
    _clear_the_way(library)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=folder)
        os.close(fd)
    except OSError as err:
        raise _CacheUnusable(f"cannot write into {folder}: {err.strerror or err}") from None
    try:
        try:
            subprocess.run([*compiler, "-O2", "-fPIC", "-shared", str(source), "-o", tmp, "-lm"],
                           check=True, capture_output=True, timeout=300)
        except (OSError, subprocess.SubprocessError) as err:
            raise _CompilerFailed(_reason(err)) from None
        try:
            stamp_tmp = Path(tmp + ".stamp")
            stamp_tmp.write_text(_sha256(Path(tmp).read_bytes()) + "\n")
            os.replace(tmp, library)
            os.replace(stamp_tmp, folder / stamp_name)
        except OSError as err:
            raise _CacheUnusable(f"cannot replace {library}: {err.strerror or err}") from None
        return library
    finally:
        for leftover in (tmp, tmp + ".stamp"):
            if os.path.lexists(leftover):
                os.remove(leftover)


def _clear_the_way(library: Path) -> None:
    """Create library's folder and remove what stands at library's path if it is not a
    regular file (a symlink, an empty folder); _CacheUnusable naming the path otherwise."""
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _CacheUnusable(f"cannot create the cache folder {library.parent}: "
                             f"{err.strerror or err}") from None
    if library.is_symlink() or (library.exists() and not library.is_file()):
        try:
            if library.is_symlink() or not library.is_dir():
                library.unlink()
            else:
                library.rmdir()    # only an empty one: a folder with contents is not ours
        except OSError as err:
            raise _CacheUnusable(f"{library} is not a library file and cannot be removed "
                                 f"({err.strerror or err}): remove it") from None


def _library_problem(folder: Path, library_name: str = LIBRARY,
                     stamp_name: str = _STAMP) -> str | None:
    """Why folder/library_name must not be loaded as it is, or None if it may: it must be a
    regular file whose sha256 is the one its stamp recorded at build time, and (an ELF
    library) a whole one: a truncated library would crash the process in dlopen (SIGBUS)
    even when a stamp matches it."""
    library, stamp = folder / library_name, folder / stamp_name
    if library.is_symlink() or not library.is_file():
        return "missing" if not os.path.lexists(library) else "not a regular file"
    try:
        recorded = stamp.read_bytes().decode("ascii").strip()
        data = library.read_bytes()
    except FileNotFoundError:
        return "no stamp"
    except (OSError, UnicodeDecodeError) as err:
        return f"unreadable stamp or library ({err})"
    if recorded != _sha256(data):
        return "its sha256 differs from the stamp's"
    return _elf_problem(data)


_ELF_HEADER = {1: ("4xIII", "IIIIIIII"), 2: ("QQQ", "IIQQQQQQ")}  # e_entry.. / a phdr, by class


def _elf_problem(data: bytes) -> str | None:
    """Where an ELF file's segments or section table extend past its end (truncated), else
    None; None for other formats (the platform's loader judges those)."""
    if data[:4] != b"\x7fELF":
        return None
    try:
        bits, order = data[4], {1: "<", 2: ">"}[data[5]]
        addresses, phdr = _ELF_HEADER[bits]
        head = struct.Struct(order + "16sHHI" + addresses + "IHHHHHH")
        header = head.unpack_from(data)
        e_phoff, e_shoff = header[5], header[6]
        e_phentsize, e_phnum, e_shentsize, e_shnum = header[9:13]
        if e_shoff + e_shnum * e_shentsize > len(data):
            return f"truncated: its section table ends past its {len(data)} bytes"
        segment = struct.Struct(order + phdr)
        for k in range(e_phnum):
            entry = segment.unpack_from(data, e_phoff + k * e_phentsize)
            offset, filesz = (entry[1], entry[4]) if bits == 1 else (entry[2], entry[5])
            if offset + filesz > len(data):
                return f"truncated: segment {k} ends past its {len(data)} bytes"
    except (KeyError, IndexError, struct.error):
        return "not a valid ELF file"
    return None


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
    """folder/lib_name, reused when it is whole and its stamp matches (_library_problem),
    else compiled from source(); rebuilt once if casadi cannot open it (probe: a function it
    exports). None, after a warning, when the compiler fails (tried once per process and
    $CC: one warning for every library: `what` could not be compiled, `fallback` is used)
    or the cache cannot hold the library (the warning names the path)."""
    library: Path | None = folder / lib_name
    problem = _library_problem(folder, lib_name, stamp_name)
    if problem is not None:
        library = _compile_or_warn(source, folder, lib_name, stamp_name, what, fallback,
                                   problem)
    if library is None:
        return None
    try:
        ca.external(probe, str(library))
        return library
    except RuntimeError:   # stamped and whole but not loadable (another platform's build...)
        pass
    library = _compile_or_warn(source, folder, lib_name, stamp_name, what, fallback,
                               "not loadable")
    if library is None:
        return None
    try:
        ca.external(probe, str(library))
    except RuntimeError as err:
        _warn_once(f"monopod: {library}, just built, cannot be loaded "
                   f"({str(err).strip().splitlines()[-1]}); {fallback}")
        return None
    return library


def _compile_or_warn(source: Callable[[], Path], folder: Path, lib_name: str,
                     stamp_name: str, what: str, fallback: str, problem: str) -> Path | None:
    """_compile(source(), ...), or None after a warning (see _built_library) that says
    what the problem with the library in the cache was (`problem`, from _library_problem)."""
    compiler = os.environ.get("CC", "cc")
    failed = _state.setdefault("failed_compilers", {})
    if compiler in failed:   # this process has seen that compiler fail: not again
        reason = failed[compiler]
    else:
        try:
            return _compile(source(), folder, lib_name, stamp_name)
        except _CompilerFailed as err:
            reason = failed[compiler] = str(err)
        except _CacheUnusable as err:
            _warn_once(f"monopod: cannot rebuild {folder / lib_name} ({what}; {problem}): "
                       f"{err}; {fallback}")
            return None
        except OSError as err:   # source() could not write the C file into the cache
            _warn_once(f"monopod: cannot rebuild {folder / lib_name} ({what}; {problem}): "
                       f"cannot write {err.filename or folder}: {err.strerror or err}; "
                       f"{fallback}")
            return None
    _warn_once(f"monopod: cannot compile {what} (CC={compiler!r}: {reason}); {fallback}",
               key="compiler")
    return None


def _warn_once(message: str, key: str | None = None) -> None:
    """A one-line CompilerFallbackWarning, once per process for `key` (default: the message):
    the compiler's failure is reported once for every library."""
    warned = _state.setdefault("warned", set())
    if (key or message) not in warned:
        warned.add(key or message)
        warnings.warn(message.replace("\n", " "), CompilerFallbackWarning, stacklevel=6)


def _reason(err: Exception) -> str:
    """The first line of a failed compile's error output (or of the error itself)."""
    detail = getattr(err, "stderr", b"") or b""
    lines = detail.decode(errors="replace").strip().splitlines() or str(err).splitlines()
    return lines[0] if lines else type(err).__name__


def backend() -> str:
    """'compiled' or 'serialized': what `load` returns for the current generated/."""
    return "compiled" if library_path() is not None else "serialized"


def load_serialized(name: str) -> ca.Function:
    """The serialized (.casadi) Function `name`, loaded once per thread."""
    entry = _entry(name)
    return _cache.get(("serialized", manifest_hash() + name), lambda: ca.Function.load(
        str(_generated_dir() / entry["files"]["casadi"])))


def load(name: str) -> ca.Function:
    """A generated Function, loaded once per thread (PerThread).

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
    return _cache.get(("compiled", manifest_hash() + name),
                      lambda: ca.external(name, str(library)))


def reset() -> None:
    """Forget loaded Functions (in every thread) and the chosen library (after generated/ or
    $CC changed)."""
    with _lock:
        _cache.clear()
        _state.clear()
