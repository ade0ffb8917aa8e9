"""The Extended MultiPart controller II (x-MP-II), Section 4 and Table 2.

Called at every foot-off with the measured stance of gait j−1; returns the program for
gait j: touchdown angle γ_td^j (42), constant stance torque τ_s^j (47), (50) saturated at
τ_max, and the slip compensation (c). It sees only sensor data (StanceMeasurement) and the
nominal robot (RobotConstants), never the terrain.

Initial values before the first gait (the paper: "approximate initial values are assumed"):
the equivalent parameters are the nominal ones, k' = k, b' = b_l, Δt_s = 0.5 T_n, the robot
is assumed at its target apex (y_apex,est = h_des) on undeformed ground (y_ft,lo = 0),
γ_td from (42) with these values, τ_s = 0 (the passive gait of (50)), no slip compensation.

Energy model of the stance torque (`energy_model`):
- "approximate" (default, the paper's algorithm, Table 2 step 3): E_des, E_lo from (45), (46),
  which drop the leg mass m_l;
- "full": E_des, E_lo from (43), (44) (generated xmp2_stance_torque_full), which count it.
  On the Table 4 robot the leg leaves the ground slower and lower than the body and in
  flight is carried up to the body's speed and height: the body pays the leg energy that
  (45), (46) do not see, and the approximate variant settles below ẋ_des. Both variants
  balance the energy at liftoff, not at the apex; energy_audit.apex_energy_breakdown measures
  what happens in between (numbers: reproduction/REPORT.md, fig10).

Below 0.1 m/s (|ẋ_des| < gait.LOW_SPEED_GUARD_MPS), where (42) and (50) are undefined, the
program comes from the low-speed guard (low_speed module) unless `low_speed_guards=False`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from monopod.controllers import closed_forms
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import (
    KeepsProgramOverShortContacts,
    RobotConstants,
    apex_estimate,
    flight_actuator_work,
    gait_damping,
    ground_dissipation,
    short_contact,
    stance_damping,
)
from monopod.controllers.low_speed import LowSpeedGuard, flight_speed, is_low_speed
from monopod.params import DetailedModelParams

# below this leg sweep over a stance (rad, ~0.6°: the sweep of a stance at ~0.03 m/s) the
# stance torque of (50) is not computed (see XMP2Controller.on_foot_off)
MIN_STANCE_SWEEP_RAD = 0.01


@dataclass(frozen=True, kw_only=True)
class XMP2Step:
    """What x-MP-II computed at one accepted foot-off (for plots, the reproductions and
    tests); units and equations beside each field."""

    t_lo: float
    stance_time: float   # Δt_s^{j−1} (s), (28)
    dl_max: float        # Δl_max^{j−1} (m), (29)
    k_eq: float          # k' (N/m), (27)
    b_eq: float          # b' (Ns/m), (31)
    y_apex_est: float    # (37) (m)
    gamma_td: float      # γ_td^j (rad), (42)
    clipped: bool        # |r/R| > 1: the linearised (41) has no root, γ_td is the clipped best
    E_gdis: float        # (32) (J)
    E_damp: float        # (49) (J)
    E_m_f: float         # (48) (J)
    E_m_s: float         # (47) (J), = τ_unsaturated · (γ_lo^{j−1} − γ_td^{j−1}) by (50)
    tau_unsaturated: float  # (50) (Nm)
    tau_s: float         # saturated at τ_max (Nm)
    slip_duration: float  # Δt_slip^{j−1} (s), Table 2 (c)


class XMP2Controller(KeepsProgramOverShortContacts, Controller):
    """x-MP-II, Table 2.

    Parameters
    ----------
    robot : DetailedModelParams
        The nominal robot (x-MP-II runs on the Detailed Model only).
    energy_model : {"approximate", "full"}
        The energies of the stance torque: (45), (46) per Table 2, or (43), (44) with the
        leg's mass (module docstring).

    Attributes
    ----------
    steps : list of XMP2Step
        Every accepted foot-off.
    rejected : int
        Rebounds inside a stance (foot-off rejected).
    grazes : int
        Short contacts in flight with the body rising (former program kept).
    """

    name = "xmp2"

    ENERGY_MODELS = ("approximate", "full")

    def __init__(self, robot: DetailedModelParams, *, energy_model: str = "approximate",
                 low_speed_guards: bool = True):
        if not isinstance(robot, DetailedModelParams):
            raise ValueError(f"robot = {robot!r}: x-MP-II runs on the Detailed Model "
                             "(DetailedModelParams)")
        if energy_model not in self.ENERGY_MODELS:
            raise ValueError(f"energy_model = {energy_model!r} must be one of "
                             f"{', '.join(self.ENERGY_MODELS)}")
        self.energy_model = energy_model
        # the guards where Table 2 is undefined (a vanishing sweep in (50), (42) at rest:
        # low_speed module); False runs Table 2 as printed there too (to show why it fails)
        self.low_speed_guards = bool(low_speed_guards)
        self.name = "xmp2" if energy_model == "approximate" else "xmp2_full"
        self.leg_mass = robot.m_l  # kg, used by the "full" energies (43), (44) only
        self.robot = RobotConstants.of(robot)
        self.steps: list[XMP2Step] = []
        self.rejected = 0   # rebounds inside a stance (foot-off rejected)
        self.grazes = 0     # short contacts in flight, body rising (former program kept)
        self._low_speed = LowSpeedGuard(self.robot)
        self._program: TorqueProgram | None = None

    # --- the two closed forms (generated) -------------------------------------------
    def equivalent_params(self, stance_time: float, dl_max: float,
                          stance_loss: float) -> tuple[float, float]:
        """The equivalent SM parameters of the last stance, Eqs. (27), (30), (31).

        Parameters
        ----------
        stance_time : float
            Δt_s^{j−1} (s), (28).
        dl_max : float
            Δl_max^{j−1} (m), (29).
        stance_loss : float
            E_gdis + E_damp,s of (32), (33) (J).

        Returns
        -------
        (float, float)
            k' (N/m) and b' (Ns/m).
        """
        out = closed_forms.call("xmp2_equivalent_params", M_eq=self.robot.mass,
                                dt_stance=stance_time, dl_max=dl_max, E_loss=stance_loss)
        return out["k_eq"], out["b_eq"]

    def touchdown_angle(self, k_eq: float, b_eq: float, targets: Targets, stance_time: float,
                        y_apex_est: float, y_ft_lo: float) -> float:
        """γ_td^j, Eq. (42) with θ, r, R of Appendix B.

        Parameters
        ----------
        k_eq, b_eq : float
            k' (N/m) and b' (Ns/m) of the last stance.
        targets : Targets
            The set points (m, m/s).
        stance_time : float
            Δt_s^{j−1} (s).
        y_apex_est : float
            The apex estimate (37) (m).
        y_ft_lo : float
            Foot height at the last liftoff (m, negative = penetration).

        Returns
        -------
        float
            γ_td^j (rad); NaN outside the domain of (42) (y_apex,est > L,
            h_des > L + y_ft,lo, b'² < 4 M' k').
        """
        return self._touchdown(k_eq, b_eq, targets, stance_time, y_apex_est, y_ft_lo)[0]

    def _touchdown(self, k_eq, b_eq, targets, stance_time, y_apex_est, y_ft_lo):
        """(γ_td (rad), clipped) from the generated (42); NaN outside its domain
        (y_apex,est > L, h_des > L + y_ft,lo, an underdamped b'² < 4 M' k')."""
        r = self.robot
        if not (y_apex_est > r.L and targets.h_des > r.L + y_ft_lo
                and b_eq ** 2 < 4.0 * r.mass * k_eq):
            return math.nan, False
        out = closed_forms.call(
            "xmp2_touchdown_angle", M_eq=r.mass, k_eq=k_eq, b_eq=b_eq, L=r.L, g=r.g,
            xdot_des=targets.xdot_des, h_des=targets.h_des, dt_stance=stance_time,
            y_apex_est=y_apex_est, y_ft_lo=y_ft_lo)
        return out["gamma_td"], abs(out["r_over_R"]) > 1.0

    def stance_torque(self, m: StanceMeasurement, targets: Targets, E_gdis: float,
                      E_damp: float, E_m_f: float, gamma_td: float) -> float:
        """τ_s^j from the energy balance (47), (50) (generated).

        Parameters
        ----------
        m : StanceMeasurement
            The stance of gait j−1.
        targets : Targets
            The set points (m, m/s).
        E_gdis, E_damp, E_m_f : float
            (32), (49), (48) of gait j−1 (J).
        gamma_td : float
            The new γ_td^j (rad), which (43) needs.

        Returns
        -------
        float
            τ_s^j (Nm, unsaturated), with E_des, E_lo of (45), (46) ("approximate") or
            (43), (44) ("full").
        """
        r = self.robot
        if self.energy_model == "full":
            return closed_forms.call(
                "xmp2_stance_torque_full", M=r.mass, m_l=self.leg_mass, I_l=r.I_l, k=r.k,
                L=r.L, g=r.g, xdot_des=targets.xdot_des, h_des=targets.h_des,
                gamma_td=gamma_td, l_lo=float(m.q_lo[0]), gamma_lo=float(m.q_lo[1]),
                y_ft_lo=float(m.q_lo[3]), ldot_lo=float(m.qdot_lo[0]),
                gammadot_lo=float(m.qdot_lo[1]), xdot_ft_lo=float(m.qdot_lo[2]),
                ydot_ft_lo=float(m.qdot_lo[3]), gamma_td_prev=float(m.q_td[1]),
                E_gdis=E_gdis, E_damp=E_damp, E_mf=E_m_f)["tau_s"]
        return closed_forms.call(
            "xmp2_stance_torque", M=r.mass, I_l=r.I_l, k=r.k, L=r.L, g=r.g,
            xdot_des=targets.xdot_des, h_des=targets.h_des,
            xdot_lo=float(m.body_vel_lo[0]), ydot_lo=float(m.body_vel_lo[1]),
            y_lo=float(m.body_pos_lo[1]), gammadot_lo=float(m.qdot_lo[1]),
            l_lo=float(m.q_lo[0]), gamma_lo=float(m.q_lo[1]),
            gamma_td_prev=float(m.q_td[1]), E_gdis=E_gdis, E_damp=E_damp, E_mf=E_m_f)["tau_s"]

    # --- the controller ----------------------------------------------------------------
    def initial_program(self, targets: Targets) -> TorqueProgram:
        """(42) with the nominal k, b, stance time 0.5 T_n, apex at h_des on undeformed
        ground, and τ_s = 0 (module docstring; see Controller.initial_program). Below the
        guard speed (low_speed module): the neutral point (6) of ẋ_des, τ_s = 0."""
        r = self.robot
        if self.low_speed_guards and is_low_speed(targets.xdot_des):
            if not targets.h_des > r.L:
                raise ValueError(f"targets.h_des = {targets.h_des} m must exceed the leg "
                                 f"length L = {r.L} m")
            self._program = self._low_speed.start(targets.xdot_des)
            return self._program
        gamma = self.touchdown_angle(r.k, r.b, targets, 0.5 * r.natural_period,
                                     y_apex_est=targets.h_des, y_ft_lo=0.0)
        if not math.isfinite(gamma):
            raise ValueError(f"targets = {targets}: no touchdown angle from (42) with the "
                             "nominal parameters (h_des must exceed the leg length L)")
        self._program = TorqueProgram(gamma_td=gamma, stance_torque=0.0)
        return self._program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """Table 2, steps 1-4 (see Controller.on_foot_off); None for a rebound (51)."""
        r = self.robot
        # Table 2, step 1: Δt_s^{j−1} (28); a contact ≤ 0.5 T_n (51) was not a stance: keep
        # the former γ_td and τ_s. If the body is still coming down it is a rebound inside the
        # stance (d): reject the foot-off, the stance goes on. If the body is rising, the foot
        # only grazed the ground in flight (e.g. a foot swinging back low out of its crater
        # touches the crater's rim): hand back the former program, so that the flight PD
        # (5) keeps servoing the leg, rather than holding the stance torque through a flight.
        contact = short_contact(m, r)
        if contact is not None:
            return self._answer_short_contact(contact)
        previous = self._program if self._program is not None else self.initial_program(targets)

        # Step 2: Δl_max (29), E_gdis (32), E_damp,s (33), k' and b' (27), (31).
        stance_time = m.stance_time
        dl_max = r.L - m.y_body_min                               # Eq. (29)
        E_gdis = ground_dissipation(m)                            # Eq. (32)
        if self.low_speed_guards and is_low_speed(targets.xdot_des):
            return self._guarded(m, targets, dl_max, E_gdis)
        self._low_speed.stop()
        k_eq, b_eq = self.equivalent_params(stance_time, dl_max, E_gdis + stance_damping(m))

        # Step 3: γ_td^j (42) from the apex estimate (37) and the liftoff foot height (39).
        y_apex = apex_estimate(m, r.g)                            # Eq. (37)
        gamma, clipped = self._touchdown(k_eq, b_eq, targets, stance_time, y_apex,
                                         y_ft_lo=float(m.q_lo[3]))   # Eq. (42)
        if not math.isfinite(gamma):
            gamma = previous.gamma_td  # outside the domain of (42): keep the former angle
        # Steps 3-4: E_des, E_lo (45), (46) [or (43), (44)], E_m,f (48), E_damp (49);
        # τ_s (47), (50).
        E_damp = gait_damping(m)                                     # Eq. (49)
        E_m_f = flight_actuator_work(m)                              # Eq. (48)
        sweep = float(m.q_lo[1] - m.q_td[1])                         # γ_lo^{j−1} − γ_td^{j−1}
        if abs(sweep) >= MIN_STANCE_SWEEP_RAD or (sweep != 0.0 and not self.low_speed_guards):
            tau = self.stance_torque(m, targets, E_gdis, E_damp, E_m_f, gamma)  # Eqs. (45)-(50)
        else:
            # (50) is undefined as the sweep vanishes: a constant torque over no sweep does
            # no work, only pitches the leg, and (50)'s quotient (up to 1e19 Nm) flips sign
            # with the sweep's noise. Guard: no stance torque for this gait.
            tau = 0.0
        tau_s = r.saturate(tau)

        # Step 4: Δt_slip^{j−1}; Table 2 (c): maximum negative torque for that long.
        slip = m.slip_duration
        self.steps.append(XMP2Step(t_lo=m.t_lo, stance_time=stance_time, dl_max=dl_max, k_eq=k_eq,
                                   b_eq=b_eq, y_apex_est=y_apex, gamma_td=gamma, clipped=clipped,
                                   E_gdis=E_gdis, E_damp=E_damp, E_m_f=E_m_f, E_m_s=tau * sweep,
                                   tau_unsaturated=tau, tau_s=tau_s, slip_duration=slip))
        self._program = TorqueProgram(gamma_td=gamma, stance_torque=tau_s,
                                      slip_torque=-r.tau_max if slip > 0.0 else 0.0,
                                      slip_duration=slip)
        return self._program

    def _guarded(self, m: StanceMeasurement, targets: Targets, dl_max: float,
                 E_gdis: float) -> TorqueProgram:
        """Below the guard speed: the low-speed guard's angle and stance torque
        (low_speed module) with Table 2's slip compensation (c): the maximum torque against
        the direction of travel (negative forward, its mirror image backward)."""
        r = self.robot
        k_eq, b_eq = self.equivalent_params(m.stance_time, dl_max, E_gdis + stance_damping(m))
        guard = self._low_speed.program(
            targets.h_des, targets.xdot_des, float(m.body_pos_lo[1]), float(m.body_vel_lo[1]),
            flight_speed(m, r.mass, self.leg_mass))
        sweep = float(m.q_lo[1] - m.q_td[1])
        slip = m.slip_duration
        tau = guard.stance_torque
        self.steps.append(XMP2Step(t_lo=m.t_lo, stance_time=m.stance_time, dl_max=dl_max, k_eq=k_eq,
                                   b_eq=b_eq, y_apex_est=apex_estimate(m, r.g),
                                   gamma_td=guard.gamma_td, clipped=False, E_gdis=E_gdis,
                                   E_damp=gait_damping(m), E_m_f=flight_actuator_work(m),
                                   E_m_s=tau * sweep, tau_unsaturated=tau, tau_s=tau,
                                   slip_duration=slip))
        slip_torque = -self._low_speed.direction(targets.xdot_des) * r.tau_max
        self._program = TorqueProgram(gamma_td=guard.gamma_td, stance_torque=tau,
                                      slip_torque=slip_torque if slip > 0.0 else 0.0,
                                      slip_duration=slip)
        return self._program
