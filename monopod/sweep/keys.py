"""The keys of a study file (monopod.sweep.spec): what a point may set, per kind, with its
meaning and unit, the columns a point resolves into, and the error of a study that cannot
run."""
from __future__ import annotations

from monopod.controllers import CONTROLLERS, DEFAULT_CONTROLLER
from monopod.ocp import OBJECTIVES
from monopod.params import TABLE4_ROBOT, TERRAIN_PRESETS
from monopod.sim.events import SOLVERS

KINDS = ("simulate", "optimize", "envelope")

TERRAIN_KEYS = ("kg", "mu_s", "mu_c", "c_a", "n", "max_lambda")
POINT_KEYS = {
    "terrain": f"terrain preset, one of {', '.join(TERRAIN_PRESETS)}",
    "kg": "ground stiffness k_g of (18) (N/m^n)",
    "mu_s": "static friction coefficient (-)",
    "mu_c": "Coulomb friction coefficient (-, <= mu_s)",
    "c_a": "damping factor of (17) (s/m)",
    "n": "force exponent of (18) (-, >= 1)",
    "max_lambda": "largest λ_r of (19)-(20), permanent deformation as in Fig. 12 (-, >= 1)",
    "h_des": "apex-height set point (m)",
    "xdot_des": ("forward-speed set point (m/s): the controllers aim at it as the apex speed, "
                 "`accepted` and the optimum take it as the mean speed over the stride"),
    "h0": "initial apex height (m, default h_des)",
    "xdot0": "initial forward speed (m/s, default xdot_des)",
    "controller": f"controller, one of {', '.join(CONTROLLERS)} (monopod.controllers; "
                  f"default {DEFAULT_CONTROLLER}, as for monopod simulate)",
    "duration": "simulated time (s)",
    "parts_off": ("xmp2_robust: its parts turned off (RobustParts of "
                  "monopod.controllers.xmp2_robust), joined by commas (default none)"),
    "objective": f"optimal-control objective, one of {', '.join(OBJECTIVES)} (default "
                 "effort)",
    "allow_slip": "envelope: strides may slip after touchdown (true, the default) or stick "
                  "from touchdown (false: the no-slip envelope)",
    "held_gaits": "envelope: gaits controllers hold at the node, 'controller:speed' (m/s) "
                  "joined by commas (default none): starts of the search",
}
ROBOT_KEYS = {"robot_M": ("M", "body mass (kg)"), "robot_m_l": ("m_l", "leg mass (kg)"),
              "robot_I_l": ("I_l", "leg inertia about its CoM (kg m^2)"),
              "robot_L": ("L", "leg free length (m)"), "robot_k": ("k", "leg spring (N/m)"),
              "robot_b_l": ("b_l", "leg damping (Ns/m)"),
              "robot_b_h": ("b_h", "hip damping (Nms/rad)"),
              "robot_tau_max": ("tau_max", "hip torque limit (Nm)")}
"""Point key -> (DetailedModelParams field, meaning): the robot's Table-4 values a simulate
point (the robot simulated) or an optimize point (the robot whose stride is solved) changes."""
SENSOR_KEYS = {"sensor_length_m": "length_m", "sensor_speed_mps": "speed_mps",
               "sensor_angle_deg": "angle_deg", "sensor_angular_rate_degps":
               "angular_rate_degps", "sensor_energy_j": "energy_j"}
"""Point key -> monopod.sim.sensors.SensorNoise.from_degrees keyword (the σ's)."""
POINT_KEYS.update({
    **{key: f"the robot's {text} (default Table 4's; simulate: the robot simulated, its "
            "controller designed for Table 4's; optimize: the robot whose stride is solved)"
       for key, (_, text) in ROBOT_KEYS.items()},
    "told_terrain": f"the terrain preset ({', '.join(TERRAIN_PRESETS)}) the controller is "
                    "told, for a controller that knows the terrain model (tracking; the "
                    "others measure the ground); default: the terrain simulated",
    "sensor_length_m": "sensor noise σ on lengths and positions the controller is told (m; "
                       "monopod.sim.sensors; default 0)",
    "sensor_speed_mps": "sensor noise σ on linear rates (m/s; default 0)",
    "sensor_angle_deg": "sensor noise σ on the leg angle (deg; default 0)",
    "sensor_angular_rate_degps": "sensor noise σ on the leg's rate (deg/s; default 0)",
    "sensor_energy_j": "sensor noise σ on each measured work integral (J; default 0)",
    "sensor_seed": "seed of the sensor noise (integer >= 0; default 0, in a random study "
                   "drawn per sample)",
    "integrator": f"the simulator's integrator, one of {', '.join(SOLVERS)} (SimOptions.solver; "
                  f"default {SOLVERS[0]})",
})
"""Every key a point may set, with its meaning and unit."""

KIND_KEYS = {
    "simulate": ("terrain", *TERRAIN_KEYS, "h_des", "xdot_des", "h0", "xdot0", "controller",
                 "duration"),
    "optimize": ("terrain", *TERRAIN_KEYS, "h_des", "xdot_des", "objective"),
    "envelope": ("terrain", *TERRAIN_KEYS, "h_des", "allow_slip", "held_gaits"),
}
"""The point keys of each kind (an envelope point searches the forward speeds itself)."""
EXTRA_KEYS = {"simulate": (*ROBOT_KEYS, "told_terrain", *SENSOR_KEYS, "sensor_seed",
                           "parts_off", "integrator"),
              "optimize": tuple(ROBOT_KEYS)}
"""The keys a point of a kind may also set; each is a column of the studies that use it."""
EXTRA_DEFAULTS = {**{key: getattr(TABLE4_ROBOT, name) for key, (name, _) in ROBOT_KEYS.items()},
                  "told_terrain": "", **dict.fromkeys(SENSOR_KEYS, 0.0), "sensor_seed": 0,
                  "parts_off": "", "integrator": SOLVERS[0]}
"""The value of an extra key a point does not set ('' for told_terrain: the terrain
simulated); a point key leaves out the extra keys at these values."""
INTEGER_KEYS = ("sensor_seed", "sample")

INPUT_COLUMNS = {
    "simulate": ("controller", "terrain", *TERRAIN_KEYS, "h_des", "xdot_des", "h0", "xdot0",
                 "duration"),
    "optimize": ("terrain", *TERRAIN_KEYS, "h_des", "xdot_des", "objective"),
    "envelope": ("terrain", *TERRAIN_KEYS, "h_des", "allow_slip", "held_gaits"),
}
"""The resolved inputs of a point of each kind, in column order (terrain: the preset's name
or 'custom'; its values are filled in from the preset)."""
TEXT_KEYS = ("terrain", "controller", "objective", "held_gaits", "told_terrain",
             "parts_off", "integrator")
FLAG_KEYS = ("allow_slip",)
"""Point keys that are true or false."""
MAX_DURATION_S = 600.0
STUDY_KEYS = ("name", "kind", "description")
SECTIONS = ("study", "fixed", "grid", "points", "random")


class StudyError(ValueError):
    """A study that cannot run, with the section, key and point named."""
