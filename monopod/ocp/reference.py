"""The tracking controller's reference: the effort-optimal stride of a set point on the
terrain it is told, solved once and cached on disk, and the gait-to-gait LQR designed on
the apex-to-apex map linearised at that stride.

How the registry builds `tracking`: the controllers package imports neither the optimiser
nor the simulator, so its entry (monopod.controllers.CONTROLLERS['tracking']) holds no
planner of its own. This module registers `build` as that entry's builder
(monopod.controllers.register_builder) when it is imported, and monopod.ocp imports it, so
in every process that imports monopod (the CLI, a dask worker running a sweep point) the
entry builds: `make_controller('tracking', robot, targets, terrain=terrain)`. The terrain
is told as every caller that knows it tells it (studies.run_study, the Floquet analysis,
a sweep's points through them): make_controller's `terrain` keyword, which only entries
that know the terrain take (RegisteredController.told_terrain).

The cache (under $MONOPOD_CACHE, beside the compiled generated functions, so a new model
starts a new cache): per node (robot, terrain, h_des) a folder, named by a hash of them;
in it per speed and solver settings the stride (StrideSolution.save), or a note that none
was found, stride_exists' verdict (stride_verdict), and per gain design the gains. The
cache only memoizes: the stride of a set point is a function of (robot, terrain, h_des,
speed, settings) alone, whatever the cache holds (planned_stride):

- first as monopod.ocp.stride_exists solves it (the 'auto' routes, the foot sticking first,
  then sliding: the envelope's order);
- where that finds none, by a chain in speed: warm-started (in its transcription, sticking
  or sliding) from the planned stride of the same node at chain_speed(xdot_des), the next
  speed CHAIN_STEP_MPS towards CHAIN_ANCHOR_MPS, itself planned the same way (so the chain
  is the same fixed sequence of speeds whatever was solved before, and ends at the anchor,
  which is only solved directly).

So no set point is solved twice, in any process, and the same set point gets the same
stride from an empty cache as from a full one.

The linearisation: one-gait simulations from the stride's apex, the whole robot moved up
and faster (the section of monopod.stability: apex height and forward speed), each input
(δγ_td, δτ_s) perturbed in turn, central differences; the output is the apex predicted at
the next liftoff, the quantity the controller feeds back. With the running sum of those
deviations as two more states (integral action), K is the discrete LQR gain of that map
(Riccati iteration; weights LQR_STATE_SCALES, LQR_INPUT_SCALES).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from monopod import functions
from monopod.controllers import register_builder
from monopod.controllers.base import Controller, StanceMeasurement, Targets, TorqueProgram
from monopod.controllers.gait import RobotConstants, apex_estimate, short_contact
from monopod.controllers.tracking import TrackingController, TrackingReference
from monopod.ocp.envelope import ENVELOPE_SEEDS_MPS, MAP_STEP_MPS
from monopod.ocp.feasibility import stride_exists
from monopod.ocp.problem import is_stance
from monopod.ocp.solution import OcpFailed
from monopod.ocp.stride import AUTO_ROUTE_SETTINGS, solve_stride
from monopod.params import DetailedModelParams, Terrain
from monopod.sim import DMState, SimulationError, simulate
from monopod.terrain import TerrainSchedule

CACHE_FOLDER = "tracking"
"""The cache's folder under functions.cache_dir()."""
FD_STEPS = {"height_m": 1e-3, "speed_mps": 1e-2, "shift_rad": 1e-3, "level_Nm": 0.05}
"""Central-difference steps of the apex state and the inputs (their units)."""
LQR_STATE_SCALES = (0.002, 0.02, 0.004, 0.04)
"""LQR state weights Q = diag(1/s²): apex height (m), speed (m/s) deviations and their
running sums (m, m/s): the acceptance's tolerances."""
LQR_INPUT_SCALES = (math.radians(1.0), 0.5)
"""LQR input weights R = diag(1/s²): δγ_td (rad), δτ_s (Nm)."""
CHAIN_ANCHOR_MPS = ENVELOPE_SEEDS_MPS[0]
"""Where the chain in speed ends (m/s): the envelope's first seed, inside the envelope of
most nodes."""
CHAIN_STEP_MPS = MAP_STEP_MPS
"""The chain's step (m/s): the map's speed spacing, so the chain's speeds are map speeds."""
RICCATI_TOL, RICCATI_ITER, RICCATI_BOUND = 1e-12, 10_000, 1e30


class NoReference(ValueError):
    """No stride was found for the set point on the terrain told: tracking has nothing to
    hold there."""


def _terrain_record(terrain: Terrain) -> dict:
    """The terrain's parameters that define the ground (λ_r of the first impacts stands for
    a(i), β(i))."""
    record = {f.name: getattr(terrain, f.name) for f in fields(terrain)
              if f.compare and f.name not in ("name", "a", "beta")}
    record["lambda_r"] = [float(terrain.lambda_r(i)) for i in range(1, 6)]
    return record


def _digest(record) -> str:
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=float)
                          .encode()).hexdigest()[:16]


def node_folder(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                cache: Path | None = None) -> Path:
    """The cache folder of a node (robot, terrain, h_des (m))."""
    root = Path(cache) if cache is not None else functions.cache_dir() / CACHE_FOLDER
    return root / _digest({"robot": asdict(robot), "terrain": _terrain_record(terrain),
                           "h_des": round(float(h_des), 9)})


def _speed_name(xdot_des: float) -> str:
    settings = _digest({"auto": asdict(AUTO_ROUTE_SETTINGS), "objective": "effort",
                        "speed": "mean"})
    return f"v{float(xdot_des):.6f}-{settings}"


def _write_atomically(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def planned_stride(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                   xdot_des: float, *, cache: Path | None = None) -> dict:
    """The effort-optimal stride at the set point, from the cache or solved and then cached:
    as stride_exists solves it, else warm-started from the planned stride at
    chain_speed(xdot_des) (module docstring). The same for the same inputs, whatever the
    cache holds.

    Parameters
    ----------
    robot, terrain : DetailedModelParams, Terrain
        The robot and the compliant ground.
    h_des, xdot_des : float
        Apex height (m), mean forward speed (m/s).
    cache : Path, optional
        The cache's root (default functions.cache_dir() / CACHE_FOLDER).

    Returns
    -------
    dict
        The arrays of StrideSolution.save (t, q, qdot, torque_t, torque, durations,
        phases, effort, ...) and `file`, the cached .npz.

    Raises
    ------
    NoReference
        No stride found (the failure is cached too).
    """
    path = _stride_path(robot, terrain, h_des, xdot_des, cache)
    failed = path.with_suffix(".failed.json")
    if not path.is_file():
        if failed.is_file():
            raise NoReference(json.loads(failed.read_text())["message"])
        exists, _ = stride_verdict(robot, terrain, h_des, xdot_des, cache=cache)
        if not exists:   # stride_verdict saved the stride it found
            solution = _chained(robot, terrain, h_des, xdot_des, cache)
            if solution is None:
                message = (f"tracking: no stride found at h_des {h_des} m, xdot_des "
                           f"{xdot_des} m/s on {terrain.name} (k_g {terrain.k_g:g})")
                _write_atomically(failed, lambda tmp: Path(tmp).write_text(
                    json.dumps({"message": message})))
                raise NoReference(message)
            _write_atomically(path, lambda tmp: solution.save(open(tmp, "wb")))
    with np.load(path, allow_pickle=False) as data:
        stride = {k: data[k] for k in data.files}
    stride["file"] = path
    return stride


def stride_verdict(robot: DetailedModelParams, terrain: Terrain, h_des: float,
                   xdot_des: float, *, cache: Path | None = None) -> tuple[bool, str]:
    """monopod.ocp.stride_exists' answer at the set point, from the cache or solved and then
    cached: whether a stride exists and IPOPT's status. The stride it finds is the set
    point's planned stride (planned_stride reads it from the cache), so a caller that asks
    both solves the set point once.

    Parameters
    ----------
    robot, terrain, h_des, xdot_des, cache :
        As planned_stride (apex height m, mean forward speed m/s).

    Returns
    -------
    exists : bool
    status : str
        As StrideExistence's.
    """
    path = _stride_path(robot, terrain, h_des, xdot_des, cache)
    verdict = path.with_suffix(".exists.json")
    if verdict.is_file():
        record = json.loads(verdict.read_text())
        return record["exists"], record["status"]
    found = stride_exists(robot, terrain, h_des, xdot_des)
    if found and not path.is_file():
        _write_atomically(path, lambda tmp: found.solution.save(open(tmp, "wb")))
    _write_atomically(verdict, lambda tmp: Path(tmp).write_text(json.dumps(
        {"exists": bool(found.exists), "status": found.status})))
    return bool(found.exists), found.status


def _stride_path(robot, terrain, h_des: float, xdot_des: float, cache: Path | None) -> Path:
    """The cached planned stride of a set point (.npz; its notes share the name)."""
    return node_folder(robot, terrain, h_des, cache) / f"{_speed_name(xdot_des)}.npz"


def chain_speed(xdot_des: float) -> float | None:
    """The chain's next speed from xdot_des (m/s) towards CHAIN_ANCHOR_MPS: the anchor when
    within CHAIN_STEP_MPS of it, else the nearest multiple of CHAIN_STEP_MPS strictly
    nearer the anchor; None at the anchor (the chain ends there)."""
    gap = CHAIN_ANCHOR_MPS - float(xdot_des)
    if abs(gap) <= 1e-9:
        return None
    if abs(gap) <= CHAIN_STEP_MPS + 1e-9:
        return CHAIN_ANCHOR_MPS
    steps = float(xdot_des) / CHAIN_STEP_MPS
    grid = math.floor(steps + 1e-6) + 1 if gap > 0 else math.ceil(steps - 1e-6) - 1
    return round(grid * CHAIN_STEP_MPS, 6)


def _chained(robot, terrain, h_des, xdot_des, cache: Path | None):
    """Where stride_exists finds none, the chain: warm-started from planned_stride at
    chain_speed (None when it finds no stride either)."""
    toward = chain_speed(xdot_des)
    if toward is None:
        return None
    try:
        prior = planned_stride(robot, terrain, h_des, toward, cache=cache)
    except NoReference:
        return None
    return _warm_started(robot, terrain, h_des, xdot_des, prior["file"])


def _warm_started(robot, terrain, h_des, xdot_des, path: Path):
    """solve_stride from the saved stride `path`, in its transcription; None if it fails."""
    with np.load(path, allow_pickle=False) as data:
        slip = "slip" in [str(x) for x in data["phases"]]
    try:
        return solve_stride(robot, terrain, h_des, xdot_des, objective="effort", guess=path,
                            settings=AUTO_ROUTE_SETTINGS, allow_slip=slip)
    except OcpFailed:
        return None


def reference_arrays(stride: dict, terrain: Terrain, gain: np.ndarray,
                     apex_at_liftoff: np.ndarray, liftoff_rise: float) -> TrackingReference:
    """A TrackingReference from a cached stride's arrays (planned_stride), its gains and
    the nominal gait's measured liftoff: its predicted apex [m, m/s] and rise (m/s)."""
    phases = [str(p) for p in stride["phases"]]
    durations = np.asarray(stride["durations"], dtype=float)
    if bool(stride["in_place"]):
        raise NoReference("tracking: a hop in place in its own crater is not tracked")
    period = float(durations.sum())
    knots = np.append(np.asarray(stride["torque_t"], dtype=float), period)
    t = np.asarray(stride["t"], dtype=float)
    gamma = np.interp(knots, t, stride["q"][:, 1])
    gamma_dot = np.interp(knots, t, stride["qdot"][:, 1])
    stance = [i for i, p in enumerate(phases) if is_stance(p)]
    t_td = float(durations[:stance[0]].sum())
    t_lo = float(durations[:stance[-1] + 1].sum())
    return TrackingReference(h_des=float(stride["h_des"]), xdot_des=float(stride["xdot_des"]),
                             liftoff_rise_mps=float(liftoff_rise),
                             terrain=terrain.name, knots=knots, gamma=gamma,
                             gamma_dot=gamma_dot, torque=np.asarray(stride["torque"], float),
                             t_td=t_td, t_lo=t_lo, apex_at_liftoff=np.asarray(apex_at_liftoff),
                             gain=np.asarray(gain, dtype=float), effort=float(stride["effort"]))


class _OneGait(Controller):
    """The tracking program of one gait from the apex with fixed inputs; records the apex
    the controller would predict at the next liftoff."""

    name = "tracking"

    def __init__(self, robot, terrain: Terrain, reference: TrackingReference, shift: float,
                 level: float):
        self.inner = TrackingController(robot, terrain=terrain, planner=lambda *_: reference)
        self.constants = RobotConstants.of(robot)
        self.reference, self.shift, self.level = reference, shift, level
        self.predicted: np.ndarray | None = None
        self._program: TorqueProgram | None = None

    def initial_program(self, targets: Targets) -> TorqueProgram:
        self._program = self.inner.program_from_apex(self.reference, self.shift, self.level)
        return self._program

    def on_foot_off(self, m: StanceMeasurement, targets: Targets) -> TorqueProgram | None:
        contact = short_contact(m, self.constants)
        if contact == "rebound":
            return None
        if contact is None and self.predicted is None:
            self.predicted = np.array([apex_estimate(m, self.constants.g),
                                       float(m.body_vel_lo[0]), float(m.body_vel_lo[1])])
        return self._program


def _next_apex(robot, terrain, stride: dict, reference, d_height, d_speed, shift,
               level) -> np.ndarray:
    q, qdot = np.array(stride["q"][0], dtype=float), np.array(stride["qdot"][0], dtype=float)
    q[3] += d_height     # the whole robot up: its apex height
    qdot[2] += d_speed   # the whole robot faster: its apex speed
    gait = _OneGait(robot, terrain, reference, shift, level)
    duration = reference.t_lo + 0.5 * (reference.period - reference.t_lo)
    try:
        simulate(robot, terrain, gait, DMState(tuple(q), tuple(qdot)), duration,
                 Targets(reference.h_des, reference.xdot_des))
    except SimulationError as exc:
        raise NoReference(f"tracking: the linearisation's run stopped: {exc}") from exc
    if gait.predicted is None:
        raise NoReference("tracking: a linearisation run reached no liftoff")
    return gait.predicted


def linearised_map(robot: DetailedModelParams, terrain: Terrain, stride: dict
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The apex-to-apex map at the stride (module docstring).

    Returns
    -------
    A : ndarray (2, 2)
        d(predicted apex at the next liftoff) / d(apex height (m), speed (m/s)).
    B : ndarray (2, 2)
        d(the same) / d(δγ_td (rad), δτ_s (Nm)).
    nominal : ndarray (3,)
        The unperturbed gait's prediction [m, m/s] and its rise at liftoff (m/s).
    """
    # without feedback; a gait from the apex has no rise to stretch
    open_loop = reference_arrays(stride, terrain, np.zeros((2, 4)), np.zeros(2),
                                 liftoff_rise=1.0)
    steps = np.array([FD_STEPS[k] for k in ("height_m", "speed_mps", "shift_rad", "level_Nm")])
    nominal = _next_apex(robot, terrain, stride, open_loop, 0.0, 0.0, 0.0, 0.0)
    columns = []
    for k, h in enumerate(steps):
        e = np.zeros(4)
        e[k] = h
        ahead = _next_apex(robot, terrain, stride, open_loop, *e)
        behind = _next_apex(robot, terrain, stride, open_loop, *(-e))
        columns.append((ahead[:2] - behind[:2]) / (2.0 * h))
    jacobian = np.column_stack(columns)
    return jacobian[:, :2], jacobian[:, 2:], nominal


def lqr_gain(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The discrete LQR gain K (2 × 4) of the map with integral action: x = [e; ι],
    e' = A e + B u, ι' = ι + e, u = −K x; weights LQR_STATE_SCALES, LQR_INPUT_SCALES.

    Raises
    ------
    NoReference
        The Riccati iteration does not converge (the map is not stabilisable).
    """
    a = np.block([[A, np.zeros((2, 2))], [np.eye(2), np.eye(2)]])
    b = np.vstack([B, np.zeros((2, 2))])
    q = np.diag(1.0 / np.square(LQR_STATE_SCALES))
    r = np.diag(1.0 / np.square(LQR_INPUT_SCALES))
    p = q.copy()
    for _ in range(RICCATI_ITER):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p_next = q + a.T @ p @ (a - b @ k)
        if not np.all(np.isfinite(p_next)) or np.max(np.abs(p_next)) > RICCATI_BOUND:
            break
        if np.max(np.abs(p_next - p)) <= RICCATI_TOL * np.max(np.abs(p_next)):
            gain = np.linalg.solve(r + b.T @ p_next @ b, b.T @ p_next @ a)
            if np.max(np.abs(np.linalg.eigvals(a - b @ gain))) < 1.0:
                return gain
            break
        p = p_next
    raise NoReference("tracking: the LQR's Riccati iteration did not converge to a "
                      "stabilising gain (the map is not stabilisable by its inputs)")


def _gain_name() -> str:
    return "gain-" + _digest({"steps": FD_STEPS, "states": LQR_STATE_SCALES,
                              "inputs": LQR_INPUT_SCALES, "version": 3})


def plan(robot: DetailedModelParams, terrain: Terrain, targets: Targets, *,
         cache: Path | None = None) -> TrackingReference:
    """The TrackingReference of `targets` on `terrain`: the stride (planned_stride), its
    linearised map and LQR gain, each from the cache or computed and cached.

    Raises
    ------
    NoReference
        No stride found, or its map could not be linearised.
    """
    stride = planned_stride(robot, terrain, targets.h_des, targets.xdot_des, cache=cache)
    gains = stride["file"].with_suffix(f".{_gain_name()}.npz")
    if gains.is_file():
        with np.load(gains) as data:
            gain, apex = data["gain"], data["apex_at_liftoff"]
    else:
        A, B, apex = linearised_map(robot, terrain, stride)
        gain = lqr_gain(A, B)
        _write_atomically(gains, lambda tmp: np.savez(open(tmp, "wb"), A=A, B=B, gain=gain,
                                                      apex_at_liftoff=apex))
    return reference_arrays(stride, terrain, gain, apex[:2], apex[2])


def build(robot: DetailedModelParams, set_points: Targets | None = None, *, terrain=None,
          cache: Path | None = None) -> TrackingController:
    """The registry's builder of `tracking` (module docstring): a TrackingController told
    `terrain` (a Terrain, a TerrainSchedule or its entries), planning with `plan`.

    Raises
    ------
    ValueError
        No terrain told, or not the Detailed Model.
    """
    if terrain is None:
        raise ValueError("controller tracking must be told the terrain it hops on "
                         "(make_controller(..., terrain=...)): it tracks the optimal stride "
                         "of that ground")
    if isinstance(terrain, TerrainSchedule):
        terrain = terrain.entries
    if not isinstance(robot, DetailedModelParams):
        raise ValueError(f"robot = {robot!r}: tracking runs on the Detailed Model")
    return TrackingController(robot, terrain=terrain,
                              planner=lambda ground, targets: plan(robot, ground, targets,
                                                                   cache=cache))


register_builder("tracking", build)
