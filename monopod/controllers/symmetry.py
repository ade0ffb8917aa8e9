"""Hopping backwards by the model's mirror symmetry.

The Detailed and Simple Models (Eqs. (1)-(4), (24)-(26)) are invariant under the
reflection x → −x, γ → −γ with τ → −τ and F_t → −F_t; the energies and the works of
(32), (33), (48), (49) are unchanged by it. A controller written for forward hopping
(ẋ_des ≥ 0) therefore hops backwards when it sees the mirrored run: `MirroredBackward`
reflects the measurement and the set points for it, and reflects its program back.
The frame is chosen at each call by the sign of ẋ_des; a set point that changes sign
mid-run hands the controller one gait measured in the other frame.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram

# the reflected components: γ and x_ft of q = [l, γ, x_ft, y_ft], x of the body [x, y]
_Q_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])
_BODY_SIGNS = np.array([-1.0, 1.0])


def mirror_measurement(m: StanceMeasurement) -> StanceMeasurement:
    """The measurement of the mirrored run (x → −x, γ → −γ)."""
    return replace(m, q_td=m.q_td * _Q_SIGNS, qdot_td=m.qdot_td * _Q_SIGNS,
                   q_lo=m.q_lo * _Q_SIGNS, qdot_lo=m.qdot_lo * _Q_SIGNS,
                   body_pos_lo=m.body_pos_lo * _BODY_SIGNS,
                   body_vel_lo=m.body_vel_lo * _BODY_SIGNS, stride=-m.stride)


def mirror_program(p: TorqueProgram) -> TorqueProgram:
    """The program of the mirrored run: angle and torques change sign (rad, Nm)."""
    return replace(p, gamma_td=-p.gamma_td, stance_torque=-p.stance_torque,
                   slip_torque=-p.slip_torque)


class MirroredBackward(Controller):
    """A forward-hopping controller that hops backwards (ẋ_des < 0) by symmetry.

    Parameters
    ----------
    inner : Controller
        The controller, designed for ẋ_des ≥ 0. Its attributes (logs, counters) are
        reachable through this wrapper.
    """

    def __init__(self, inner: Controller):
        self.inner = inner
        self.name = inner.name

    def __getattr__(self, attribute: str):
        inner = self.__dict__.get("inner")     # absent while copy/pickle rebuild the object
        if inner is None:
            raise AttributeError(attribute)
        return getattr(inner, attribute)

    def initial_program(self, targets: Targets) -> TorqueProgram:
        """The inner controller's first program, mirrored when ẋ_des < 0."""
        if targets.xdot_des >= 0.0:
            return self.inner.initial_program(targets)
        return mirror_program(self.inner.initial_program(Targets(targets.h_des,
                                                                 -targets.xdot_des)))

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        """The inner controller's next program from the mirrored measurement and set
        points when ẋ_des < 0, mirrored back (None: the program in force stays)."""
        if targets.xdot_des >= 0.0:
            return self.inner.on_foot_off(m, targets)
        program = self.inner.on_foot_off(mirror_measurement(m),
                                         Targets(targets.h_des, -targets.xdot_des))
        return None if program is None else mirror_program(program)
