"""Study files: the points a sweep runs, checked before anything runs.

A study file is TOML::

    [study]
    name = "soft ground"
    kind = "simulate"            # or "optimize", or "envelope"
    duration = 6.0               # a point key here applies to every point, as in [fixed]

    [fixed]                      # values shared by every point
    controller = "xmp2_full"

    [grid]                       # lists: their Cartesian product gives the points
    kg = [5e4, 1e5, 2e5]
    xdot_des = [0.3, 0.6, 0.9]
    h_des = [0.33]

    # instead of [grid], points listed one by one:
    # [[points]]
    # kg = 8e4
    # xdot_des = 0.3
    # h_des = 0.35

Point keys are the command line's names (POINT_KEYS, units there): the terrain as a preset
(`terrain`, optionally with `max_lambda`) or by its values `kg, mu_s, mu_c, c_a, n,
max_lambda` (monopod.params.make_terrain: unset values are those of Table 3's moderate
ground), the set points `h_des, xdot_des` and the start `h0, xdot0` (default: the set
points), and per kind `controller, duration` (simulate; the controller's default is
monopod.controllers.DEFAULT_CONTROLLER, as on the command line) or `objective` (optimize,
default effort); an envelope point is a terrain and `h_des`, with `allow_slip` (default
true) and the `held_gaits` that start its search besides its seeds (monopod.ocp.envelope
searches its mean forward speeds). A key is set once per point: in [study], [fixed], and [grid]
or the point's table.
A simulate or optimize point may also set (EXTRA_KEYS) the robot (`robot_M`, `robot_k`, ...:
Table 4's fields; in a simulate point the robot simulated, whose controller is still designed
for Table 4's robot; in an optimize point the robot whose stride is solved). A simulate point
may also set the terrain the controller is told (`told_terrain`, a preset, for a controller
that takes one) and the sensor model (`sensor_length_m`, `sensor_speed_mps`,
`sensor_angle_deg`, ..., `sensor_seed`: monopod.sim.sensors) and the integrator
(`integrator`: idas, the default, or cvodes; SimOptions.solver). Only the extra keys a study
uses become its columns.

A random study adds draws to every point (`[random]`, see monopod.sweep.draws.random_spec)::

    [random]
    samples = 200                # draws per point of [grid] / [[points]] (or of [fixed])
    seed = 2018
    kg = {dist = "loguniform", factor = [0.5, 2.0]}   # x0.5 to x2 of the nominal value
    mu_s = {dist = "uniform", factor = [0.7, 1.1]}    # -30 % to +10 %
    mu_c = {scale_with = "mu_s"}                      # the same factor as mu_s
    max_lambda = {dist = "uniform", low = 1.0, high = 3.0}
    h0 = {dist = "normal", sd = 0.005}                # mean: the nominal; or mean = ...

The nominal value is the point's own ([fixed], [grid], a preset's, Table 4's, or the
default); sample i of every point draws from numpy Generators seeded by
SeedSequence(seed, spawn_key=(i, crc32(key))), so the draws do not depend on the order of
the keys, the points, the workers or on resuming, and every point of a grid sees the same
variates for sample i (common random numbers). A random point's columns are its drawn
values and `sample` (its index); with a sensor model its `sensor_seed` is drawn the same way
unless set.
Every point is resolved into a plain dict of floats and strings (`SweepStudy.points`), which
is what a worker receives; its key is the hash of that dict (extra keys at their defaults
left out, so that a point hashes alike in every study).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from monopod.controllers import CONTROLLERS, DEFAULT_CONTROLLER, make_controller
from monopod.controllers.base import Targets
from monopod.controllers.xmp2_robust import RobustParts
from monopod.ocp import OBJECTIVES
from monopod.ocp.envelope import format_held_gaits, parse_held_gaits
from monopod.ocp.problem import validate as validate_stride_problem
from monopod.params import TABLE4_ROBOT, TERRAIN_PRESETS, make_terrain
from monopod.sim.events import SOLVERS
from monopod.sim.sensors import MAX_SEED, SensorNoise
from monopod.studies import robot_for
from monopod.sweep.draws import random_spec
from monopod.sweep.keys import (
    EXTRA_DEFAULTS,
    EXTRA_KEYS,
    INPUT_COLUMNS,
    KIND_KEYS,
    KINDS,
    MAX_DURATION_S,
    POINT_KEYS,
    ROBOT_KEYS,
    SECTIONS,
    SENSOR_KEYS,
    STUDY_KEYS,
    TERRAIN_KEYS,
    StudyError,
)


@dataclass(frozen=True, kw_only=True)
class SweepStudy:
    """A checked study.

    name, kind ('simulate' or 'optimize'); points: one resolved dict per point (plain floats,
    integers and strings, `columns`); keys: their point keys, in the same order; text and
    suffix: the study as written ('.toml' from a file, '.json' from a dict), stored beside
    the results; columns: the points' inputs in column order (INPUT_COLUMNS[kind], then the
    extra keys the study uses, then `sample` for a random study).
    """

    name: str
    kind: str
    points: tuple[dict, ...]
    keys: tuple[str, ...]
    text: str
    suffix: str
    columns: tuple[str, ...] = ()

    @property
    def fingerprint(self) -> str:
        """The study's hash: 16 hex digits of the sha256 of its kind and its points' keys,
        sorted (each key hashes a point's full input, settings such as duration included).
        The same points give the same hash whatever the file's layout, order, comments or
        name; the output folder records it (monopod.sweep.store)."""
        text = json.dumps({"kind": self.kind, "points": sorted(self.keys)})
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def point_key(kind: str, point: dict) -> str:
    """The key of a resolved point.

    Parameters
    ----------
    kind : str
        The study's kind (part of the input).
    point : dict
        A resolved point.

    Returns
    -------
    str
        16 hex digits of the sha256 of its full input (kind and every input, sorted; extra
        keys at their EXTRA_DEFAULTS left out).
    """
    own = {k: v for k, v in point.items()
           if not (k in EXTRA_DEFAULTS and v == EXTRA_DEFAULTS[k])}
    text = json.dumps({"kind": kind, **own}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_study(path: str | Path) -> SweepStudy:
    """Read and check a TOML study file (see the module docstring).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    SweepStudy
        StudyError (a ValueError) naming the section, key and point if the study is bad or
        the file cannot be read.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise StudyError(f"study file {path}: cannot be read ({exc.strerror})") from None
    return parse_study(text, source=str(path))


def parse_study(text: str, *, source: str = "study") -> SweepStudy:
    """Check a study given as TOML text.

    Parameters
    ----------
    text : str
        The study file's contents.
    source : str
        How messages name the study (its path).

    Returns
    -------
    SweepStudy
        StudyError naming the section, key and point if bad.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{source}: not valid TOML: {exc}") from None
    return _check_study(data, text, ".toml", source)


def study_from_dict(data: dict, *, source: str = "study") -> SweepStudy:
    """Check a study given as a dict with the file's sections.

    Parameters
    ----------
    data : dict
        {"study": {...}, "fixed": {...}, "grid": {...}} or with "points": [{...}, ...],
        plain numbers and strings.
    source : str
        How messages name the study.

    Returns
    -------
    SweepStudy
        Its text is the dict as JSON (stored as study.json beside the results).
    """
    try:
        text = json.dumps(data, indent=1, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{source}: the study must hold plain numbers and strings ({exc})") \
            from None
    return _check_study(json.loads(text), text, ".json", source)


def _check_study(data: dict, text: str, suffix: str, source: str) -> SweepStudy:
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise StudyError(f"{source}: unknown section(s) {unknown}; sections are "
                         f"{', '.join(SECTIONS)}")
    head = _table(data.get("study"), "[study]", source)
    name, kind = head.get("name"), head.get("kind")
    if not isinstance(name, str) or not name.strip():
        raise StudyError(f"{source}: [study] name must be a non-empty string")
    if kind not in KINDS:
        raise StudyError(f"{source}: [study] kind = {kind!r} must be one of {', '.join(KINDS)}")
    where = f"{source} ({name})"
    keys = (*KIND_KEYS[kind], *EXTRA_KEYS.get(kind, ()))

    shared: dict[str, object] = {}
    for section, table in (("[study]", {k: v for k, v in head.items() if k not in STUDY_KEYS}),
                           ("[fixed]", _table(data.get("fixed"), "[fixed]", source))):
        for key, value in table.items():
            _known(key, keys, kind, f"{where}: {section}")
            if key in shared:
                raise StudyError(f"{where}: {section} {key} is set twice ([study] and [fixed])")
            shared[key] = value

    grid = _table(data.get("grid"), "[grid]", source)
    for key, values in grid.items():
        _known(key, keys, kind, f"{where}: [grid]")
        if key in shared:
            raise StudyError(f"{where}: [grid] {key} is also set in [study] or [fixed]")
        if not isinstance(values, list):
            raise StudyError(f"{where}: [grid] {key} = {values!r} must be a list (a single "
                             "value shared by every point goes in [fixed])")
        if not values:
            raise StudyError(f"{where}: [grid] {key} is an empty list: the grid has no points")
    listed = data.get("points", [])
    if not isinstance(listed, list) or not all(isinstance(p, dict) for p in listed):
        raise StudyError(f"{where}: points must be [[points]] tables")
    if grid and listed:
        raise StudyError(f"{where}: give [grid] lists or [[points]] tables, not both (a "
                         "second study file can hold the other)")
    random = (random_spec(_table(data.get("random"), "[random]", source), kind,
                          f"{where}: [random]") if "random" in data else None)

    raw = ([dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())]
           if grid else [])
    for i, table in enumerate(listed):
        for key in table:
            _known(key, keys, kind, f"{where}: [[points]] table {i + 1}")
            if key in shared:
                raise StudyError(f"{where}: [[points]] table {i + 1} sets {key}, which is "
                                 "already set in [study] or [fixed]")
        raw.append(dict(table))
    listed_keys = {k for table in listed for k in table}
    if random is not None:
        clash = sorted({k for own in raw for k in own} & set(random.draws))
        if clash:
            raise StudyError(f"{where}: [random] {clash[0]} is drawn, so [grid] or [[points]] "
                             "cannot set it (its nominal value goes in [fixed])")
        raw = [{**own, **drawn} for own in (raw or [{}])
               for drawn in random.samples_for({**shared, **own}, f"{where}: [random]")]
    if not raw:
        raise StudyError(f"{where}: the study has no points; give [grid] lists or "
                         "[[points]] tables (or a [random] table)")
    # a random point is named by its sample, its own keys and its draws (not the preset's
    # values its draws filled in)
    shown = [own if random is None else
             {"sample": own["sample"], **{k: v for k, v in own.items()
                                          if k in random.draws or k in grid
                                          or k in listed_keys}}
             for own in raw]

    points, point_keys, seen, checked = [], [], {}, {}
    for i, own in enumerate(raw):
        label = f"{where}: point {i + 1} of {len(raw)} ({_describe(shown[i])})"
        point = _resolve(kind, {**shared, **own}, label, checked)
        key = point_key(kind, point)
        if key in seen:
            raise StudyError(f"{label} repeats point {seen[key] + 1}")
        seen[key] = i
        points.append(point)
        point_keys.append(key)
    used = {k for p in points for k in p}
    columns = (*INPUT_COLUMNS[kind], *(k for k in EXTRA_KEYS.get(kind, ()) if k in used),
               *(("sample",) if random is not None else ()))
    points = [{c: p.get(c, EXTRA_DEFAULTS.get(c)) for c in columns} for p in points]
    return SweepStudy(name=name, kind=kind, points=tuple(points), keys=tuple(point_keys),
                      text=text, suffix=suffix, columns=columns)


def _table(value, section: str, source: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise StudyError(f"{source}: {section} must be a table")
    return value


def _known(key: str, keys: tuple[str, ...], kind: str, where: str) -> None:
    if key not in keys:
        other = [k for k, ks in KIND_KEYS.items() if key in ks]
        hint = f" ({key} is for kind {other[0]})" if other else ""
        raise StudyError(f"{where}: unknown key {key!r}{hint}; keys for kind {kind} are "
                         f"{', '.join(keys)}")


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items()) or "no own values"


def _number(values: dict, key: str, label: str) -> float:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{label}: {key} = {value!r} must be a finite number "
                         f"({POINT_KEYS[key]})")
    return float(value)


def controller_options(point: dict) -> dict:
    """The controller options of a resolved simulate point: xmp2_robust's `parts` with its
    `parts_off` turned off (ValueError for another controller, or an unknown part)."""
    off = point.get("parts_off", "")
    if not off:
        return {}
    if point["controller"] != "xmp2_robust":
        raise ValueError(f"parts_off = {off!r} is for xmp2_robust only")
    return {"parts": RobustParts.without(*off.split(","))}


def _text(values: dict, key: str, label: str, choices: tuple[str, ...]) -> str:
    value = values[key]
    if value not in choices:
        raise StudyError(f"{label}: {key} = {value!r} must be one of {', '.join(choices)}")
    return value


def _resolve(kind: str, values: dict, label: str, checked: dict) -> dict:
    """The plain, complete input of one point (INPUT_COLUMNS[kind], the extra keys it sets
    and a random point's `sample`); StudyError if bad. `checked` remembers the controllers
    already built (their checks pass or fail alike for the same arguments)."""
    needed = {"simulate": ("h_des", "xdot_des", "duration"),
              "optimize": ("h_des", "xdot_des"), "envelope": ("h_des",)}[kind]
    for key in needed:
        if key not in values:
            raise StudyError(f"{label}: {key} is not set ({POINT_KEYS[key]})")
    terrain_values = {k: _number(values, k, label) for k in TERRAIN_KEYS if k in values}
    preset = values.get("terrain")
    if preset is not None:
        _text(values, "terrain", label, TERRAIN_PRESETS)
        clash = sorted(set(terrain_values) - {"max_lambda"})
        if clash:
            raise StudyError(f"{label}: terrain = {preset!r} is a preset; {clash} cannot change "
                             "it (give the terrain by its values kg, mu_s, ... instead)")
    elif "kg" not in terrain_values:
        raise StudyError(f"{label}: neither terrain (a preset) nor kg is set")
    try:
        terrain = make_terrain(preset, **terrain_values)
    except ValueError as exc:
        raise StudyError(f"{label}: {exc}") from None
    rigid = terrain.model == "rigid"
    point = {"terrain": preset or "custom", "kg": math.nan if rigid else terrain.k_g,
             "mu_s": terrain.mu_s, "mu_c": terrain.mu_c, "c_a": terrain.c_a, "n": terrain.n,
             "max_lambda": terrain_values.get("max_lambda", 1.0)}
    robot = robot_for(terrain)
    if kind in ("simulate", "optimize"):
        simulated = _simulated_robot(values, robot, label)
        point.update({k: getattr(simulated, ROBOT_KEYS[k][0]) for k in ROBOT_KEYS if k in values})
        robot = simulated
    for key in ("h_des", "xdot_des", "h0", "xdot0"):
        if key in values:
            point[key] = _number(values, key, label)
    point.setdefault("h0", point["h_des"])
    point.setdefault("xdot0", point.get("xdot_des"))
    for key in ("h_des", "h0"):
        if not point[key] > robot.L:
            raise StudyError(f"{label}: {key} = {point[key]} m must exceed the leg length "
                             f"L = {robot.L} m")
    if kind == "envelope":
        if rigid:
            raise StudyError(f"{label}: terrain = 'rigid': the envelope is of the Detailed "
                             "Model on compliant ground only")
        try:  # the optimal-control problem's own checks, at rest
            validate_stride_problem(TABLE4_ROBOT, terrain, point["h_des"], 0.0, "effort")
        except ValueError as exc:
            raise StudyError(f"{label}: {exc}") from None
        point["allow_slip"] = values.get("allow_slip", True)
        if not isinstance(point["allow_slip"], bool):
            raise StudyError(f"{label}: allow_slip = {point['allow_slip']!r} must be true or "
                             "false")
        text = values.get("held_gaits", "")
        try:
            point["held_gaits"] = format_held_gaits(parse_held_gaits(text))
        except (ValueError, TypeError) as exc:
            raise StudyError(f"{label}: held_gaits = {text!r}: {exc}") from None
        return {c: point[c] for c in INPUT_COLUMNS[kind]}
    if kind == "optimize":
        if rigid:
            raise StudyError(f"{label}: terrain = 'rigid': the optimal stride is solved for "
                             "the Detailed Model on compliant ground only")
        point["objective"] = (_text(values, "objective", label, OBJECTIVES)
                              if "objective" in values else "effort")
        try:  # the optimal-control problem's own checks
            validate_stride_problem(robot, terrain, point["h_des"], point["xdot_des"],
                                    point["objective"])
        except ValueError as exc:
            raise StudyError(f"{label}: {exc}") from None
        return {**{c: point[c] for c in INPUT_COLUMNS[kind]},
                **{k: point[k] for k in ROBOT_KEYS if k in point},
                **({"sample": values["sample"]} if "sample" in values else {})}
    point["controller"] = (_text(values, "controller", label, tuple(CONTROLLERS))
                           if "controller" in values else DEFAULT_CONTROLLER)
    duration = _number(values, "duration", label)
    if not 0.0 < duration <= MAX_DURATION_S:
        raise StudyError(f"{label}: duration = {duration} s must be in (0, {MAX_DURATION_S:g}]")
    point["duration"] = duration
    extra = _sensor_values(values, label)
    if "told_terrain" in values:
        extra["told_terrain"] = _text(values, "told_terrain", label,
                                      tuple(p for p in TERRAIN_PRESETS if p != "rigid"))
        if rigid:
            raise StudyError(f"{label}: told_terrain = {extra['told_terrain']!r}: the "
                             "controllers of the Simple Model on rigid ground are told no "
                             "terrain")
    if "integrator" in values:
        extra["integrator"] = _text(values, "integrator", label, SOLVERS)
    if "parts_off" in values:
        extra["parts_off"] = ",".join(sorted(filter(None, (
            part.strip() for part in str(values["parts_off"]).split(",")))))
    nominal = robot_for(terrain)
    check = (point["controller"], point["h_des"], point["xdot_des"], nominal.source,
             extra.get("told_terrain", point["terrain"]), extra.get("parts_off", ""))
    if check not in checked:
        try:  # the controller's own checks (e.g. x-MP-II needs the Detailed Model)
            make_controller(point["controller"], nominal,
                            Targets(point["h_des"], point["xdot_des"]),
                            terrain=told_terrain(extra.get("told_terrain", ""), terrain),
                            **controller_options({**point, **extra}))
            checked[check] = None
        except ValueError as exc:
            checked[check] = f"{label}: controller = {point['controller']!r}: {exc}"
    if checked[check] is not None:
        raise StudyError(checked[check])
    return {**{c: point[c] for c in INPUT_COLUMNS[kind]},
            **{k: point[k] for k in ROBOT_KEYS if k in point}, **extra,
            **({"sample": values["sample"]} if "sample" in values else {})}


def told_terrain(told: str, terrain):
    """The terrain a controller that knows the terrain model is told (`told_terrain` in
    monopod.controllers.CONTROLLERS; make_controller hands it to those only): the preset
    `told` names, or the terrain simulated.

    Parameters
    ----------
    told : str
        A preset's name, or '' for the terrain simulated.
    terrain : Terrain
        The terrain simulated.

    Returns
    -------
    Terrain
    """
    return make_terrain(told) if told else terrain


def _simulated_robot(values: dict, nominal, label: str):
    """The robot a simulate point runs: `nominal` with the point's robot_* values."""
    changes = {ROBOT_KEYS[k][0]: _number(values, k, label) for k in ROBOT_KEYS if k in values}
    if not changes:
        return nominal
    if nominal is not TABLE4_ROBOT:
        raise StudyError(f"{label}: {sorted(changes)[0]}: the robot_* keys change the "
                         "Detailed Model's robot (Table 4); the terrain is rigid")
    for key in ROBOT_KEYS:
        if key in values:
            try:
                nominal.with_(**{ROBOT_KEYS[key][0]: changes[ROBOT_KEYS[key][0]]})
            except ValueError as exc:
                raise StudyError(f"{label}: {key} = {values[key]!r}: {exc}") from None
    return nominal.with_(**changes, source="Table 4, changed")


def _sensor_values(values: dict, label: str) -> dict:
    """The sensor keys a point sets, checked (σ >= 0, seed an integer in [0, 2^63 - 1])."""
    out = {}
    for key in SENSOR_KEYS:
        if key in values:
            out[key] = _number(values, key, label)
            if out[key] < 0.0:
                raise StudyError(f"{label}: {key} = {out[key]} must be >= 0 "
                                 f"({POINT_KEYS[key]})")
    if "sensor_seed" in values:
        seed = values["sensor_seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise StudyError(f"{label}: sensor_seed = {seed!r} must be an integer in "
                             f"[0, {MAX_SEED}]")
        out["sensor_seed"] = int(seed)
    return out


def sensor_noise(point: dict):
    """The SensorNoise of a resolved point (monopod.sim.sensors), or None without one.

    Parameters
    ----------
    point : dict
        A resolved simulate point; its sensor_* σ's (m, m/s, deg, deg/s, J) and sensor_seed.

    Returns
    -------
    SensorNoise or None
        None when no σ is set above 0.
    """
    sigmas = {SENSOR_KEYS[k]: point.get(k, 0.0) for k in SENSOR_KEYS}
    if not any(sigmas.values()):
        return None
    return SensorNoise.from_degrees(**sigmas, seed=int(point.get("sensor_seed", 0)))
