"""The Detailed Model hybrid simulation: modes, friction, terrain memory, controller calls,
bad input and faults."""
import math
from itertools import pairwise

import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Controller, Targets, TorqueProgram
from monopod.controllers.pd import FixedPDController
from monopod.params import FIG6_GROUND, RIGID, SOFT, STIFF, TABLE4_ROBOT
from monopod.results import MODE_CODE, SimulationError
from monopod.sim.dm_dae import PARAM_NAMES, dm_structures

TARGETS = Targets(0.33, 0.8)


def _hop(terrain=STIFF, duration=0.8, **opt):
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8)
    return S.simulate(TABLE4_ROBOT, terrain, ctrl, ini, duration, TARGETS,
                      options=S.SimOptions(**opt)), ctrl


@pytest.fixture(scope="module")
def stiff_run():
    return _hop()


def test_friction_law_in_every_sample(stiff_run):
    r, _ = stiff_run
    mode = r.mode
    stick = np.isin(mode, [MODE_CODE["compression_stick"], MODE_CODE["restitution_stick"]])
    slip = np.isin(mode, [MODE_CODE["compression_slip"], MODE_CODE["restitution_slip"]])
    assert stick.any() and slip.any()
    # stick: the foot does not move and the force stays inside the cone (23)
    assert np.abs(r.qdot[stick, 2]).max() < 1e-15
    # (the stick→slip event sample itself lies past the cone boundary by <= event_tol)
    inside = stick & ~np.isin(r.t, r.event_times("stick_to_slip"))
    assert (np.abs(r.F_t[inside]) <= STIFF.mu_s * r.F_g[inside]).all()
    # slip: Coulomb force against the foot's motion (23)
    assert np.allclose(np.abs(r.F_t[slip]), STIFF.mu_c * r.F_g[slip], rtol=1e-12, atol=1e-12)
    moving = slip & (np.abs(r.qdot[:, 2]) > 1e-3)
    assert (np.sign(r.F_t[moving]) == -np.sign(r.qdot[moving, 2])).all()
    # flight: no ground force; contact: the foot is inside the ground
    assert (r.F_g[mode == MODE_CODE["flight"]] == 0).all()
    assert (r.F_g >= 0).all()


def test_gait_summary_and_events(stiff_run):
    r, _ = stiff_run
    kinds = [e.kind for e in r.events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert np.all(np.diff([e.t for e in r.events]) >= 0)
    g = r.gaits[1]
    assert g.t_start < g.t_apex < g.t_td < g.t_lo
    assert g.stance_time == pytest.approx(g.t_lo - g.t_td)
    assert 0 <= g.slip_duration <= g.stance_time
    k = np.argmin(np.abs(r.t - g.t_apex))
    assert g.apex_height == pytest.approx(r.body_pos[k, 1], abs=1e-12)
    assert abs(r.body_vel[k, 1]) <= 9.81 * 1e-9        # ẏ = 0 to g × event_tol
    lo = r.events_of("liftoff")[1]
    assert lo.t == g.t_lo


def test_controller_measurement(stiff_run):
    r, ctrl = stiff_run
    assert len(ctrl.calls) == len(r.events_of("foot_off"))
    m = ctrl.calls[1]
    assert m.t_prev_lo == ctrl.calls[0].t_lo
    assert m.t_td == pytest.approx(r.gaits[1].t_td) and m.t_lo == r.gaits[1].t_lo
    assert m.q_td[3] == pytest.approx(0.0, abs=1e-9)     # the foot at the surface
    assert m.body_vel_lo[1] > 0
    inside = (r.t >= m.t_td) & (r.t <= m.t_lo)
    assert m.y_body_min == pytest.approx(r.body_pos[inside, 1].min(), abs=1e-7)
    assert m.y_body_min <= r.body_pos[inside, 1].min()
    assert m.ground_work_normal < 0 and m.leg_damping_stance > 0
    assert m.actuator_work_flight != 0 and m.leg_damping_flight > 0
    assert 0 <= m.slip_duration <= m.stance_time


def test_slip_torque_then_stance_torque():
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8, slip_torque=-3.0,
                             slip_duration=0.02)
    r = S.simulate(TABLE4_ROBOT, SOFT, ctrl, ini, 0.4, TARGETS, options=S.SimOptions(max_gaits=1))
    t_td = r.event_times("touchdown")[0]
    sw = r.event_times("program_switch")[0]
    assert sw == pytest.approx(t_td + 0.02, abs=1e-12)
    contact = r.mode != MODE_CODE["flight"]
    early = contact & (r.t < sw - 1e-9)
    late = contact & (r.t > sw + 1e-9)
    assert np.allclose(r.tau[early], -3.0) and np.allclose(r.tau[late], -0.8)
    assert np.abs(r.tau).max() <= TABLE4_ROBOT.tau_max + 1e-12   # saturation at τ_max


def test_recompressions_rebounds_and_crater_memory():
    """Two-body-like vertical drop on the Fig. 6 ground: recompressions raise the impact
    instance i at one point, y_e grows at every maximum compression (λ_r^i increasing)."""
    robot = TABLE4_ROBOT.with_(m_l=0.1, I_l=0.1 * 0.3 ** 2 / 12)
    ini = S.flight_state(robot, robot.L + 0.01, 0.0)
    r = S.simulate(robot, FIG6_GROUND, FixedPDController(0.0, kp=0.0, kd=0.0), ini, 0.4,
                   Targets(0.3, 0.0), options=S.SimOptions(dt_contact=1e-5, max_gaits=1))
    mc = r.events_of("max_compression")
    assert len(r.events_of("recompression")) >= 2
    assert [e.info["i"] for e in mc] == list(range(1, len(mc) + 1))
    y_e = [e.info["y_e"] for e in mc]
    assert all(b > a for a, b in pairwise(y_e))
    lam_r = [e.info["lambda_r"] for e in mc]
    assert lam_r == pytest.approx([1 + 0.5 * (1 - math.exp(-i)) for i in range(1, len(mc) + 1)])
    assert len(r.stats["terrain_points"]) == 1


def test_bad_input():
    ctrl = FixedPDController(0.05)
    with pytest.raises(ValueError, match="below the ground"):
        S.simulate(TABLE4_ROBOT, SOFT, ctrl, S.DMState((0.3, 0.0, 0.0, -0.01), (0, 0, 0, 0)),
                   1.0, TARGETS)
    with pytest.raises(ValueError, match="duration"):
        S.simulate(TABLE4_ROBOT, SOFT, ctrl, S.flight_state(TABLE4_ROBOT, 0.35, 0.0), -1.0,
                   TARGETS)
    with pytest.raises(ValueError, match="rigid"):
        S.simulate(TABLE4_ROBOT, RIGID, ctrl, S.flight_state(TABLE4_ROBOT, 0.35, 0.0), 1.0,
                   TARGETS)
    with pytest.raises(ValueError, match="finite"):
        S.simulate(TABLE4_ROBOT, SOFT, ctrl,
                   S.DMState((0.3, 0.0, 0.0, math.nan), (0, 0, 0, 0)), 1.0, TARGETS)
    with pytest.raises(ValueError, match="rtol"):
        S.SimOptions(rtol=0.0)
    with pytest.raises(ValueError, match="M"):
        TABLE4_ROBOT.with_(M=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        S.flight_state(TABLE4_ROBOT, 0.35, 0.0, gamma=2.0)

    class Bad(Controller):
        def initial_program(self, targets):
            return TorqueProgram(gamma_td=math.nan)

        def on_foot_off(self, m, targets):
            return None
    with pytest.raises(ValueError, match="gamma_td"):
        S.simulate(TABLE4_ROBOT, SOFT, Bad(), S.flight_state(TABLE4_ROBOT, 0.35, 0.0), 1.0,
                   TARGETS)


@pytest.mark.parametrize("solver, max_steps", [("idas", 50), ("cvodes", 25)])
def test_integrator_failure_keeps_partial_result(solver, max_steps):
    # steps per output interval: enough in flight, too few in contact on 3 ms intervals
    # (IDAS fails in contact for 33-90 steps, CVODES for 15-50; both need fewer in flight)
    with pytest.raises(SimulationError) as info:
        _hop(max_num_steps=max_steps, dt_contact=3e-3, solver=solver)
    err = info.value
    assert err.t > 0 and err.mode != "flight"   # failed in contact, after the flight
    assert err.result is not None and err.result.status.startswith("error")
    assert err.result.t[-1] == pytest.approx(err.t)
    assert len(err.q) == 4 and np.isfinite(err.qdot).all()


def test_chattering_bound_stops_with_clear_error():
    with pytest.raises(SimulationError, match="chattering"):
        _hop(max_events_per_stance=2)


def test_fall_stops_the_run():
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.0)
    ctrl = FixedPDController(gamma_td=0.6, stance_torque=0.0)    # a touchdown angle too wide
    r = S.simulate(TABLE4_ROBOT, SOFT, ctrl, ini, 3.0, TARGETS)
    assert r.status.startswith("fell")
    assert r.events_of("fall")[0].info["y_body"] == pytest.approx(0.5 * TABLE4_ROBOT.L)


def test_two_body_rebounds_land_back_in_the_crater():
    """Fig. 7's rebound case: the lower body leaves with the CoM moving down (a rebound),
    lands back in its crater (instance i continues, y_e kept), and the stance ends only
    when the CoM moves up."""
    r = S.simulate_drop(0.1, 0.02, FIG6_GROUND.with_(k_g=1.0e7), 1.0,
                        options=S.SimOptions(dt_contact=5e-6),
                        upper=S.UpperBody(4.0, 12_000.0, 3.0, 0.3))
    offs = r.events_of("foot_off")
    assert [e.info["liftoff"] for e in offs][-1] is True
    assert any(not e.info["liftoff"] for e in offs)
    for off in offs[:-1]:
        k = np.searchsorted(r.t, off.t)
        assert r.ydot_com[k] <= 0.0                      # CoM still moving down
        nxt = next(e for e in r.events if e.kind == "touchdown" and e.t > off.t)
        assert nxt.info["i"] == off.info["i"] + 1       # the same point's next instance
        assert nxt.info["y_e"] == pytest.approx(off.info["y_e"])


def test_terrain_schedule_switches_ground_at_touchdown():
    """Soft until 0.3 s, then stiff: contacts after the change use the new ground and fresh
    terrain points."""
    ini = S.flight_state(TABLE4_ROBOT, 0.34, 0.6)
    ctrl = FixedPDController(gamma_td=0.06, stance_torque=-0.8)
    r = S.simulate(TABLE4_ROBOT, [(0.0, SOFT), (0.3, STIFF)], ctrl, ini, 0.7, TARGETS)
    change = r.events_of("terrain_change")[0]
    assert change.t == pytest.approx(0.3) and change.info["terrain"] == "stiff"
    after = [e.t for e in r.events_of("touchdown") if e.t > 0.3]
    assert after
    k = np.flatnonzero((r.t > after[0]) & (r.F_g > 0))[0:50]
    # the force law in contact after the change is the stiff one: F = k_g y^n (1 + 1.5 c_a ẏ_g)
    pen, vel = -r.q[k, 3], -r.qdot[k, 3]
    expected = (STIFF.k_g + STIFF.b_g * vel) * pen ** STIFF.n
    assert np.allclose(r.F_g[k], expected, rtol=1e-9)


def test_explicit_ode_form_solves_the_dae():
    """The 'cvodes' form's z = (q̈, F_t in stick), from Cholesky solves of H q̈ = T − V,
    zeroes the DAE residual H q̈ + V − T (and ẍ_ft in stick) at random states."""
    structures = dm_structures(S.SimOptions(solver="cvodes")).structures
    rng = np.random.default_rng(3)
    values = dict.fromkeys(PARAM_NAMES, 0.0)
    values.update(zip(PARAM_NAMES[:8], TABLE4_ROBOT.vector(), strict=True))
    # a torque program's pieces (a cubic feed-forward, a ramp of the reference) at t = 0.05 s
    values.update(tau_c=0.5, kp=150.0, kd=2.4, t_ff=0.02, ff_0=0.3, ff_1=-4.0, ff_3=50.0,
                  t_ref=0.01, ref_0=0.1, ref_1=-0.8, tau_max=4.0, k_g=STIFF.k_g,
                  b_g=STIFF.b_g, n=STIFF.n, lam=1.3, y_e=1e-4, s=1.0, mu_c=0.6, mu_s=0.7,
                  v_stick=1e-4, x_a=-1.0, x_b=1.0)
    p, t = np.array([values[n] for n in PARAM_NAMES]), 0.05
    for kind, dae in structures.items():
        for _ in range(5):
            x = np.r_[rng.uniform(0.25, 0.3), rng.uniform(-0.3, 0.3), rng.normal(),
                      -rng.uniform(0.0, 2e-3), rng.normal(size=4)]
            z = dae._fast["z"](x, p, t)[0].ravel()
            res = dae.algebraic_residual(x, z, p, t)
            assert np.abs(res).max() < 1e-9 * (1 + np.abs(z).max())
            if kind == "stick":
                assert z[2] == 0.0


def test_open_loop_torque_profile_is_applied_piecewise():
    """OpenLoopController: τ = values[k] between knots k and k+1 (saturated at τ_max), each
    knot a sample time (no integrator call straddles a step), no flight PD."""
    from monopod.controllers.pd import OpenLoopController
    knots, values = [0.0, 0.01, 0.025, 0.04], [1.0, -0.5, 10.0, 0.0]
    ini = S.flight_state(TABLE4_ROBOT, 0.40, 0.2)
    r = S.simulate(TABLE4_ROBOT, SOFT, OpenLoopController(knots, values), ini, 0.06, TARGETS)
    assert r.event_times("touchdown").size == 0
    ends = [*knots[1:], 0.06]
    for t0, t1, v in zip(knots, ends, values, strict=True):
        inside = (r.t > t0 + 1e-9) & (r.t < t1 - 1e-9)
        assert inside.sum() > 5
        assert np.all(r.tau[inside] == min(v, TABLE4_ROBOT.tau_max))
    for t in knots[1:]:
        assert np.min(np.abs(r.t - t)) < 1e-12
    # the actuator book: with τ constant on each piece, ∫ τ γ̇ dt = Σ τ_k (γ(t_k+1) − γ(t_k))
    gamma_at = [r.q[np.argmin(np.abs(r.t - t)), 1] for t in [*knots, 0.06]]
    W = sum(min(v, TABLE4_ROBOT.tau_max) * (g1 - g0)
            for v, g0, g1 in zip(values, gamma_at[:-1], gamma_at[1:], strict=True))
    assert r.energy[-1, 0] == pytest.approx(W, rel=1e-6, abs=1e-9)


def test_open_loop_bad_input():
    from monopod.controllers.pd import OpenLoopController
    with pytest.raises(ValueError, match="increasing"):
        OpenLoopController([0.0, 0.02, 0.01], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="one per knot"):
        OpenLoopController([0.0, 0.01], [1.0])
    with pytest.raises(ValueError, match="finite"):
        OpenLoopController([0.0, math.nan], [1.0, 2.0])


@pytest.mark.parametrize("terrain", ["soft", "moderate", "stiff"])
def test_robust_to_the_5N_contact_end_threshold(terrain):
    """docs/OPEN_POINTS.md, point 6: the paper's Matlab run ended a contact when F_g fell below
    5 N. With that criterion (SimOptions.contact_end_force = 5 N) x-MP-II still hops the
    same gaits: contacts end at 5 N, stances ~1-3 ms shorter, apex heights within 1 mm, apex
    speeds within x-MP-II's own gait-to-gait swing (±0.02 m/s) and their steady mean within
    0.005 m/s, the books still close (to 1e-5 of the stride energy at rtol 1e-7; IDAS at
    the default rtol 1e-6 leaves ~7e-6 of it), nothing chatters."""
    from monopod.controllers.xmp2 import XMP2Controller
    from monopod.params import TABLE3_TERRAINS
    runs = {}
    for force in (0.0, 5.0):
        runs[force] = S.simulate(TABLE4_ROBOT, TABLE3_TERRAINS[terrain],
                                 XMP2Controller(TABLE4_ROBOT),
                                 S.flight_state(TABLE4_ROBOT, 0.33, 0.8), 2.0,
                                 Targets(0.33, 0.8),
                                 options=S.SimOptions(contact_end_force=force, rtol=1e-7))
    ref, cut = runs[0.0], runs[5.0]
    assert cut.status == ref.status == "complete"
    assert len(cut.gaits) == len(ref.gaits) >= 7
    assert not cut.events_of("rebound")
    for e in cut.events_of("foot_off"):
        k = np.flatnonzero(cut.t == e.t)[0]
        assert cut.F_g[k] == pytest.approx(5.0, abs=1e-3)
    for a, b in zip(ref.gaits, cut.gaits, strict=True):
        assert 0.0 < a.stance_time - b.stance_time < 5e-3
        assert abs(b.balance_residual) < 1e-5 * b.stride_energy
    for a, b in zip(ref.gaits[1:], cut.gaits[1:], strict=True):      # gait 0 starts at its apex
        assert b.apex_height == pytest.approx(a.apex_height, abs=1e-3)
        assert b.apex_speed == pytest.approx(a.apex_speed, abs=3e-2)   # x-MP-II's own
    speeds = [[g.apex_speed for g in r.gaits[-4:]] for r in (ref, cut)]  # ±0.02 m/s swing
    assert np.mean(speeds[1]) == pytest.approx(np.mean(speeds[0]), abs=5e-3)
    with pytest.raises(ValueError, match="contact_end_force"):
        S.SimOptions(contact_end_force=-1.0)


def test_idas_and_cvodes_agree():
    """The implicit DAE on IDAS and the explicit ODE form on CVODES are the same model: at
    rtol 1e-9 their event times agree to 1e-7 s over four gaits."""
    runs = [_hop(rtol=1e-9, atol=1e-11, solver=solver)[0] for solver in ("idas", "cvodes")]
    kinds = ("touchdown", "max_compression", "slip_to_stick", "stick_to_slip", "foot_off",
             "apex")
    for kind in kinds:
        a, b = (r.event_times(kind) for r in runs)
        assert len(a) == len(b) >= 2
        assert np.max(np.abs(a - b)) < 1e-7


@pytest.mark.parametrize("terrain", [SOFT, STIFF], ids=["soft", "stiff"])
def test_events_do_not_depend_on_how_the_run_is_chunked(terrain):
    """The chunks are a numerical device (DetailedModel.chunk_plan sizes them to the phases of
    the previous contact): with other grids, and so other chunks, IDAS restarts and step
    sequences, the same events come out at rtol 1e-10, at the level of the integration
    error: below 1e-8 s (our IDAS and scipy's Radau, both at rtol 1e-10, agree to ~5e-9 s
    in make bench; the largest differences here, ~5e-9 s, are in stick_to_slip and
    max_compression, whose guards fall slowly). With n_grid = 13 a chunk spans at most
    8 x 13 grid intervals (10.4 ms in contact), so the run takes over twice the calls."""
    runs = [_hop(terrain, duration=1.2, rtol=1e-10, atol=1e-11, n_grid=n)[0]
            for n in (100, 13)]
    a, b = ([(e.kind, e.t) for e in r.events] for r in runs)
    assert [k for k, _ in a] == [k for k, _ in b]
    assert sum(k == "touchdown" for k, _ in a) >= 3
    assert max(abs(ta - tb) for (_, ta), (_, tb) in zip(a, b, strict=True)) < 1e-8
    assert runs[1].stats["integrator_calls"] > 2 * runs[0].stats["integrator_calls"]
