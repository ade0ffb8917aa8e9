"""The sensor model: Gaussian noise on what a controller is told, never on the physics.

A controller sees the world through the `StanceMeasurement` it gets at each foot-off
(controllers.base). With `SimOptions.sensor_noise` set, the simulator hands it a copy with
independent, zero-mean Gaussian errors added to each sensed quantity; the state the
simulator integrates, the events, the recorded result and the gait books stay the true
ones. σ per kind of quantity, in SI units except where the name says otherwise:

=====================  ================================================================
SensorNoise field      quantities of the StanceMeasurement
=====================  ================================================================
length_m (m)           l, x_ft, y_ft at touchdown and at foot-off (q_td[0, 2, 3],
                       q_lo[0, 2, 3]); the body position body_pos_lo; y_body_min; the
                       stride, as the difference of the footholds told at this foot-off
                       and the one before
speed_mps (m/s)        l̇, ẋ_ft, ẏ_ft at touchdown and at foot-off; body_vel_lo
angle_rad (rad)        γ at touchdown and at foot-off (q_td[1], q_lo[1])
angular_rate_radps     γ̇ at touchdown and at foot-off (qdot_td[1], qdot_lo[1])
energy_j (J)           each work integral: ground_work_*, leg/hip_damping_*,
                       actuator_work_*
=====================  ================================================================

Times (t_td, t_lo, t_prev_lo, slip_duration) are exact: the controller's clock is the
simulator's. A touchdown is read once: the foot-offs of one stance (a rebound the
controller rejects, then the liftoff) see the same touchdown errors. Draws come from
numpy's Generator seeded with `seed`, in a fixed order per foot-off, so a run is
reproducible; a σ of 0 leaves its quantities untouched (all σ 0: bit-identical to no
noise).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from monopod.controllers.base import StanceMeasurement
from monopod.params import is_real_number

ENERGY_FIELDS = ("ground_work_normal", "ground_work_tangential", "leg_damping_stance",
                 "hip_damping_stance", "leg_damping_flight", "hip_damping_flight",
                 "actuator_work_flight", "actuator_work_stance")
"""The StanceMeasurement's work integrals (J), each given its own error of σ energy_j."""
MAX_SEED = 2**63 - 1
"""The largest seed (an int64, as numpy's generators take it): of the sensor model and of a
study's [random] draws."""


@dataclass(frozen=True, kw_only=True)
class SensorNoise:
    """σ of the zero-mean Gaussian errors on what a controller measures (module docstring).

    Parameters
    ----------
    length_m : float
        Lengths and positions (m), >= 0.
    speed_mps : float
        Linear rates (m/s), >= 0.
    angle_rad : float
        The leg angle γ (rad), >= 0 (`from_degrees` takes degrees).
    angular_rate_radps : float
        The leg's rate γ̇ (rad/s), >= 0.
    energy_j : float
        Each work integral (J), >= 0.
    seed : int
        Seed of the run's noise (numpy.random.default_rng), in [0, 2**63 - 1].
    """

    length_m: float = 0.0
    speed_mps: float = 0.0
    angle_rad: float = 0.0
    angular_rate_radps: float = 0.0
    energy_j: float = 0.0
    seed: int = 0

    SIGMAS = ("length_m", "speed_mps", "angle_rad", "angular_rate_radps", "energy_j")

    def __post_init__(self) -> None:
        for name in self.SIGMAS:
            value = getattr(self, name)
            if not is_real_number(value) or value < 0.0:
                raise ValueError(f"SensorNoise.{name} = {value!r} must be a finite number "
                                 ">= 0")
            object.__setattr__(self, name, float(value))
        seed = self.seed
        if (not isinstance(seed, (int, np.integer)) or isinstance(seed, (bool, np.bool_))
                or not 0 <= seed <= MAX_SEED):
            raise ValueError(f"SensorNoise.seed = {seed!r} must be an integer in "
                             f"[0, {MAX_SEED}]")
        object.__setattr__(self, "seed", int(seed))

    @classmethod
    def from_degrees(cls, *, angle_deg: float = 0.0, angular_rate_degps: float = 0.0,
                     **others) -> SensorNoise:
        """The same with the angle's σ in degrees and its rate's in degrees per second."""
        for name, value in (("angle_deg", angle_deg), ("angular_rate_degps",
                                                       angular_rate_degps)):
            if not is_real_number(value):
                raise ValueError(f"SensorNoise {name} = {value!r} must be a finite number")
        return cls(angle_rad=math.radians(angle_deg),
                   angular_rate_radps=math.radians(angular_rate_degps), **others)

    @property
    def silent(self) -> bool:
        """Whether every σ is 0 (the controller is told the truth)."""
        return all(getattr(self, name) == 0.0 for name in self.SIGMAS)

    def model(self) -> SensorModel | None:
        """A fresh SensorModel for one run (its own Generator), or None when `silent`."""
        return None if self.silent else SensorModel(self)


class SensorModel:
    """The noise of one run: perturbs each StanceMeasurement as the module docstring says.

    Parameters
    ----------
    noise : SensorNoise
    """

    def __init__(self, noise: SensorNoise):
        self.noise = noise
        self.rng = np.random.default_rng(noise.seed)
        n = noise
        self._q_sigma = np.array([n.length_m, n.angle_rad, n.length_m, n.length_m])
        self._qdot_sigma = np.array([n.speed_mps, n.angular_rate_radps, n.speed_mps,
                                     n.speed_mps])
        self._touchdown: tuple[float, np.ndarray, np.ndarray] | None = None
        self._foothold_error = 0.0   # the x_ft error told at the previous foot-off (m)

    def _errors(self, sigma: np.ndarray) -> np.ndarray:
        """Errors of σ `sigma` (one standard normal drawn per entry, whatever its σ, so the
        stream's layout does not depend on which σ are 0)."""
        return sigma * self.rng.standard_normal(sigma.shape)

    @staticmethod
    def _add(value: np.ndarray, error: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        """The value plus the error where σ > 0; the value itself (bit for bit) where σ = 0."""
        return np.where(sigma > 0.0, value + error, value)

    def measure(self, m: StanceMeasurement) -> StanceMeasurement:
        """What the controller is told of the true measurement `m` (a new object)."""
        n = self.noise
        if self._touchdown is None or self._touchdown[0] != m.t_td:
            self._touchdown = (m.t_td, self._errors(self._q_sigma),
                               self._errors(self._qdot_sigma))
        _, q_td_error, qdot_td_error = self._touchdown
        q_lo_error, qdot_lo_error = self._errors(self._q_sigma), self._errors(self._qdot_sigma)
        length, speed = np.full(2, n.length_m), np.full(2, n.speed_mps)
        pos_error, vel_error = self._errors(length), self._errors(speed)
        y_min_error = self._errors(np.array([n.length_m]))
        energy = np.full(len(ENERGY_FIELDS), n.energy_j)
        energy_error = self._errors(energy)
        works = self._add(np.array([getattr(m, f) for f in ENERGY_FIELDS]), energy_error,
                          energy)
        stride_error = q_lo_error[2] - self._foothold_error   # two footholds told, differenced
        self._foothold_error = q_lo_error[2]
        return dataclasses.replace(
            m,
            stride=m.stride + stride_error if n.length_m > 0.0 else m.stride,
            q_td=self._add(m.q_td, q_td_error, self._q_sigma),
            qdot_td=self._add(m.qdot_td, qdot_td_error, self._qdot_sigma),
            q_lo=self._add(m.q_lo, q_lo_error, self._q_sigma),
            qdot_lo=self._add(m.qdot_lo, qdot_lo_error, self._qdot_sigma),
            body_pos_lo=self._add(m.body_pos_lo, pos_error, length),
            body_vel_lo=self._add(m.body_vel_lo, vel_error, speed),
            y_body_min=float(self._add(np.array([m.y_body_min]), y_min_error,
                                       np.array([n.length_m]))[0]),
            **{f: float(w) for f, w in zip(ENERGY_FIELDS, works, strict=True)})
