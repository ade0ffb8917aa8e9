"""Physical parameters as frozen dataclasses, with the paper's presets.

Units are SI throughout: kg, m, s, N, N/m, Ns/m, Nm, rad. Every field is checked at
construction; a non-physical value raises ValueError naming the field and its range.
Presets carry their source (Table 3, Table 4, Fig. 2, Fig. 4, Fig. 6).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import KW_ONLY, dataclass, field, replace

import numpy as np

G = 9.81  # m/s², gravitational acceleration used throughout the paper


def is_real_number(value) -> bool:
    """Whether `value` is a finite real number: an int or float, or a numpy integer or
    floating scalar; never a boolean (True is not 1 m)."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)) and math.isfinite(value))


def _check(name: str, value: float, lo: float = 0.0, *, strict: bool = True,
           hi: float = math.inf) -> float:
    """The value as a float; ValueError unless lo < value (or <= if not strict) <= hi."""
    ok = is_real_number(value)
    if ok:
        ok = (value > lo if strict else value >= lo) and value <= hi
    if not ok:
        left = "(" if strict else "["
        right = "]" if math.isfinite(hi) else ")"
        raise ValueError(f"{name} = {value!r} is outside its valid range {left}{lo}, {hi}{right}")
    return float(value)


def _checked(instance, name: str, **bounds) -> None:
    """Check the field `name` of a frozen dataclass and store it as a float (a numpy
    float32 would otherwise carry single precision into the model)."""
    object.__setattr__(instance, name, _check(name, getattr(instance, name), **bounds))


@dataclass(frozen=True)
class DetailedModelParams:
    """Detailed Model robot (Section 4, Fig. 8).

    Parameters
    ----------
    M : float
        Body mass (kg).
    m_l : float
        Leg mass (kg).
    I_l : float
        Leg inertia about its CoM (kg m²).
    L : float
        Leg free length (m).
    k : float
        Leg spring (N/m).
    b_l : float
        Leg damping (Ns/m, ≥ 0).
    b_h : float
        Hip damping (Nms/rad, ≥ 0).
    tau_max : float
        Hip torque limit (Nm).
    g : float
        Gravity (m/s²).
    source : str
        Where the numbers come from (not compared).
    """

    M: float
    m_l: float
    I_l: float
    L: float
    k: float
    b_l: float
    b_h: float
    tau_max: float
    g: float = G
    source: str = field(default="user", compare=False)

    def __post_init__(self) -> None:
        for name in ("M", "m_l", "I_l", "L", "k", "tau_max", "g"):
            _checked(self, name)
        for name in ("b_l", "b_h"):
            _checked(self, name, strict=False)

    def vector(self) -> list[float]:
        """Parameter vector in the order of the manifest's `param_names` for dm_terms."""
        return [self.M, self.m_l, self.I_l, self.L, self.k, self.b_l, self.b_h, self.g]

    def with_(self, **changes) -> DetailedModelParams:
        """A copy with the given fields changed (checked again)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class SimpleModelParams:
    """Simple Model robot (Section 2): a body on a massless leg.

    Parameters
    ----------
    m_b : float
        Body mass (kg).
    L : float
        Leg free length (m).
    k : float
        Leg spring (N/m).
    b : float
        Leg damping (Ns/m, ≥ 0).
    g : float
        Gravity (m/s²).
    source : str
        Where the numbers come from (not compared).
    """

    m_b: float
    L: float
    k: float
    b: float
    g: float = G
    source: str = field(default="user", compare=False)

    def __post_init__(self) -> None:
        for name in ("m_b", "L", "k", "g"):
            _checked(self, name)
        _checked(self, "b", strict=False)

    def vector(self) -> list[float]:
        """Parameter vector in the order of the manifest's `param_names` for the SM."""
        return [self.m_b, self.L, self.k, self.b, self.g]


def constant(value: float) -> Callable[[int], float]:
    """A function a(i) or β(i) of (20) that does not depend on the impact instance i.

    Parameters
    ----------
    value : float

    Returns
    -------
    callable
        i -> value.
    """
    return lambda i: value


@dataclass(frozen=True)
class Terrain:
    """Ground model (Section 3).

    Friction and (unless rigid) stiffness have no defaults; every field after `name` is a
    keyword argument.

    Parameters
    ----------
    name : str
    mu_s, mu_c : float
        Static and Coulomb friction coefficients (-, mu_c ≤ mu_s).
    model : {"rigid", "hunt_crossley", "viscoplastic"}
        The SM's revolute foot, (16)-(17), or (18)-(22).
    k_g : float, optional
        Ground stiffness (N/m^n), required unless rigid.
    c_a : float
        Damping factor of (17) (s/m): b_g = 1.5 c_a k_g.
    n : float
        Force exponent (-, ≥ 1; 1.5 Hertzian).
    a, beta : callable
        The functions a(i), β(i) of (20) of the impact instance i ≥ 1 (-); with a = 0 or
        β = 0 the model is plain Hunt–Crossley.
    fixed_lambda : float, optional
        If set, every impact uses λ_c = 1 and λ_r = fixed_lambda (-, ≥ 1; Fig. 4).
    source : str
        Where the numbers come from (not compared).
    """

    name: str
    _: KW_ONLY
    mu_s: float
    mu_c: float
    model: str = "viscoplastic"
    k_g: float | None = None
    c_a: float = 0.2
    n: float = 1.5
    a: Callable[[int], float] = field(default=constant(0.0), compare=False)
    beta: Callable[[int], float] = field(default=constant(1.0), compare=False)
    fixed_lambda: float | None = None
    source: str = field(default="user", compare=False)

    MODELS = ("rigid", "hunt_crossley", "viscoplastic")

    def __post_init__(self) -> None:
        if self.model not in self.MODELS:
            raise ValueError(f"model = {self.model!r} must be one of {self.MODELS}")
        if self.model != "rigid":
            if self.k_g is None:
                raise ValueError(f"k_g is required for a {self.model} terrain (N/m^n, > 0)")
            _checked(self, "k_g")
            _checked(self, "c_a", strict=False)
            _checked(self, "n", lo=1.0, strict=False)
        _checked(self, "mu_s", strict=False)
        _checked(self, "mu_c", strict=False)
        if self.mu_c > self.mu_s:
            raise ValueError(f"mu_c = {self.mu_c} must not exceed mu_s = {self.mu_s}")
        if self.fixed_lambda is not None:
            _checked(self, "fixed_lambda", lo=1.0, strict=False)
        for i in (1, 2, 3):  # early errors; lambda_r checks every instance it is asked for
            self.lambda_r(i)

    @property
    def b_g(self) -> float:
        """Ground damping of (17), b_g = 1.5 c_a k_g (Ns/m per m^n)."""
        return 1.5 * self.c_a * self.k_g

    def lambda_r(self, i: int) -> float:
        """Eq. (20): λ_r^i = 1 + a(i) (1 − exp(−i β(i))).

        Parameters
        ----------
        i : int
            The impact instance, ≥ 1.

        Returns
        -------
        float
            λ_r^i (-); fixed_lambda when set.

        Raises
        ------
        ValueError
            When a(i) or β(i) is negative or λ_r^i < λ_r^{i−1} = λ_c^i, which (19) forbids
            (the terrain cannot soften by being compressed again).
        """
        if self.fixed_lambda is not None:
            return self.fixed_lambda
        if i < 1:
            raise ValueError(f"impact instance i = {i} must be >= 1")
        _check(f"a({i})", float(self.a(i)), strict=False)
        _check(f"beta({i})", float(self.beta(i)), strict=False)
        lam, lam_c = self._eq20(i), (1.0 if i == 1 else self._eq20(i - 1))
        if lam < lam_c:
            raise ValueError(f"lambda_r({i}) = {lam:g} from a({i}), beta({i}) is below "
                             f"lambda_c({i}) = lambda_r({i - 1}) = {lam_c:g}; Eq. (19) needs "
                             "lambda_r >= lambda_c")
        return lam

    def _eq20(self, i: int) -> float:
        return 1.0 + self.a(i) * (1.0 - math.exp(-i * self.beta(i)))  # Eq. (20)

    def with_(self, **changes) -> Terrain:
        """A copy with the given fields changed (checked again)."""
        return replace(self, **changes)


def permanent_deformation(base: Terrain, max_lambda: float) -> Terrain:
    """A ground that keeps a crater, as in Fig. 12: (20) with a(i) = max_lambda − 1, β(i) = 1.

    Parameters
    ----------
    base : Terrain
        The ground (e.g. a Table-3 terrain) whose stiffness, damping and friction are kept.
    max_lambda : float
        The ratio λ_r approaches with every impact on the same spot (-, ≥ 1).

    Returns
    -------
    Terrain
        A viscoplastic terrain named "<base>, max lambda <max_lambda>".
    """
    _check("max_lambda", max_lambda, lo=1.0, strict=False)
    return replace(base, name=f"{base.name}, max lambda {max_lambda:g}", model="viscoplastic",
                   a=constant(max_lambda - 1.0), beta=constant(1.0),
                   source="Fig. 12: a(i) = max lambda - 1, beta = 1")


# --- presets ------------------------------------------------------------------------

TABLE4_ROBOT = DetailedModelParams(M=4.0, m_l=0.5, I_l=0.00325, L=0.3, k=12000.0, b_l=3.0,
                                   b_h=0.2, tau_max=4.0, source="Table 4")

FIG2_ROBOT = SimpleModelParams(m_b=4.0, L=0.30, k=12000.0, b=3.0, source="Fig. 2 (Section 2)")

SOFT = Terrain("soft", k_g=80_000.0, mu_s=0.5, mu_c=0.4, source="Table 3")
MODERATE = Terrain("moderate", k_g=200_000.0, mu_s=0.6, mu_c=0.5, source="Table 3")
STIFF = Terrain("stiff", k_g=400_000.0, mu_s=0.7, mu_c=0.6, source="Table 3")
RIGID = Terrain("rigid", model="rigid", mu_s=1.0, mu_c=1.0,
                source="Section 2: foot as a revolute joint, no slip")
TABLE3_TERRAINS = {t.name: t for t in (SOFT, MODERATE, STIFF)}

# Fig. 4: 1 kg ball from 0.5 m on k_g = 8e4 N/m with a fixed λ per run.
FIG4_GROUND = Terrain("fig4", k_g=80_000.0, mu_s=1.0, mu_c=1.0, fixed_lambda=1.0,
                      source="Fig. 4")
FIG4_LAMBDAS = (1.0, 1.2, 1.5, 2.0, 3.0)

# Figs. 5-6: two-body drop from 1 cm on k_g = 1e6 N/m, (20) with a = 0.5, β = 1.
FIG6_GROUND = Terrain("fig6", k_g=1.0e6, mu_s=1.0, mu_c=1.0, a=constant(0.5),
                      beta=constant(1.0), source="Figs. 5-6")


# --- terrains by name or by value (the CLI's --terrain, study files) ---------------------
TERRAIN_PRESETS = ("soft", "moderate", "stiff", "rigid")
"""Terrain names: Table 3's three grounds and the Simple Model's rigid ground."""
CUSTOM_TERRAIN_KEYS = {"kg": "k_g", "k_g": "k_g", "mu_s": "mu_s", "mu_c": "mu_c", "c_a": "c_a",
                       "n": "n", "max_lambda": "max_lambda"}
"""Custom-terrain keys (kg is k_g's short name) -> Terrain fields (max_lambda: see
make_terrain)."""


def make_terrain(preset: str | None = None, **values: float) -> Terrain:
    """A terrain from a preset name and/or values.

    Parameters
    ----------
    preset : one of TERRAIN_PRESETS, or None for a custom terrain, which starts from Table 3's
        moderate ground (its friction and damping) and needs kg.
    values : CUSTOM_TERRAIN_KEYS: kg (N/m^n), mu_s, mu_c (-), c_a (s/m), n (-) override the
        preset's; max_lambda (-, >= 1) adds permanent deformation as in Fig. 12
        (permanent_deformation); 1 (the default) is none.

    Returns
    -------
    Terrain (the preset object itself when no value is given); ValueError naming the key on
    bad input.
    """
    unknown = sorted(set(values) - set(CUSTOM_TERRAIN_KEYS))
    if unknown:
        raise ValueError(f"terrain keys {unknown} are not known; keys are "
                         f"{sorted(CUSTOM_TERRAIN_KEYS)}")
    fields_ = {CUSTOM_TERRAIN_KEYS[k]: float(v) for k, v in values.items()}
    max_lambda = fields_.pop("max_lambda", 1.0)
    if preset is None:
        if "k_g" not in fields_:
            raise ValueError("a custom terrain needs kg (ground stiffness k_g in N/m^n)")
        base = MODERATE.with_(name="custom", source="custom values", **fields_)
    elif preset == "rigid":
        if values:
            raise ValueError(f"terrain = 'rigid' takes no values (got {sorted(values)})")
        return RIGID
    elif preset in TABLE3_TERRAINS:
        base = TABLE3_TERRAINS[preset]
        if fields_:
            base = base.with_(source=f"{base.source}, changed: {sorted(fields_)}", **fields_)
    else:
        raise ValueError(f"terrain = {preset!r} must be one of {TERRAIN_PRESETS}")
    return permanent_deformation(base, max_lambda) if max_lambda != 1.0 else base


def parse_terrain(text: str) -> Terrain:
    """A preset name (TERRAIN_PRESETS) or custom key=value pairs such as
    'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2' (make_terrain's keys and defaults)."""
    if text in TERRAIN_PRESETS:
        return make_terrain(text)
    if "=" not in text:
        raise ValueError(f"terrain = {text!r} must be one of {TERRAIN_PRESETS} or "
                         "key=value pairs such as 'kg=150000,mu_s=0.6,mu_c=0.5,max_lambda=2'")
    values: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in CUSTOM_TERRAIN_KEYS:
            raise ValueError(f"terrain item {item!r}: keys are {sorted(CUSTOM_TERRAIN_KEYS)}")
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"terrain {key} = {value!r} is not a number") from None
        same = [k for k in values if CUSTOM_TERRAIN_KEYS[k] == CUSTOM_TERRAIN_KEYS[key]]
        if same:
            raise ValueError(f"terrain = {text!r}: {key} repeats {same[0]} (one value per "
                             "parameter)")
        values[key] = number
    if not {"kg", "k_g"} & set(values):
        raise ValueError(f"terrain = {text!r}: a custom terrain needs kg=<stiffness in N/m^n>")
    return make_terrain(None, **values)
