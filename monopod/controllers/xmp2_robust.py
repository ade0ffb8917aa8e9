"""Robust x-MP-II: the paper's controller (Section 4, Table 2) with what it needs to keep
its promise on the Detailed Model: an energy aimed at the apex, the exact touchdown root,
a gait-to-gait correction, physical guards and target shaping.

It keeps x-MP-II's structure and sensor-only contract: at every foot-off it sees the
measured stance of gait j−1 (StanceMeasurement) and the nominal robot, never the terrain,
and returns a touchdown angle for the height, one constant stance torque from an energy
balance, the slip compensation (c) and the false-liftoff rejection (51). What it adds
(each part measured in reproduction/REPORT.md: map_xmp2_ablation, fig10, fig12, stability):

The energies E_des, E_lo are Table 2's (45), (46) (generated xmp2_stance_torque_full with
m_l = 0): the full energies (43), (44), which count the leg, bought no accepted point and
no fewer falls on the map (map_xmp2_ablation) and were dropped.

1. `apex_aim`: the energy is aimed at the apex, not at liftoff: (47) brings the energy at
   liftoff to E_des, and the flight after it loses the hip damping net of the flight PD's
   work before the apex. The flight losses measured in the previous gait are booked once
   more.
2. `exact_root`: the touchdown angle is the exact root of (41) by Newton, started from the
   closed form (42), on the generated xmp2_touchdown_residual: (38) with (35), (36) exact;
   the prediction of the liftoff speed includes the vertical work of the stance torque (the
   −τ l⁻¹ s_γ term of (2), along the predicted stance), so that the angle does not fight the
   torque for height. `stance_speed`: the stance's sweep rate ω = ẋ/L of (10) is taken at
   its mean forward speed, halfway between the predicted apex speed of the flight now
   starting (the speed the stance starts with) and the speed target (47) drives it to by
   liftoff; (41) as printed takes ẋ_des. After a start that loses speed (0.95 -> 0.78 m/s in
   the first gait at k_g 5e4, 0.36 m, 1.0 m/s) the angle for ẋ_des was too steep for the
   speed the robot had: it braked every stance, the apex overshot and the speed ran down to
   0.44 m/s with the torque saturated.
3. `integral_correction`: a gait-to-gait integral correction of what the models miss: at
   every liftoff the apex of the flight that starts is predicted from the measured liftoff
   state (the flight PD (5) on the derived model, the nominal robot: `predicted_flight`);
   its height error trims the height the angle aims at, its energy error the energy target
   of (47).
4. `guards`, `low_speed`: where (50)'s leg sweep γ_lo − γ_td vanishes (hopping in place, low
   speed) the torque divides by a floor sweep; where Newton finds no root of (41) the closed
   form (or the former angle) is used; every angle is kept within a band about the neutral
   point of (6), (9), so that a large angle asked for at low speed cannot brake the robot
   into a fall. Below LOW_SPEED_MPS the angle blends into foot placement for speed ((6)-(9)
   with an integral term): the energy balance cannot steer a speed near zero; the stance
   torque is bounded there (LOW_SPEED_TORQUE_FRACTION), but not so far that the short
   low-speed sweep cannot pay the ground's loss.
5. `target_shaping`: when (47) asks for more than τ_max gait after gait, the apex target is
   lowered (then the speed target) towards the nearest gait the actuator can hold; the gait
   is flagged `unreachable` in `gait_log` until the set point is back within reach.
6. `first_program`: the first program, before any stance is measured, places the foot at the
   neutral point for a stance on soft ground (INITIAL_STANCE_TIME_S), not at (42) for the
   nominal stance of rigid ground: too small a first angle on soft ground loses the apex
   below L at once; its stance torque pays part of the ground's loss
   (FIRST_TORQUE_FRACTION), which a passive first stance leaves the actuator to repay over
   many gaits. Within FIRST_TORQUE_CLEARANCE_M of L the first stance is passive and its
   angle steeper (PASSIVE_FIRST_STANCE_TIME_S): it trades forward speed for height.
7. `mean_speed_aim`: the speed it holds is the stride's mean forward speed (what the
   acceptance judges): the apex speed it aims at is the target less the difference between
   the last gait's mean speed, measured by its footholds, and the apex speed it predicted
   for that gait's flight. 1 cm above the leg length the leg still swings through the apex
   and that difference is 0.05-0.14 m/s (`_correct_speed_offset`).

Each part is a step of `on_foot_off` and a field of RobustParts, which turns it off (for
the ablation, map_xmp2_ablation in reproduction/REPORT.md); the sweep floor of 5 and the
fall-back where (41) has no root are not parts: without them there is no number.

On the Simple Model (rigid ground, massless leg, no torque limit) the same algorithm runs
with m_l = I_l = 0 and no flight losses.

Notation as in base.py: q = [l, γ, x_ft, y_ft] (m, rad, m, m); energies J; torques Nm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import casadi as ca
import numpy as np

from monopod import functions
from monopod.controllers import closed_forms
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import (
    KeepsProgramOverShortContacts,
    RobotConstants,
    apex_estimate,
    ballistic_apex,
    ground_dissipation,
    short_contact,
    stance_damping,
)
from monopod.controllers.raibert import RAIBERT_KX
from monopod.params import DetailedModelParams, SimpleModelParams

HEIGHT_GAIN = 0.5
"""Integral gain of the apex-height correction (−, per gait): the height aim moves by this
fraction of the predicted apex's error at every gait."""
ENERGY_GAIN = 0.5
"""Integral gain of the apex-energy correction (−, per gait)."""
CORRECTION_LIMIT_M = 0.005
"""Bound on the height correction (m): the steady corrections are 1-2 mm; a correction
wound up (to 20 mm) while the energy was short made the angle brake the robot into a fall
once the energy came back (hopping at 0.15 m/s, 0.33 m on moderate ground)."""
CORRECTION_LIMIT_J = 1.0
"""Bound on the energy correction (J)."""
SWEEP_FLOOR_RAD = 0.05
"""Smallest |γ_lo − γ_td| (rad) the energy balance divides by, (50)'s guard: below it a
constant torque cannot put the energy into the stance (hopping in place)."""
ANGLE_BAND_RAD = math.radians(5.0)
"""The touchdown angle stays within this band about the neutral point of (6), (9) (rad)."""
NEWTON_TOL_RAD = 1e-10
NEWTON_MAX_ITER = 30
LOW_SPEED_TORQUE_FRACTION = 0.7
"""At ẋ_des = 0 the stance torque is bounded by this fraction of τ_max, rising linearly to
τ_max at LOW_SPEED_MPS: (50) over the floor sweep asks for τ_max at every low-speed gait, and
its forward push, over the sweep it makes itself, puts more work in than asked. Measured on
the 351-point map's fall points (31, k_g 5e4-1.6e5 at ẋ_des <= 0.5 m/s): falls 27 at 0.4,
15 at 0.55, 9 at 0.7 and 0.8, 14 at 1.0; no fall at 40 other points at 0.7."""
SHAPE_AFTER = 2
"""Consecutive saturated programs before the targets are shaped."""
RELAX_FRACTION = 0.85
"""The shaped targets move back towards the set point while the unsaturated |τ_s| is below
this fraction of the torque bound (τ_max, or the low-speed bound)."""
RELAX_HEIGHT_M = 0.002
"""Largest step of the shaped apex target per gait, away from h_des or back (m)."""
RELAX_SPEED_MPS = 0.02
"""Largest step of the shaped speed target per gait, away from ẋ_des or back (m/s)."""
SPEED_OFFSET_GAIN = 0.7
"""Low-pass gain, per gait, of the apex speed aimed at above the set point (-): the stride's
mean speed, which the acceptance judges, differs from its apex speed by the leg's swing
through the apex (0.1 m/s and more 1 cm above the leg length)."""
SPEED_OFFSET_LIMIT_MPS = 0.3
"""Bound of that correction (m/s)."""
LOW_SPEED_MPS = 0.4
"""Below this |ẋ_des| (m/s) the touchdown angle blends into foot placement for speed, (6)-(9)
with an integral term: the energy ½ m ẋ² the balance (47) steers by has no slope at ẋ = 0,
so it cannot hold a low speed, let alone its sign (hopping in place)."""
PLACEMENT_GAIN_S = RAIBERT_KX
"""Proportional foot-placement gain of (7) (s), Raibert's."""
PLACEMENT_INTEGRAL_S = 0.5 * RAIBERT_KX
"""Integral foot-placement gain (s per gait): the offset the constant stance torque needs."""
INITIAL_STANCE_TIME_S = 0.11
"""Stance time (s) the first touchdown angle assumes on the Detailed Model: the median stance
on the softest ground of the map (k_g 5e4 N/m^1.5; 0.07-0.09 s on k_g 5e5). (42) with the
nominal Δt_s = 0.5 T_n = 0.057 s asked 4.5 deg at 0.8 m/s; on k_g 5e4 the first stance then
lasted 0.13 s, swept the leg to -14 deg, lost the apex below L and the robot fell before
its first gait at every ẋ_des >= 0.6 m/s, h_des 0.31 m. Too large an angle on stiff ground
only brakes the first stance."""
PASSIVE_FIRST_STANCE_TIME_S = 0.14
"""Stance time (s) the first touchdown angle assumes where the first stance is passive (h_des
within FIRST_TORQUE_CLEARANCE_M of L): a steeper first angle, which brakes the first stance
and turns forward speed into height. On the softest ground of the map at 0.31 m the apex
fell to 0.301 m after the first stance with INITIAL_STANCE_TIME_S and the robot fell within
three gaits at k_g 5e4, 0.5 m/s (max λ 2) and 0.8 m/s (max λ 3), points where the OCP
envelope has a stride; it now holds them. On stiff ground (k_g 5e5, 0.31 m, 0.7-1.0 m/s at
max λ 2-3) the braked first stance makes the gait settle after more than 8 gaits."""
FIRST_TORQUE_FRACTION = 0.5
"""The first stance torque (before any stance is measured) on the Detailed Model, as a
fraction of τ_max, pushing forward, at |ẋ_des| >= LOW_SPEED_MPS: a passive first stance
loses a gait's worth of the ground's loss (1.1 m/s to 0.78 m/s on k_g 1.6e5, max λ 2,
0.335 m), which the actuator, 0.5-1 Nm above the steady torque, repays over 6-9 gaits.
On the map's points inside the OCP envelope (summary.json `map_xmp2.xmp2_robust.envelope`)
it settles sooner and is accepted at more points, with no new fall; 1.0 gives the same
count. Below LOW_SPEED_MPS
(foot placement steers the speed) the first stance stays passive: a push scaled with the
speed made the robot fall at k_g 5e4, max λ 3, 0.335 m, 0.3 m/s (first apex speed 0.39
instead of 0.25 m/s)."""
FIRST_TORQUE_CLEARANCE_M = 0.02
"""The first stance torque only where h_des exceeds L by this much (m): the forward push
lowers the first apex (0.301 -> 0.298 m on k_g 5e4 at h_des 0.31 m), and with 1 cm of
clearance the robot fell in its second stance on the softest ground of the map."""
HEIGHT_CLEARANCE_M = 0.01
"""The shaped apex target stays this far above the leg length plus the last foot height (m)."""


@dataclass(frozen=True, kw_only=True)
class RobustParts:
    """Which parts of the robust controller are on (the module docstring's numbers); each
    off falls back to what Table 2 does there. For measuring what each part buys
    (reproduction/REPORT.md, map_xmp2_ablation).

    apex_aim (1): off, (47) aims at the liftoff (the flight losses booked once).
    exact_root (2): off, the angle is the closed form (42), without the torque's work.
    stance_speed (2): off, ω of (10) at the speed target, as printed.
    integral_correction (3): off, no gait-to-gait correction of height aim and energy.
    guards (4): off, the angle is not held in the band about the neutral point.
    low_speed (4): off, no foot placement and no torque bound below LOW_SPEED_MPS.
    target_shaping (5): off, the set point is aimed at however saturated the torque.
    first_program (6): off, the first program is (42) for the nominal stance, passive.
    mean_speed_aim (7): off, the apex speed aimed at is the speed target.
    """

    apex_aim: bool = True
    exact_root: bool = True
    stance_speed: bool = True
    integral_correction: bool = True
    guards: bool = True
    low_speed: bool = True
    target_shaping: bool = True
    first_program: bool = True
    mean_speed_aim: bool = True

    def __post_init__(self) -> None:
        for part in self.parts():
            if not isinstance(getattr(self, part), bool):
                raise ValueError(f"RobustParts.{part} = {getattr(self, part)!r} must be "
                                 "True or False")

    @classmethod
    def parts(cls) -> tuple[str, ...]:
        """The parts' names, in the module docstring's order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def without(cls, *parts: str) -> RobustParts:
        """All parts on but `parts`; ValueError naming an unknown part."""
        unknown = sorted(set(parts) - set(cls.parts()))
        if unknown:
            raise ValueError(f"parts = {unknown} are not parts of xmp2_robust; its parts are "
                             f"{', '.join(cls.parts())}")
        return cls(**{part: False for part in parts})


@dataclass(frozen=True)
class _Stance:
    """What the measured stance of gait j−1 gives the program (Table 2 step 2): Δt_s (28)
    (s), k', b' (27), (31) (N/m, Ns/m), E_gdis + E_damp,s (32), (33) (J), the flight losses
    booked again (hip and leg damping less the flight PD's work, J), (37) (m), y_ft,lo (m)
    and the slip torque of (c) (Nm)."""

    time: float
    k_eq: float
    b_eq: float
    loss: float
    flight_booked: float
    y_apex: float
    y_ft_lo: float
    slip_torque: float


@dataclass(frozen=True, kw_only=True)
class RobustStep:
    """What the robust controller computed at one accepted foot-off (the program of the gait
    that starts there): its public per-gait log, `XMP2RobustController.gait_log`.

    Times s, angles rad, energies J, torques Nm, heights m, speeds m/s.
    """

    t_lo: float
    stance_time: float       # Δt_s^{j−1}, (28)
    k_eq: float              # k', (27)
    b_eq: float              # b', (31)
    h_aim: float             # apex target the angle aims at: shaped h + height correction
    xdot_target: float       # shaped speed target
    xdot_stance: float       # forward speed of ω = ẋ/L (10) in (41): the stance's mean
    h_target: float          # shaped apex target
    gamma_closed_form: float  # (42), NaN outside its domain
    gamma_root: float        # exact root of (41) with the torque's work, NaN if none
    gamma_td: float          # the angle commanded (after the guards)
    angle_guarded: bool      # no root, or the root was outside the band about the neutral point
    E_des: float             # (45) at the shaped targets
    E_lo: float              # (46)
    flight_booked: float     # hip + leg damping − PD work over the last flight, booked again
    energy_correction: float  # integral correction of the energy target
    height_correction: float  # integral correction of the height aim
    E_m_s: float             # stance work asked for, (47) aimed at the apex
    sweep: float             # the sweep (50) divides by (after the floor guard)
    tau_unsaturated: float
    tau_s: float             # bounded: τ_max, or the low-speed bound
    saturated: bool          # |tau_unsaturated| beyond that bound
    unreachable: bool        # the targets are shaped below the set point
    slip_duration: float     # Table 2 (c)


_TOUCHDOWN_RESIDUAL = functions.PerThread()


def touchdown_residual() -> ca.Function:
    """(41) as a residual of γ_td with its derivative: the generated xmp2_touchdown_residual
    (derive/xmp2.py: ẏ(Δt_s) of (38) with (35), (36) exact and the vertical work of the
    stance torque, against (40) at (39)) and its generated Jacobian in γ_td; built once per
    thread (functions.PerThread).

    Inputs: gamma_td (rad) and M_eq, k_eq, b_eq, L, g, xdot_des, h_des, dt_stance,
    y_apex_est, y_ft_lo, tau_s, slip_torque, slip_duration (as in the manifest). Outputs:
    residual (m/s) and d_residual (m/s/rad).
    """
    return _TOUCHDOWN_RESIDUAL.get("touchdown_residual", _touchdown_residual)


def _touchdown_residual() -> ca.Function:
    f = closed_forms.generated("xmp2_touchdown_residual")
    names = [f.name_in(i) for i in range(f.n_in())]
    args = [ca.MX.sym(n) for n in names]
    residual = f(*args)
    return ca.Function("touchdown_residual", args,
                       [residual, ca.jacobian(residual, args[0])], names,
                       ["residual", "d_residual"])


def predicted_flight(robot: DetailedModelParams, x0: np.ndarray,
                     program: TorqueProgram) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body's height (m), vertical and forward speed (m/s) along the flight from the
    liftoff state x0 = [q, q̇] under `program`'s flight PD (5) saturated at τ_max, on the
    nominal robot (the controller's model of itself): the generated dm_flight_prediction
    (derive/flight.py, the derived model (26) in flight)."""
    _, y, ydot, xdot = functions.load("dm_flight_prediction")(
        x0, [program.gamma_td, program.kp, program.kd], robot.vector(), robot.tau_max)
    return tuple(np.asarray(v).ravel() for v in (y, ydot, xdot))


def newton_touchdown_angle(start: float, **inputs: float) -> tuple[float, int]:
    """The root of touchdown_residual() nearest `start` (rad) by Newton's method.

    Parameters
    ----------
    start : float
        First guess (rad), e.g. the closed form (42).
    **inputs : float
        The residual's inputs but gamma_td (see touchdown_residual).

    Returns
    -------
    gamma_td : float
        The root (rad), NaN if Newton leaves the residual's domain (NaN residual), stalls
        or does not converge in NEWTON_MAX_ITER iterations, or ends beyond ±60°.
    iterations : int
    """
    f = touchdown_residual()
    args = [inputs[f.name_in(i)] for i in range(1, f.n_in())]
    gamma = float(start)
    for it in range(1, NEWTON_MAX_ITER + 1):
        res, dres = (float(v) for v in f(gamma, *args))
        if not (math.isfinite(res) and math.isfinite(dres)) or dres == 0.0:
            return math.nan, it
        step = max(-0.1, min(0.1, res / dres))
        gamma -= step
        if abs(step) < NEWTON_TOL_RAD:
            return (gamma if abs(gamma) < math.radians(60.0) else math.nan), it
    return math.nan, NEWTON_MAX_ITER


class XMP2RobustController(KeepsProgramOverShortContacts, Controller):
    """Robust x-MP-II (module docstring). `gait_log` records every accepted foot-off
    (RobustStep), `rejected` counts rebounds, `grazes` short contacts in flight.

    Parameters
    ----------
    robot : DetailedModelParams or SimpleModelParams
        The nominal robot (masses kg, leg m, spring N/m, τ_max Nm).
    parts : RobustParts
        Which of the module docstring's parts are on (default: all).
    """

    name = "xmp2_robust"

    def __init__(self, robot: DetailedModelParams | SimpleModelParams, *,
                 parts: RobustParts = RobustParts()):
        if not isinstance(parts, RobustParts):
            raise ValueError(f"parts = {parts!r} must be a RobustParts")
        self.parts = parts
        self.robot = RobotConstants.of(robot)
        dm = isinstance(robot, DetailedModelParams)
        self.leg_mass = robot.m_l if dm else 0.0          # the SM's leg is massless
        self._robot_params = robot if dm else None
        self.gait_log: list[RobustStep] = []
        self.rejected = 0
        self.grazes = 0
        self._program: TorqueProgram | None = None
        self._aimed: Targets | None = None       # shaped targets of the current gait
        self._set_point: Targets | None = None   # the set point they were shaped from
        self._height_correction = 0.0            # m
        self._energy_correction = 0.0            # J
        self._placement_correction = 0.0         # m, foot placement at low speed
        self._speed_offset = 0.0                 # m/s, apex speed aimed above the set point
        self._apex_speed_predicted = math.nan    # m/s, of the flight in progress
        self._saturated_run = 0
        self._last_saturated = False

    MEMORY = ("height_correction_m", "energy_correction_J", "placement_correction_m",
              "speed_offset_mps", "apex_speed_predicted_mps")
    """Names of `memory()`: the state the controller carries from gait to gait besides its
    program (the integral corrections, the mean-speed aim and what it is updated from)."""

    def memory(self) -> np.ndarray:
        """The gait-to-gait state besides the program, in the order of MEMORY (m, J, m,
        m/s, m/s)."""
        return np.array([self._height_correction, self._energy_correction,
                         self._placement_correction, self._speed_offset,
                         self._apex_speed_predicted])

    def set_memory(self, values) -> None:
        """Set the state `memory()` returns (for a perturbation of the closed loop)."""
        (self._height_correction, self._energy_correction, self._placement_correction,
         self._speed_offset, self._apex_speed_predicted) = (float(v) for v in values)

    @property
    def steps(self) -> list[RobustStep]:
        """`gait_log` under XMP2Controller's name, for the x-MP-II studies (t_lo, gamma_td,
        tau_unsaturated as there)."""
        return self.gait_log

    # --- measurements -------------------------------------------------------------------
    def predicted_apex(self, m: StanceMeasurement, program: TorqueProgram) -> tuple[float, float]:
        """Body apex height (m) and forward speed (m/s) of the flight that starts at this
        foot-off under `program`'s flight PD: predicted from the measured liftoff state by
        predicted_flight (DM) or ballistically, (37) (SM, whose massless leg does not act in
        flight). NaN if the body does not reach an apex within the prediction."""
        if self._robot_params is None:
            return ballistic_apex(m.body_pos_lo[1], m.body_vel_lo[1], self.robot.g), \
                float(m.body_vel_lo[0])
        y, ydot, xdot = predicted_flight(self._robot_params,
                                         np.concatenate([m.q_lo, m.qdot_lo]), program)
        y0, ydot0 = float(m.body_pos_lo[1]), float(m.body_vel_lo[1])
        y, ydot = np.concatenate([[y0], y]), np.concatenate([[ydot0], ydot])
        xdot = np.concatenate([[float(m.body_vel_lo[0])], xdot])
        down = np.flatnonzero(ydot <= 0.0)
        if down.size == 0:
            return math.nan, math.nan
        k = int(down[0])
        if k == 0:
            return y0, xdot[0]
        w = ydot[k - 1] / (ydot[k - 1] - ydot[k])   # linear interpolation of ẏ = 0
        return (float(y[k - 1] + w * (y[k] - y[k - 1])),
                float(xdot[k - 1] + w * (xdot[k] - xdot[k - 1])))

    # --- pieces ---------------------------------------------------------------------------
    def equivalent_params(self, stance_time: float, dl_max: float,
                          stance_loss: float) -> tuple[float, float]:
        """k', b' (N/m, Ns/m) from Eqs. (27), (30), (31) (generated)."""
        out = closed_forms.call("xmp2_equivalent_params", M_eq=self.robot.mass,
                                dt_stance=stance_time, dl_max=dl_max, E_loss=stance_loss)
        return out["k_eq"], out["b_eq"]

    def closed_form_angle(self, k_eq: float, b_eq: float, xdot: float, h_aim: float,
                          stance_time: float, y_apex_est: float, y_ft_lo: float) -> float:
        """(42) (rad, generated); NaN outside its domain or where |r/R| > 1 (no root)."""
        r = self.robot
        if not (y_apex_est > r.L and h_aim > r.L + y_ft_lo and b_eq ** 2 < 4.0 * r.mass * k_eq):
            return math.nan
        out = closed_forms.call(
            "xmp2_touchdown_angle", M_eq=r.mass, k_eq=k_eq, b_eq=b_eq, L=r.L, g=r.g,
            xdot_des=xdot, h_des=h_aim, dt_stance=stance_time, y_apex_est=y_apex_est,
            y_ft_lo=y_ft_lo)
        return out["gamma_td"] if abs(out["r_over_R"]) <= 1.0 else math.nan

    def energies(self, m: StanceMeasurement, targets: Targets,
                 gamma_td: float) -> tuple[float, float]:
        """E_des^j (45) at `targets` with the new γ_td (rad) and E_lo^{j−1} (46) (J): the
        generated (43), (44) with the leg's mass left out (m_l = 0), as Table 2."""
        r = self.robot
        out = closed_forms.call(
            "xmp2_stance_torque_full", M=r.mass, m_l=0.0, I_l=r.I_l, k=r.k, L=r.L,
            g=r.g, xdot_des=targets.xdot_des, h_des=targets.h_des, gamma_td=gamma_td,
            l_lo=float(m.q_lo[0]), gamma_lo=float(m.q_lo[1]), y_ft_lo=float(m.q_lo[3]),
            ldot_lo=float(m.qdot_lo[0]), gammadot_lo=float(m.qdot_lo[1]),
            xdot_ft_lo=float(m.qdot_lo[2]), ydot_ft_lo=float(m.qdot_lo[3]),
            gamma_td_prev=float(m.q_td[1]), E_gdis=0.0, E_damp=0.0, E_mf=0.0)
        return out["E_des"], out["E_lo"]  # its tau_s output is not used

    def guarded_sweep(self, m: StanceMeasurement, xdot: float) -> float:
        """The sweep γ_lo^{j−1} − γ_td^{j−1} of (50) (rad), at least SWEEP_FLOOR_RAD in
        size; a vanishing sweep takes the sign of forward hopping (γ decreases in stance),
        backward only for ẋ < 0: in place the torque then always pushes forward, and the
        sweep it makes has that sign (a sign taken from the measured sweep flipped the
        torque from gait to gait)."""
        sweep = float(m.q_lo[1] - m.q_td[1])
        if abs(sweep) >= SWEEP_FLOOR_RAD:
            return sweep
        return (1.0 if xdot < 0.0 else -1.0) * SWEEP_FLOOR_RAD

    def neutral_angle(self, xdot: float, stance_time: float) -> float:
        """The neutral touchdown angle (rad) of (6), (9): the foot placed half the stance's
        travel ahead of the hip, at the forward speed xdot (m/s) and stance time (s)."""
        return math.asin(max(-0.9, min(0.9, xdot * stance_time / (2.0 * self.robot.L))))

    def placement_angle(self, xdot_lo: float, xdot_apex: float, xdot_des: float,
                        stance_time: float) -> float:
        """Foot placement for speed (rad): the neutral point (6) at the liftoff speed plus
        the proportional (7) and integral offsets on the apex speed error, through (8), (9)."""
        offset = (xdot_lo * stance_time / 2.0 + PLACEMENT_GAIN_S * (xdot_apex - xdot_des)
                  + self._placement_correction)
        return math.asin(max(-0.9, min(0.9, offset / self.robot.L)))

    # --- the controller ---------------------------------------------------------------------
    def initial_program(self, targets: Targets) -> TorqueProgram:
        """The first program, before any stance is measured. On the Simple Model (rigid
        ground), or with `first_program` off: (42) with the nominal k, b, Δt_s = 0.5 T_n,
        apex at h_des, and τ_s = 0 (the passive gait of (50)). On the Detailed Model
        (compliant ground of unknown stiffness): the neutral point (6), (9) of ẋ_des for a
        stance of INITIAL_STANCE_TIME_S, and a forward stance torque of
        FIRST_TORQUE_FRACTION τ_max (Nm; none below LOW_SPEED_MPS) for the ground's loss;
        within FIRST_TORQUE_CLEARANCE_M of L a passive stance, at the neutral point for
        PASSIVE_FIRST_STANCE_TIME_S."""
        r = self.robot
        _check_targets(targets, r.L)
        self._aimed = self._set_point = targets
        first = self._robot_params is not None and self.parts.first_program
        gamma, tau0 = math.nan, 0.0
        if first and targets.h_des - r.L < FIRST_TORQUE_CLEARANCE_M:
            stance_time = PASSIVE_FIRST_STANCE_TIME_S
        elif first:
            stance_time = INITIAL_STANCE_TIME_S
            if abs(targets.xdot_des) >= LOW_SPEED_MPS:
                tau0 = -math.copysign(FIRST_TORQUE_FRACTION * r.tau_max, targets.xdot_des)
        else:
            stance_time = 0.5 * r.natural_period
            gamma = self.closed_form_angle(r.k, r.b, targets.xdot_des, targets.h_des,
                                           stance_time, targets.h_des, 0.0)
        if not math.isfinite(gamma):
            gamma = self.neutral_angle(targets.xdot_des, stance_time)
        self._program = TorqueProgram(gamma_td=gamma, stance_torque=tau0)
        return self._program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """The next program (module docstring): its parts in order, each a method below.

        A rebound is rejected (None; a graze keeps the program), Table 2 step 1 and (51).
        Otherwise the apex of the flight starting now is predicted, the integral
        corrections and the mean-speed aim are updated from it, the targets of this gait
        are shaped, and the measured stance gives k', b' (27)-(33); then the touchdown angle
        γ_td (rad) and the stance torque τ_s (Nm) of the apex-aimed energy (47), (50), the
        low-speed placement, the angle band, the torque bound, and the shaping of the next
        targets."""
        r = self.robot
        _check_targets(targets, r.L)
        contact = short_contact(m, r)
        if contact is not None:
            return self._answer_short_contact(contact)
        previous = self._program if self._program is not None else self.initial_program(targets)
        h_apex, v_apex = self.predicted_apex(m, previous)
        if math.isfinite(h_apex):
            self._correct(h_apex, v_apex)
        self._correct_speed_offset(m, v_apex)
        aim = self._aim(targets, float(m.q_lo[3]))
        stance = self._stance(m)
        step = self._angle_and_torque(m, aim, stance, v_apex, previous)
        step = self._low_speed_placement(m, aim, stance, v_apex, step)
        step = self._angle_band(m, aim, stance, step)
        step = self._bound_torque(step)
        step = self._shape_targets(step, float(m.q_lo[3]))
        self.gait_log.append(step)
        self._program = TorqueProgram(gamma_td=step.gamma_td, stance_torque=step.tau_s,
                                      slip_torque=stance.slip_torque,
                                      slip_duration=step.slip_duration)
        return self._program

    # --- the steps of on_foot_off -----------------------------------------------------------
    def _aim(self, targets: Targets, y_ft_lo: float) -> Targets:
        """The targets the program aims at: the (shaped) targets with the mean-speed aim's
        offset added to the speed."""
        aim = self._shaped(targets, y_ft_lo)
        return replace(aim, xdot_des=aim.xdot_des + self._speed_offset)

    def _stance(self, m: StanceMeasurement) -> _Stance:
        """Table 2 step 2: Δt_s (28), Δl_max (29), E_gdis (32), E_damp,s (33); k', b' (27),
        (31); the flight losses booked again; the slip compensation (c)."""
        r = self.robot
        E_gdis, E_damp_s = ground_dissipation(m), stance_damping(m)
        k_eq, b_eq = self.equivalent_params(m.stance_time, r.L - m.y_body_min,
                                            E_gdis + E_damp_s)
        slip = m.slip_duration
        return _Stance(
            time=m.stance_time, k_eq=k_eq, b_eq=b_eq, loss=E_gdis + E_damp_s,
            flight_booked=m.hip_damping_flight + m.leg_damping_flight - m.actuator_work_flight,
            y_apex=apex_estimate(m, r.g), y_ft_lo=float(m.q_lo[3]),
            slip_torque=-r.tau_max if slip > 0.0 and math.isfinite(r.tau_max) else 0.0)

    def _torque_for(self, m: StanceMeasurement, aim: Targets, stance: _Stance, sweep: float,
                    gamma: float) -> tuple[float, float, float, float]:
        """(E_des, E_lo, E_m,s (J), τ (Nm)) at the angle γ_td (rad): (45), (46), the energy
        of (47) aimed at the apex (the flight losses of gait j−1 booked for the flight after
        the coming liftoff too; once with `apex_aim` off) and (50) over `sweep` (rad)."""
        E_des, E_lo = self.energies(m, aim, gamma)                           # (45), (46)
        flights = 2.0 if self.parts.apex_aim else 1.0
        E_m_s = ((E_des - E_lo) + stance.loss + flights * stance.flight_booked
                 + self._energy_correction)                                  # (47)
        return E_des, E_lo, E_m_s, E_m_s / sweep                             # (50)

    def _angle_and_torque(self, m: StanceMeasurement, aim: Targets, stance: _Stance,
                          v_apex: float, previous: TorqueProgram) -> RobustStep:
        """The touchdown angle and the unbounded stance torque: (42), then with `exact_root`
        Newton on (41) with the stance torque's work (generated xmp2_touchdown_residual),
        and the torque (47), (50) at that angle; two rounds, as they depend on each other
        through (45). ω = ẋ/L of (10) in (38)-(41) at the stance's mean forward speed
        (`stance_speed`): halfway between the apex speed of the flight now starting and the
        speed target the torque drives it to by liftoff."""
        r = self.robot
        h_aim = aim.h_des + self._height_correction
        sweep = self.guarded_sweep(m, aim.xdot_des)
        xdot_stance = aim.xdot_des
        if self.parts.stance_speed and math.isfinite(v_apex):
            xdot_stance = 0.5 * (v_apex + aim.xdot_des)
        closed = self.closed_form_angle(stance.k_eq, stance.b_eq, xdot_stance, h_aim,
                                        stance.time, stance.y_apex, stance.y_ft_lo)  # (42)
        start = closed if math.isfinite(closed) else previous.gamma_td
        tau, root = previous.stance_torque, closed
        for _ in range(2):
            if self.parts.exact_root:
                root, _ = newton_touchdown_angle(
                    start, M_eq=r.mass, k_eq=stance.k_eq, b_eq=stance.b_eq, L=r.L, g=r.g,
                    xdot_des=xdot_stance, y_apex_est=stance.y_apex, dt_stance=stance.time,
                    h_des=h_aim, y_ft_lo=stance.y_ft_lo, tau_s=r.saturate(tau),
                    slip_torque=stance.slip_torque, slip_duration=m.slip_duration)
            gamma = root if math.isfinite(root) else start
            E_des, E_lo, E_m_s, tau = self._torque_for(m, aim, stance, sweep, gamma)
        return RobustStep(
            t_lo=m.t_lo, stance_time=stance.time, k_eq=stance.k_eq, b_eq=stance.b_eq,
            h_aim=h_aim, xdot_target=aim.xdot_des, xdot_stance=xdot_stance,
            h_target=aim.h_des, gamma_closed_form=closed, gamma_root=root, gamma_td=gamma,
            angle_guarded=not math.isfinite(root), E_des=E_des, E_lo=E_lo,
            flight_booked=stance.flight_booked, energy_correction=self._energy_correction,
            height_correction=self._height_correction, E_m_s=E_m_s, sweep=sweep,
            tau_unsaturated=tau, tau_s=tau, saturated=False, unreachable=False,
            slip_duration=m.slip_duration)

    def _low_speed_placement(self, m: StanceMeasurement, aim: Targets, stance: _Stance,
                             v_apex: float, step: RobustStep) -> RobustStep:
        """With `low_speed`, below LOW_SPEED_MPS the angle blends linearly in |ẋ| into foot
        placement for speed ((6)-(9) with an integral term), the torque recomputed at it."""
        blend = self._blend(aim.xdot_des)
        if blend >= 1.0 or not math.isfinite(v_apex):
            return step
        gamma = blend * step.gamma_td + (1.0 - blend) * self.placement_angle(
            float(m.body_vel_lo[0]), v_apex, aim.xdot_des, stance.time)
        return self._at_angle(m, aim, stance, step, gamma, gamma_root=gamma)

    def _angle_band(self, m: StanceMeasurement, aim: Targets, stance: _Stance,
                    step: RobustStep) -> RobustStep:
        """With `guards`, the angle is held within ANGLE_BAND_RAD of the neutral point (6),
        (9) at the liftoff speed, the torque recomputed at the bounded angle."""
        if not self.parts.guards:
            return step
        neutral = self.neutral_angle(float(m.body_vel_lo[0]), stance.time)
        lo, hi = neutral - ANGLE_BAND_RAD, neutral + ANGLE_BAND_RAD
        if step.angle_guarded or not lo <= step.gamma_root <= hi:
            return self._at_angle(m, aim, stance, step, min(hi, max(lo, step.gamma_td)),
                                  angle_guarded=True)
        return step

    def _at_angle(self, m: StanceMeasurement, aim: Targets, stance: _Stance, step: RobustStep,
                  gamma: float, **changes) -> RobustStep:
        E_des, E_lo, E_m_s, tau = self._torque_for(m, aim, stance, step.sweep, gamma)
        return replace(step, gamma_td=gamma, E_des=E_des, E_lo=E_lo, E_m_s=E_m_s,
                       tau_unsaturated=tau, **changes)

    def _blend(self, xdot: float) -> float:
        """1 above LOW_SPEED_MPS (or with `low_speed` off), |ẋ| / LOW_SPEED_MPS below."""
        return 1.0 if not self.parts.low_speed else min(1.0, abs(xdot) / LOW_SPEED_MPS)

    def _torque_limit(self, xdot: float) -> float:
        """τ_max, bounded below LOW_SPEED_MPS to LOW_SPEED_TORQUE_FRACTION τ_max at ẋ = 0
        (`low_speed`) (Nm)."""
        return self.robot.tau_max * max(self._blend(xdot), LOW_SPEED_TORQUE_FRACTION)

    def _bound_torque(self, step: RobustStep) -> RobustStep:
        """The stance torque within the bound of _torque_limit; saturated if beyond it."""
        limit = self._torque_limit(step.xdot_target)
        tau = step.tau_unsaturated
        saturated = abs(tau) > limit
        self._last_saturated = saturated
        self._saturated_run = self._saturated_run + 1 if saturated else 0
        return replace(step, tau_s=max(-limit, min(limit, tau)), saturated=saturated)

    def _shape_targets(self, step: RobustStep, y_ft_lo: float) -> RobustStep:
        """With `target_shaping`: after SHAPE_AFTER saturated programs in a row the targets
        of the next gait are lowered by the energy the bound cannot give; while the
        unsaturated torque is below RELAX_FRACTION of the bound they move back. The gait is
        flagged `unreachable` while its targets are below the set point."""
        if self.parts.target_shaping:
            limit = self._torque_limit(step.xdot_target)
            if step.saturated and self._saturated_run >= SHAPE_AFTER:
                self._lower_targets(abs(step.E_m_s) - limit * abs(step.sweep), y_ft_lo)
            elif not step.saturated and abs(step.tau_unsaturated) < RELAX_FRACTION * limit:
                self._relax_targets()
        return replace(step, unreachable=self._aimed != self._set_point)

    # --- corrections and shaping ----------------------------------------------------------
    def _correct(self, h_apex: float, v_apex: float) -> None:
        """Integral corrections from the predicted apex (m, m/s) against the targets it was
        aimed at: the height error trims the angle's aim, the apex-energy error the energy
        target (which does not wind up while the torque is saturated); at low speed the
        speed error trims the foot placement."""
        aimed = self._aimed
        m_total = self.robot.mass + self.leg_mass
        e_h = h_apex - aimed.h_des
        v_aimed = aimed.xdot_des + self._speed_offset   # not yet updated: this gait's aim
        e_E = m_total * (0.5 * (v_apex ** 2 - v_aimed ** 2) + self.robot.g * e_h)
        on = 1.0 if self.parts.integral_correction else 0.0
        self._height_correction = _clip(self._height_correction - on * HEIGHT_GAIN * e_h,
                                        CORRECTION_LIMIT_M)
        if self._blend(aimed.xdot_des) < 1.0:   # foot placement in use: integrate
            self._placement_correction = _clip(
                self._placement_correction + PLACEMENT_INTEGRAL_S * (v_apex - aimed.xdot_des),
                0.5 * self.robot.L)
        else:
            self._placement_correction = 0.0
        step = -on * ENERGY_GAIN * e_E
        if not (self._last_saturated and step > 0.0):
            self._energy_correction = _clip(self._energy_correction + step, CORRECTION_LIMIT_J)

    def _correct_speed_offset(self, m: StanceMeasurement, v_apex: float) -> None:
        """The apex speed aimed at above the set point: the gait's mean forward speed,
        measured by its footholds (StanceMeasurement.mean_speed), differs from the apex
        speed predicted for its flight by the leg's swing through the apex; that
        difference, as the last gait shows it (low-pass filtered by SPEED_OFFSET_GAIN,
        within ±SPEED_OFFSET_LIMIT_MPS), is taken off the apex speed aimed at, shaped or
        not. Updated above LOW_SPEED_MPS only (below it foot placement steers the speed)
        and after an unsaturated stance (a saturated one accelerates the body, and its mean
        speed differs from its apex speed for that reason too). v_apex is the apex speed
        (m/s) predicted for the flight starting now, kept for the next gait (memory)."""
        predicted, self._apex_speed_predicted = self._apex_speed_predicted, float(v_apex)
        sp, mean_speed = self._set_point, m.mean_speed
        if (not self.parts.mean_speed_aim or sp is None
                or not (math.isfinite(predicted) and math.isfinite(mean_speed))
                or self._last_saturated or abs(sp.xdot_des) < LOW_SPEED_MPS):
            return
        wanted = _clip(predicted - mean_speed, SPEED_OFFSET_LIMIT_MPS)
        self._speed_offset += SPEED_OFFSET_GAIN * (wanted - self._speed_offset)

    def _shaped(self, targets: Targets, y_ft_lo: float) -> Targets:
        """The targets of this gait: the set point, or its shaped version while it is out of
        reach (a new set point starts from itself)."""
        if targets != self._set_point:
            self._set_point, self._aimed, self._saturated_run = targets, targets, 0
        floor = self.robot.L + max(y_ft_lo, 0.0) + HEIGHT_CLEARANCE_M
        if self._aimed.h_des < floor < targets.h_des:
            self._aimed = replace(self._aimed, h_des=floor)
        return self._aimed

    def _lower_targets(self, shortfall: float, y_ft_lo: float) -> None:
        """Take the energy the actuator cannot give (J) from the apex target, down to the
        clearance floor, then from the speed target."""
        aim, m_total, g = self._aimed, self.robot.mass + self.leg_mass, self.robot.g
        floor = min(aim.h_des, self.robot.L + max(y_ft_lo, 0.0) + HEIGHT_CLEARANCE_M)
        h = max(floor, aim.h_des - min(shortfall / (m_total * g), RELAX_HEIGHT_M))
        rest = shortfall - m_total * g * (aim.h_des - h)
        v = aim.xdot_des
        if rest > 0.0 and h == floor:
            v = math.copysign(max(math.sqrt(max(v * v - 2.0 * rest / m_total, 0.0)),
                                  abs(v) - RELAX_SPEED_MPS), v)
        self._aimed = Targets(h, v)

    def _relax_targets(self) -> None:
        """Move the shaped targets back towards the set point by one step."""
        aim, sp = self._aimed, self._set_point
        if aim == sp:
            return
        h = aim.h_des + max(-RELAX_HEIGHT_M, min(RELAX_HEIGHT_M, sp.h_des - aim.h_des))
        v = aim.xdot_des + max(-RELAX_SPEED_MPS, min(RELAX_SPEED_MPS, sp.xdot_des - aim.xdot_des))
        self._aimed = sp if (h, v) == (sp.h_des, sp.xdot_des) else Targets(h, v)


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def _check_targets(targets: Targets, L: float) -> None:
    if not (math.isfinite(targets.h_des) and targets.h_des > L):
        raise ValueError(f"targets.h_des = {targets.h_des!r} m must exceed the leg length "
                         f"L = {L} m")
    if not math.isfinite(targets.xdot_des):
        raise ValueError(f"targets.xdot_des = {targets.xdot_des!r} m/s must be finite")
