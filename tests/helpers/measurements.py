"""Synthetic controller inputs for the controller tests (no simulator)."""
import numpy as np

from monopod.controllers.base import StanceMeasurement


def measurement(**overrides) -> StanceMeasurement:
    """A plausible DM stance at 0.8 m/s; fields overridable."""
    base = dict(t_prev_lo=0.0, t_td=0.16, t_lo=0.23,
                q_td=np.array([0.3, 0.12, 0.0, 0.0]), qdot_td=np.zeros(4),
                q_lo=np.array([0.299, -0.11, 0.0, -0.001]),
                qdot_lo=np.array([0.2, -3.0, 0.0, 0.5]),
                body_pos_lo=np.array([0.03, 0.29]), body_vel_lo=np.array([0.8, 0.6]),
                y_body_min=0.283, ground_work_normal=-0.05, ground_work_tangential=-0.01,
                leg_damping_stance=0.02, hip_damping_stance=0.03, leg_damping_flight=0.004,
                hip_damping_flight=0.006, actuator_work_flight=0.02,
                actuator_work_stance=0.1, slip_duration=0.004)
    base.update(overrides)
    return StanceMeasurement(**base)
