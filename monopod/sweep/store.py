"""The result store of a sweep: DIR/results.parquet, written so that nothing finished is lost.

Layout of the output folder DIR:

- results.parquet: one row per finished point (the columns of schema(kind)), keyed by its key;
- parts/: one small Parquet file per finished batch, written (atomically: a temporary file
  renamed) as the batch arrives; `compact` merges them into results.parquet at the end of a
  sweep and at the start of the next, so a sweep stopped by Ctrl-C, a killed worker or a
  crash keeps every batch it had received, and no key appears twice;
- runs/<key>.npz: a point's full result, when asked (`--keep-runs`);
- study.toml (or study.json) and sweep.json: the study as given, its hash
  (`SweepStudy.fingerprint`), the package and library versions;
- sweep.lock: while a sweep writes into DIR, its process id and host (JSON), locked
  (flock) and removed when the sweep ends, however it ends; a lock whose process is gone
  (a killed sweep) is taken over with a warning.

The folder is its study's: a study whose hash differs from the one recorded is refused
(StoreError naming both) unless `overwrite`, which deletes the old results first; the same
study resumes. Every file gets the mode of the user's umask.
"""
from __future__ import annotations

import atexit
import fcntl
import json
import os
import platform
import shutil
import socket
import sys
import time
import uuid
from importlib import metadata
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from monopod.results import replace_file
from monopod.sweep.keys import FLAG_KEYS, INPUT_COLUMNS, INTEGER_KEYS, TEXT_KEYS
from monopod.sweep.spec import SweepStudy

RESULTS_FILE = "results.parquet"
PARTS_DIR = "parts"
RUNS_DIR = "runs"
META_FILE = "sweep.json"
LOCK_FILE = "sweep.lock"

OUTCOME_COLUMNS = {"status": pa.string(), "error": pa.string()}
METRIC_COLUMNS = {
    "simulate": {
        "gaits": pa.int64(),               # gaits with an apex in flight (before any fall)
        "apex_error_m": pa.float64(),      # mean |apex − h_des| over the last 5 gaits
        "speed_error_mps": pa.float64(),   # mean |mean speed − ẋ_des| over the last 5 gaits
        "apex_speed_error_mps": pa.float64(),  # mean |apex speed − ẋ_des|, the same gaits
        "settle_gaits": pa.int64(),        # gaits until every later one is within 5 mm, 0.05 m/s
        "accepted": pa.bool_(),            # settled within 8 gaits, no fall (the acceptance)
        "fell_at_s": pa.float64(),         # time of the fall (s), null if none
        "unreachable_gaits": pa.int64(),   # of the last 5, flagged unreachable by the controller
        "max_abs_torque_Nm": pa.float64(),
        "energy_per_stride_J": pa.float64(),  # positive actuator work per gait (last 5)
        "effort_per_stride_N2m2s": pa.float64(),  # ∫τ² dt per gait (last 5)
        "cost_of_transport": pa.float64(),    # that work / (m g · advance per gait)
        "stance_time_s": pa.float64(),
        "slip_time_s": pa.float64(),
    },
    "optimize": {
        "optimal_cost": pa.float64(),      # N²m²s (effort) or J (positive work)
        "xmp2_cost": pa.float64(),         # x-MP-II's steady stride (NaN: no fair reference)
        "ratio": pa.float64(),             # xmp2_cost / optimal_cost
        "success": pa.bool_(),
        "solve_time_s": pa.float64(),
    },
    "envelope": {                          # monopod.ocp.envelope.speed_range
        "xdot_min_mps": pa.float64(),      # slowest mean speed with a stride (null: none)
        "xdot_max_mps": pa.float64(),      # fastest mean speed with a stride
        "first_none_below_mps": pa.float64(),   # nearest slower speed tried, none found
        "first_none_above_mps": pa.float64(),   # nearest faster speed tried, none found
        "intervals_mps": pa.string(),      # JSON: [low, high] runs of speeds with a stride
        "intervals_no_slip_mps": pa.string(),   # JSON: the same, no-slip strides only
        "speeds": pa.string(),             # JSON: per speed tried, verdict and evidence
        "cost_of_transport_min": pa.float64(),     # smallest along the way (-)
        "cost_of_transport_speed_mps": pa.float64(),
        "held_gaits_tried": pa.int64(),    # held gaits at speeds without a stride yet
        "held_gaits_solved": pa.int64(),   # of those, a stride solved from the gait
        "solves": pa.int64(),
        "failures": pa.int64(),
        "failure_statuses": pa.string(),   # JSON: IPOPT status -> count
        "search_s": pa.float64(),          # the speed search's wall time
        "crude_checked": pa.int64(),       # no-slip speeds checked from the crude guess
        "crude_solved": pa.int64(),        # of those, solved within the iteration budget
        "crude_checks": pa.string(),       # JSON: per speed, status, route, time_s, success
    },
}
"""Per kind, the result columns after the inputs and the outcome, with their types (units in
the names; the point-module docstrings define each)."""


def schema(kind: str, columns: tuple[str, ...] = ()) -> pa.Schema:
    """The Parquet schema of the results of a kind of study.

    Parameters
    ----------
    kind : str
        'simulate', 'optimize' or 'envelope'.
    columns : tuple of str
        The study's input columns (SweepStudy.columns); default INPUT_COLUMNS[kind].

    Returns
    -------
    pyarrow.Schema
        key, the inputs (keys.INPUT_COLUMNS and the extra keys the study uses: text, flags,
        integers or floats), status, error, the kind's METRIC_COLUMNS,
        wall_s and cpu_s (the point's wall time and its process's CPU time, s: a wall time
        well above the CPU time means the cores were shared).
    """
    inputs = [(c, pa.string() if c in TEXT_KEYS else pa.bool_() if c in FLAG_KEYS
               else pa.int64() if c in INTEGER_KEYS else pa.float64())
              for c in columns or INPUT_COLUMNS[kind]]
    return pa.schema([("key", pa.string()), *inputs, *OUTCOME_COLUMNS.items(),
                      *METRIC_COLUMNS[kind].items(), ("wall_s", pa.float64()),
                      ("cpu_s", pa.float64())])


class StoreError(ValueError):
    """The output folder cannot be used (not a folder, not writable, in use, other kind)."""


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


class FolderLock:
    """DIR/sweep.lock: one sweep at a time writes into a folder.

    The file holds the owner's process id and host (JSON) and is flock-ed while held, so a
    lock left by a process that is gone (killed, or the machine restarted) is known stale:
    it is taken over, with a warning through `log`. A live lock is refused naming its pid
    and host. `release` (also run at exit, should the owner forget) removes the file.

    Parameters
    ----------
    path : Path
        The lock file.
    log : callable
        Where the warning about a stale lock goes.

    Raises StoreError when the folder is in use (or the lock cannot be made).
    """

    def __init__(self, path: Path, *, log=_stderr):
        self.path = path
        self._file = None
        while self._file is None:
            try:
                handle = open(path, "a+")
            except OSError as exc:
                raise StoreError(f"out folder {path.parent}: not usable ({exc.strerror})") \
                    from None
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = _read_owner(handle)
                handle.close()
                raise StoreError(f"out folder {path.parent}: another sweep is writing into "
                                 f"it ({_describe_owner(owner)}; lock file {path})") from None
            if not _same_file(handle, path):   # unlinked by its owner meanwhile: again
                handle.close()
                continue
            owner = _read_owner(handle)
            if owner.get("host") not in (None, socket.gethostname()):
                handle.close()
                raise StoreError(f"out folder {path.parent}: locked by a sweep on another "
                                 f"machine ({_describe_owner(owner)}); if no sweep runs "
                                 f"there, delete {path}")
            if owner:
                log(f"warning: {path} was left by a sweep that is gone "
                    f"({_describe_owner(owner)}): taken over")
            handle.seek(0)
            handle.truncate()
            json.dump({"pid": os.getpid(), "host": socket.gethostname(),
                       "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
                      handle)
            handle.write("\n")
            handle.flush()
            self._file = handle
        self._pid = os.getpid()
        atexit.register(self.release)

    def release(self) -> None:
        """Remove the lock file and unlock it (again, or in a forked child: nothing)."""
        if self._file is None or os.getpid() != self._pid:
            return
        atexit.unregister(self.release)
        try:
            if _same_file(self._file, self.path):
                self.path.unlink()
        except OSError:
            pass
        self._file.close()
        self._file = None


def _same_file(handle, path: Path) -> bool:
    try:
        return os.path.samestat(os.fstat(handle.fileno()), os.stat(path))
    except OSError:
        return False


def _read_owner(handle) -> dict:
    """The owner recorded in a lock file ({} if none: empty, or written by an older
    monopod)."""
    handle.seek(0)
    try:
        owner = json.loads(handle.read() or "{}")
    except ValueError:
        return {}
    return owner if isinstance(owner, dict) else {}


def _describe_owner(owner: dict) -> str:
    if not owner:
        return "owner not recorded"
    alive = ""
    if owner.get("host") == socket.gethostname() and isinstance(owner.get("pid"), int):
        alive = ", running" if _alive(owner["pid"]) else ", no longer running"
    return (f"pid {owner.get('pid')} on {owner.get('host')}{alive}, since "
            f"{owner.get('started_utc', '?')}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # someone else's process
        return True
    return True


class ResultStore:
    """The output folder of one study (see the module docstring).

    Parameters
    ----------
    out : the folder; created if missing.
    study : the study whose results it holds (its file and the versions are written now).
    overwrite : the folder holds another study's results: delete them (results.parquet,
        parts/, runs/, the study file, sweep.json) instead of refusing.
    log : where a warning goes (a stale lock taken over).

    Raises StoreError when out is unusable, in use, or another study's. Use as a context
    manager, or call close(), to release the folder's lock.
    """

    def __init__(self, out: str | Path, study: SweepStudy, *, overwrite: bool = False,
                 log=_stderr):
        self.out = Path(out)
        self.study = study
        self.schema = schema(study.kind, study.columns)
        if self.out.exists() and not self.out.is_dir():
            raise StoreError(f"out folder {self.out}: is a file, not a folder; give a new "
                             "folder or one this study wrote")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"out folder {self.out}: cannot be made ({exc.strerror})") \
                from None
        self._lock = FolderLock(self.out / LOCK_FILE, log=log)
        try:
            self._claim(overwrite)
            (self.out / PARTS_DIR).mkdir(exist_ok=True)
            stored = [self.results_path] if self.results_path.exists() else []
            if any(pq.read_schema(f).names != self.schema.names
                   for f in stored + self._parts()):
                raise StoreError(f"out folder {self.out}: it holds results with other "
                                 "columns (another kind of study, or another version of "
                                 "monopod); use a new folder")
            self.compact()
            self._write_meta()
        except OSError as exc:
            self.close()
            raise StoreError(f"out folder {self.out}: cannot write ({exc.strerror})") from None
        except BaseException:   # StoreError, Ctrl-C: the lock goes with it
            self.close()
            raise

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the folder's lock (its file is removed)."""
        self._lock.release()

    def _claim(self, overwrite: bool) -> None:
        """Refuse (StoreError) a folder that holds another study's results, or clear it."""
        recorded = _read_json(self.out / META_FILE)
        mine = self.study.fingerprint
        theirs = recorded.get("study_hash")
        if theirs is None and not self._holds_results():
            return
        if theirs is None:   # written before folders recorded their study: by its points
            stored = self.finished_keys() if self._schema_matches() else {None}
            if stored <= set(self.study.keys):
                return
        elif theirs == mine:
            return
        if overwrite:
            for name in (RESULTS_FILE, META_FILE, "study.toml", "study.json"):
                (self.out / name).unlink(missing_ok=True)
            for folder in (PARTS_DIR, RUNS_DIR):
                shutil.rmtree(self.out / folder, ignore_errors=True)
            return
        raise StoreError(
            f"out folder {self.out}: it holds the results of study "
            f"{recorded.get('study', '?')!r} (hash {theirs or 'not recorded'}, "
            f"{recorded.get('points', '?')} points); this is study {self.study.name!r} "
            f"(hash {mine}, {len(self.study.points)} points), another study. Give another "
            "folder, or --overwrite (overwrite=True) to delete those results and run this one")

    def _holds_results(self) -> bool:
        return self.results_path.exists() or any((self.out / PARTS_DIR).glob("*.parquet"))

    def _schema_matches(self) -> bool:
        return (not self.results_path.exists()
                or pq.read_schema(self.results_path).names == self.schema.names)

    @property
    def results_path(self) -> Path:
        """The study's result table, results.parquet in the output folder."""
        return self.out / RESULTS_FILE

    def _write_meta(self) -> None:
        for stale in self.out.glob("study.*"):
            if stale.suffix != self.study.suffix:
                stale.unlink()
        (self.out / f"study{self.study.suffix}").write_text(self.study.text)
        versions = {name: _version(name) for name in
                    ("monopod", "casadi", "numpy", "dask", "distributed", "pandas", "pyarrow")}
        done = len(self.finished_keys() & set(self.study.keys))
        _write_atomic(self.out / META_FILE, (json.dumps(
            {"study": self.study.name, "study_hash": self.study.fingerprint,
             "kind": self.study.kind, "points": len(self.study.points), "versions": versions,
             "python": platform.python_version(),
             "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
             "points_done": done, "complete": done == len(self.study.points)},
            indent=1) + "\n").encode())

    def mark(self, *, done: int, complete: bool) -> None:
        """Say in sweep.json how many of the study's points are stored ("points_done") and
        whether the sweep finished ("complete": every point stored); written to a
        temporary name, then renamed."""
        path = self.out / META_FILE
        meta = json.loads(path.read_text())
        meta.update(points_done=int(done), complete=bool(complete))
        _write_atomic(path, (json.dumps(meta, indent=1) + "\n").encode())

    # --- reading -------------------------------------------------------------------------
    def read(self) -> pd.DataFrame:
        """Every row stored in results.parquet (empty with the schema's columns if none)."""
        if not self.results_path.exists():
            return self.schema.empty_table().to_pandas()
        return pq.read_table(self.results_path).to_pandas()

    def finished_keys(self) -> set[str]:
        """Keys of every point stored (results.parquet and the parts not yet merged)."""
        keys = set(self.read()["key"])
        for part in self._parts():
            keys.update(pq.read_table(part, columns=["key"]).column("key").to_pylist())
        return keys

    # --- writing -------------------------------------------------------------------------
    def append(self, results: list[tuple[str, dict, dict, bytes | None]]) -> None:
        """Store finished points as one part file (written to a temporary name, then
        renamed).

        Parameters
        ----------
        results : list of (key, point, row, bytes or None)
            The point key, the resolved point, its result row and its full result as .npz
            bytes (written to runs/<key>.npz) or None.
        """
        if not results:
            return
        for key, _, _, blob in results:
            if blob is not None:
                runs = self.out / RUNS_DIR
                runs.mkdir(exist_ok=True)
                _write_atomic(runs / f"{key}.npz", blob)
        table = pa.Table.from_pylist([{"key": key, **point, **row}
                                      for key, point, row, _ in results], schema=self.schema)
        name = uuid.uuid4().hex
        temporary = self.out / PARTS_DIR / f".{name}.tmp"
        pq.write_table(table, temporary)
        replace_file(temporary, self.out / PARTS_DIR / f"{name}.parquet")

    def compact(self) -> None:
        """Merge the part files into results.parquet (first row of a key wins), then delete
        them; a half-written temporary file from a crash is dropped."""
        for stale in (self.out / PARTS_DIR).glob(".*.tmp"):
            stale.unlink()
        parts = self._parts()
        if not parts:
            return
        tables = [pq.read_table(p) for p in parts]
        if self.results_path.exists():
            tables.insert(0, pq.read_table(self.results_path))
        merged = pa.concat_tables([t.cast(self.schema) for t in tables]).to_pandas()
        merged = merged.drop_duplicates(subset="key", keep="first")
        temporary = self.out / f".{RESULTS_FILE}.tmp"
        pq.write_table(pa.Table.from_pandas(merged, schema=self.schema, preserve_index=False),
                       temporary)
        replace_file(temporary, self.results_path)
        for part in parts:
            part.unlink()

    def _parts(self) -> list[Path]:
        return sorted((self.out / PARTS_DIR).glob("*.parquet"))


def _write_atomic(path: Path, data: bytes) -> None:
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_bytes(data)
    replace_file(temporary, path)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None
