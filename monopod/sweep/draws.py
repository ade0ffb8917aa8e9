"""The [random] table of a study file (monopod.sweep.spec): the laws of the drawn keys,
checked, and the draws of every sample of a point, seeded per sample and key (the module
docstring of monopod.sweep.spec)."""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from monopod.params import TABLE3_TERRAINS, make_terrain
from monopod.sim.sensors import MAX_SEED
from monopod.sweep.keys import (
    EXTRA_DEFAULTS,
    EXTRA_KEYS,
    FLAG_KEYS,
    KIND_KEYS,
    SENSOR_KEYS,
    TERRAIN_KEYS,
    TEXT_KEYS,
    StudyError,
)

DISTRIBUTIONS = ("uniform", "loguniform", "normal")
RANDOM_KEYS = ("samples", "seed")
MAX_SAMPLES = 1_000_000
MAX_TRUNCATION_TRIES = 1000


@dataclass(frozen=True)
class RandomDraws:
    """A checked [random] table: `samples` draws per point, seeded by `seed`; `draws` maps
    each drawn key to its distribution (the table as written, checked), in the file's order.
    """

    samples: int
    seed: int
    draws: dict

    def generator(self, sample: int, key: str) -> np.random.Generator:
        """The Generator of `key` in sample `sample`: SeedSequence(seed, spawn_key=(sample,
        crc32(key))), the same whatever else is drawn, in whatever order."""
        sequence = np.random.SeedSequence(self.seed, spawn_key=(sample, zlib.crc32(key.encode())))
        return np.random.default_rng(sequence)

    def samples_for(self, values: dict, where: str) -> list[dict]:
        """The drawn values of every sample of a point whose own values are `values`.

        Parameters
        ----------
        values : dict
            The point's keys before the draws (its nominal values).
        where : str
            How messages name the table.

        Returns
        -------
        list of dict
            Per sample: the drawn keys, `sample`, and for a point with a sensor model and no
            sensor_seed of its own a drawn `sensor_seed`; a drawn terrain value on a preset
            turns the point into the preset's values with the draws (`terrain` None).
        """
        nominal = {key: _nominal(values, key, f"{where} {key}") for key in self.draws}
        preset = values.get("terrain")
        expand = (preset in TABLE3_TERRAINS
                  and any(k in TERRAIN_KEYS and k != "max_lambda" for k in self.draws))
        seeded = "sensor_seed" not in values and any(
            k in SENSOR_KEYS for k in (*values, *self.draws))
        out = []
        for sample in range(self.samples):
            drawn = {"sample": sample}
            if expand:
                base = TABLE3_TERRAINS[preset]
                drawn.update(terrain=None, kg=base.k_g, mu_s=base.mu_s, mu_c=base.mu_c,
                             c_a=base.c_a, n=base.n)
            for key, law in self.draws.items():
                if "scale_with" not in law:
                    drawn[key] = self._draw(sample, key, law, nominal[key],
                                            f"{where} {key} (sample {sample})")
            for key, law in self.draws.items():
                if "scale_with" in law:
                    other = law["scale_with"]
                    if nominal[other] == 0.0:
                        raise StudyError(f"{where} {key}: scale_with = {other!r}, whose "
                                         "nominal value is 0 (no factor)")
                    drawn[key] = nominal[key] * drawn[other] / nominal[other]
            if seeded:
                state = np.random.SeedSequence(
                    self.seed, spawn_key=(sample, zlib.crc32(b"sensor_seed"))).generate_state(
                        1, np.uint64)
                drawn["sensor_seed"] = int(state[0] >> np.uint64(1))
            out.append(drawn)
        return out

    def _draw(self, sample: int, key: str, law: dict, nominal: float, where: str) -> float:
        rng = self.generator(sample, key)
        dist = law["dist"]
        if dist in ("uniform", "loguniform"):
            low, high = ((nominal * law["factor"][0], nominal * law["factor"][1])
                         if "factor" in law else (law["low"], law["high"]))
            if not low < high:
                raise StudyError(f"{where}: low {low:g} must be below high {high:g} (the "
                                 f"nominal value is {nominal:g})")
            if dist == "uniform":
                return float(low + (high - low) * rng.random())
            if not low > 0.0:
                raise StudyError(f"{where}: a loguniform law needs low > 0 (low = {low:g}; "
                                 f"the nominal value is {nominal:g})")
            return float(math.exp(math.log(low) + (math.log(high) - math.log(low))
                                  * rng.random()))
        mean = law.get("mean", nominal)
        sd = law["sd"] if "sd" in law else law["sd_factor"] * abs(nominal)
        if not sd > 0.0:
            raise StudyError(f"{where}: sd = {sd:g} must be > 0 (the nominal value is "
                             f"{nominal:g})")
        low, high = law.get("low", -math.inf), law.get("high", math.inf)
        for _ in range(MAX_TRUNCATION_TRIES):   # truncated: drawn again until inside
            value = float(mean + sd * rng.standard_normal())
            if low <= value <= high:
                return value
        raise StudyError(f"{where}: {MAX_TRUNCATION_TRIES} normal draws (mean {mean:g}, sd "
                         f"{sd:g}) all fell outside [{low:g}, {high:g}]")


DRAW_FIELDS = {"uniform": ("low", "high", "factor"), "loguniform": ("low", "high", "factor"),
               "normal": ("mean", "sd", "sd_factor", "low", "high")}
"""The fields each law takes besides `dist`."""


def random_spec(table: dict, kind: str, where: str) -> RandomDraws:
    """Check a [random] table.

    Parameters
    ----------
    table : dict
        samples (integer >= 1), seed (integer >= 0) and per drawn key one law:
        {dist = "uniform" | "loguniform", low, high} (absolute bounds) or {dist, factor =
        [a, b]} (a to b times the point's nominal value); {dist = "normal", sd} or sd_factor
        (σ as a fraction of |nominal|), mean (default: the nominal), optional low, high (a
        truncated normal: drawn again until inside); {scale_with = "other key"}: the
        nominal value times the factor drawn for the other key (e.g. mu_c with mu_s).
    kind : str
        The study's kind: the numeric keys of its points may be drawn.
    where : str
        How messages name the table.

    Returns
    -------
    RandomDraws
        StudyError naming the key otherwise.
    """
    for key in RANDOM_KEYS:
        value = table.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise StudyError(f"{where} {key} = {value!r} must be an integer ("
                             + ("the draws per point" if key == "samples" else "the seed of "
                                "every draw") + ")")
    samples, seed = table["samples"], table["seed"]
    if not 1 <= samples <= MAX_SAMPLES:
        raise StudyError(f"{where} samples = {samples} must be in [1, {MAX_SAMPLES}]")
    if not 0 <= seed <= MAX_SEED:
        raise StudyError(f"{where} seed = {seed} must be in [0, {MAX_SEED}]")
    numeric = [k for k in (*KIND_KEYS[kind], *EXTRA_KEYS.get(kind, ()))
               if k not in TEXT_KEYS and k not in FLAG_KEYS and k != "sensor_seed"]
    draws = {k: v for k, v in table.items() if k not in RANDOM_KEYS}
    if not draws:
        raise StudyError(f"{where}: no key is drawn; give e.g. kg = {{dist = \"loguniform\", "
                         "factor = [0.5, 2.0]}")
    for key, law in draws.items():
        label = f"{where} {key}"
        if key not in numeric:
            raise StudyError(f"{label}: not a key that can be drawn; for kind {kind} they are "
                             f"{', '.join(numeric)}")
        if not isinstance(law, dict):
            raise StudyError(f"{label} = {law!r} must be a table such as {{dist = "
                             "\"uniform\", low = ..., high = ...}")
        if "scale_with" in law:
            other = law["scale_with"]
            if set(law) != {"scale_with"}:
                raise StudyError(f"{label}: scale_with takes no other field (got "
                                 f"{sorted(set(law) - {'scale_with'})})")
            if other not in draws or "scale_with" in draws[other] or other == key:
                raise StudyError(f"{label}: scale_with = {other!r} must name another key "
                                 "drawn from a law in this table")
            continue
        dist = law.get("dist")
        if dist not in DISTRIBUTIONS:
            raise StudyError(f"{label}: dist = {dist!r} must be one of "
                             f"{', '.join(DISTRIBUTIONS)} (or give scale_with)")
        unknown = sorted(set(law) - {"dist", *DRAW_FIELDS[dist]})
        if unknown:
            raise StudyError(f"{label}: {dist} takes {', '.join(DRAW_FIELDS[dist])}, not "
                             f"{unknown}")
        for field_ in set(law) - {"dist", "factor"}:
            value = law[field_]
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise StudyError(f"{label}: {field_} = {value!r} must be a finite number")
        if dist == "normal":
            if ("sd" in law) == ("sd_factor" in law):
                raise StudyError(f"{label}: a normal law takes sd or sd_factor (one of them)")
            if law.get("sd", law.get("sd_factor")) <= 0:
                raise StudyError(f"{label}: {'sd' if 'sd' in law else 'sd_factor'} must be > 0")
            if "low" in law and "high" in law and not law["low"] < law["high"]:
                raise StudyError(f"{label}: low = {law['low']} must be below high = "
                                 f"{law['high']}")
            continue
        if "factor" in law:
            factor = law["factor"]
            if not (isinstance(factor, list) and len(factor) == 2 and all(
                    isinstance(f, (int, float)) and not isinstance(f, bool)
                    and math.isfinite(f) for f in factor)):
                raise StudyError(f"{label}: factor = {factor!r} must be [low, high], two "
                                 "finite numbers (times the nominal value)")
            if "low" in law or "high" in law:
                raise StudyError(f"{label}: give factor or low and high, not both")
            if not factor[0] < factor[1]:
                raise StudyError(f"{label}: factor = {factor}: the first must be below the "
                                 "second")
            if dist == "loguniform" and not factor[0] > 0:
                raise StudyError(f"{label}: factor = {factor}: a loguniform law needs "
                                 "factors > 0")
        else:
            if "low" not in law or "high" not in law:
                raise StudyError(f"{label}: a {dist} law takes low and high, or factor = "
                                 "[a, b] (times the nominal value)")
            if not law["low"] < law["high"]:
                raise StudyError(f"{label}: low = {law['low']} must be below high = "
                                 f"{law['high']}")
            if dist == "loguniform" and not law["low"] > 0:
                raise StudyError(f"{label}: low = {law['low']}: a loguniform law needs "
                                 "low > 0")
    return RandomDraws(samples=samples, seed=seed,
                       draws={k: {f: (list(v) if f == "factor" else v) for f, v in law.items()}
                              for k, law in draws.items()})


def _nominal(values: dict, key: str, where: str) -> float:
    """The value `key` has at a point before any draw: its own, its preset's, Table 4's,
    the set point's (h0, xdot0) or the default (max_lambda 1, sensor σ's 0)."""
    if key in values:
        value = values[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise StudyError(f"{where}: the nominal value {value!r} must be a finite number")
        return float(value)
    preset = values.get("terrain")
    if key in TERRAIN_KEYS:
        if key == "max_lambda":
            return 1.0
        if preset in TABLE3_TERRAINS:
            return float(getattr(TABLE3_TERRAINS[preset], "k_g" if key == "kg" else key))
        if key == "kg":
            raise StudyError(f"{where}: kg is drawn, but the point has no nominal kg (set kg "
                             "or a terrain preset in [fixed])")
        return float(getattr(make_terrain(None, kg=1.0), key))   # the custom terrain's
    if key in ("h0", "xdot0"):
        return _nominal(values, {"h0": "h_des", "xdot0": "xdot_des"}[key], where)
    if key in EXTRA_DEFAULTS:
        return float(EXTRA_DEFAULTS[key])
    raise StudyError(f"{where}: drawn, but the point has no nominal value (set it in [fixed])")
