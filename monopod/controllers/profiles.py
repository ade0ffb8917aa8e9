"""Piecewise polynomials of time: the leg-angle references and feed-forward torques that a
`TorqueProgram` (monopod.controllers.base) may carry, which the simulator evaluates inside
its DAE, piece by piece.

Notation: s is the time (s) since the profile's origin (for a program: the foot-off that
started it, or the touchdown); breakpoints s_0 < s_1 < … < s_N; piece i on [s_i, s_{i+1})
is f(s) = Σ_k c_ik (s − s_i)^k, k = 0 … 3. Outside [s_0, s_N] f holds its end values,
f(s_0) before and the last piece's value at s_N after, with zero rate. The unit of f is the
profile's (rad for a reference, Nm for a torque); c_ik has that unit per s^k.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from monopod.params import is_real_number

MAX_COEFFICIENTS = 4
"""Coefficients of a piece at most: up to cubic."""


@dataclass(frozen=True, kw_only=True)
class PiecewisePolynomial:
    """A function of time made of polynomial pieces up to cubic (module docstring).

    Parameters
    ----------
    breakpoints : sequence of float
        s_0 < s_1 < … < s_N (s), finite, N >= 1.
    coefficients : sequence of sequences of float
        One row per piece (N rows), each of 1 to 4 finite coefficients c_i0, c_i1, … in
        increasing powers of (s − s_i); stored padded with zeros to 4.

    Raises
    ------
    ValueError
        Naming `breakpoints` or `coefficients` and what is wrong.
    """

    breakpoints: tuple[float, ...]
    coefficients: tuple[tuple[float, float, float, float], ...]

    def __post_init__(self) -> None:
        b = _floats(self.breakpoints, "breakpoints")
        if len(b) < 2:
            raise ValueError(f"PiecewisePolynomial.breakpoints = {self.breakpoints!r} must "
                             "hold at least two times (s)")
        if any(hi <= lo for lo, hi in pairwise(b)):
            raise ValueError(f"PiecewisePolynomial.breakpoints = {self.breakpoints!r} must "
                             "be strictly increasing (s)")
        rows = self.coefficients
        if isinstance(rows, (str, bytes)) or not isinstance(rows, (Sequence, np.ndarray)):
            raise ValueError(f"PiecewisePolynomial.coefficients = {rows!r} must be a "
                             "sequence of rows, one per piece")
        if len(rows) != len(b) - 1:
            raise ValueError(f"PiecewisePolynomial.coefficients has {len(rows)} rows: one per "
                             f"piece, {len(b) - 1} for {len(b)} breakpoints")
        padded = []
        for i, row in enumerate(rows):
            c = _floats(row, f"coefficients[{i}]")
            if not 1 <= len(c) <= MAX_COEFFICIENTS:
                raise ValueError(f"PiecewisePolynomial.coefficients[{i}] = {row!r} must hold "
                                 f"1 to {MAX_COEFFICIENTS} coefficients (constant to cubic)")
            padded.append(c + (0.0,) * (MAX_COEFFICIENTS - len(c)))
        object.__setattr__(self, "breakpoints", b)
        object.__setattr__(self, "coefficients", tuple(padded))

    # -- construction
    @classmethod
    def constant(cls, value: float) -> PiecewisePolynomial:
        """f(s) = value at every s (one constant piece on [0, 1] s, held outside it)."""
        return cls(breakpoints=(0.0, 1.0), coefficients=((value,),))

    @classmethod
    def linear(cls, times: Sequence[float], values: Sequence[float]) -> PiecewisePolynomial:
        """The piecewise-linear interpolant of `values` at `times` (s, strictly increasing).

        Parameters
        ----------
        times : sequence of float
            At least two times (s).
        values : sequence of float
            The profile's values there, one per time.
        """
        t, v = _samples(times, values, "values")
        h = np.diff(t)
        return cls(breakpoints=tuple(t), coefficients=tuple(zip(v[:-1], np.diff(v) / h,
                                                                  strict=True)))

    @classmethod
    def hermite(cls, times: Sequence[float], values: Sequence[float],
                rates: Sequence[float]) -> PiecewisePolynomial:
        """The piecewise-cubic Hermite interpolant: `values` and `rates` (per s) at `times`
        (s, strictly increasing); continuous with its first derivative.

        Parameters
        ----------
        times : sequence of float
            At least two times (s).
        values, rates : sequence of float
            The profile's values and time derivatives there, one each per time.
        """
        t, v = _samples(times, values, "values")
        _, r = _samples(times, rates, "rates")
        h = np.diff(t)
        slope = np.diff(v) / h
        c2 = (3.0 * slope - 2.0 * r[:-1] - r[1:]) / h
        c3 = (r[:-1] + r[1:] - 2.0 * slope) / h ** 2
        return cls(breakpoints=tuple(t), coefficients=tuple(zip(v[:-1], r[:-1], c2, c3,
                                                                  strict=True)))

    def shifted(self, offset: float) -> PiecewisePolynomial:
        """The profile plus `offset` (in the profile's unit)."""
        return PiecewisePolynomial(breakpoints=self.breakpoints,
                                   coefficients=tuple((c[0] + offset, *c[1:])
                                                      for c in self.coefficients))

    def advanced(self, dt: float) -> PiecewisePolynomial:
        """g(s) = f(s + dt): the profile with its origin moved dt (s) later, as a program
        restarted dt after its start sees it."""
        return PiecewisePolynomial(breakpoints=tuple(b - dt for b in self.breakpoints),
                                   coefficients=self.coefficients)

    # -- evaluation
    def __call__(self, s):
        """f(s) (s in seconds; a float or an array of them)."""
        return self._evaluate(s, derivative=False)

    def rate(self, s):
        """df/ds (per s) at s (a float or an array); zero outside [s_0, s_N]."""
        return self._evaluate(s, derivative=True)

    def end_value(self) -> float:
        """f(s_N): the last piece's value at the last breakpoint, held after it."""
        return horner(self.coefficients[-1], self.breakpoints[-1] - self.breakpoints[-2])

    def _evaluate(self, s, derivative: bool):
        s_arr = np.asarray(s, dtype=float)
        b = np.asarray(self.breakpoints)
        c = np.asarray(self.coefficients)
        i = np.clip(np.searchsorted(b, s_arr, side="right") - 1, 0, len(c) - 1)
        ds = s_arr - b[i]
        if derivative:
            out = c[i, 1] + ds * (2.0 * c[i, 2] + ds * 3.0 * c[i, 3])
            out = np.where((s_arr < b[0]) | (s_arr >= b[-1]), 0.0, out)
        else:
            out = c[i, 0] + ds * (c[i, 1] + ds * (c[i, 2] + ds * c[i, 3]))
            out = np.where(s_arr < b[0], c[0, 0], out)
            out = np.where(s_arr >= b[-1], self.end_value(), out)
        return float(out) if out.ndim == 0 else out


def horner(c: Sequence[float], s: float) -> float:
    """c_0 + s (c_1 + s (c_2 + s c_3)) for the 4 coefficients c (the DAE's own order)."""
    return c[0] + s * (c[1] + s * (c[2] + s * c[3]))


def _floats(values, name: str) -> tuple[float, ...]:
    """`values` (a sequence or a 1-D array) as a tuple of finite floats, else a ValueError
    naming `name`."""
    if isinstance(values, np.ndarray):
        values = values.tolist() if values.ndim == 1 else None
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise ValueError(f"PiecewisePolynomial.{name} = {values!r} must be a sequence of "
                         "finite numbers")
    bad = [v for v in values if not is_real_number(v)]
    if bad:
        raise ValueError(f"PiecewisePolynomial.{name} = {values!r} must hold finite numbers, "
                         f"not {bad[0]!r}")
    return tuple(float(v) for v in values)


def _samples(times, values, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) as float arrays of one length, at least two strictly increasing times
    (ValueError naming the field)."""
    t = np.asarray(_floats(times, "breakpoints"))
    v = np.asarray(_floats(values, name))
    if v.shape != t.shape:
        raise ValueError(f"PiecewisePolynomial: {len(v)} {name} for {len(t)} times; one each")
    if t.size < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError(f"PiecewisePolynomial.breakpoints = {tuple(t)!r} must be at least two "
                         "strictly increasing times (s)")
    return t, v
