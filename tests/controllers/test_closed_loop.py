"""Controllers in the loop of the DM simulator: the energy balance (47) under our reading of
(48), x-MP-II on each Table-3 terrain (the acceptance of monopod.studies), torque limits, a
tiny CLI run."""
from __future__ import annotations

import json

import numpy as np
import pytest

from monopod import cli, energy_audit, sim, studies
from monopod.controllers.base import Targets
from monopod.controllers.gait import flight_actuator_work, gait_damping, ground_dissipation
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import MODERATE, TABLE3_TERRAINS, TABLE4_ROBOT
from monopod.reproduce import common, fig2
from monopod.reproduce.schedules import FIG2
from monopod.studies import APEX_TOLERANCE_M, SETTLE_GAITS, SPEED_TOLERANCE_MPS


class Recording(XMP2Controller):
    """x-MP-II that keeps every accepted StanceMeasurement."""

    def __init__(self, robot):
        super().__init__(robot)
        self.measurements = []

    def on_foot_off(self, m, targets):
        prog = super().on_foot_off(m, targets)
        if prog is not None:
            self.measurements.append(m)
        return prog


@pytest.fixture(scope="module")
def moderate_run():
    ctrl = Recording(TABLE4_ROBOT)
    res = sim.simulate(TABLE4_ROBOT, MODERATE, ctrl, sim.flight_state(TABLE4_ROBOT, 0.33, 0.8),
                       2.0, Targets(0.33, 0.8))
    return ctrl, res


def test_energy_balance_47_closes_with_the_flight_reading_of_48(moderate_run):
    """Per simulated gait, (47) with the gait's own losses and its realised end energy in
    place of E_des must return the stance work the actuator actually did. The flight-only
    reading of (48) does; the whole-gait reading misses by that stance work."""
    ctrl, res = moderate_run
    by_lo = {round(g.t_lo, 9): g for g in res.gaits if np.isfinite(g.t_lo)}
    checked = 0
    for m in ctrl.measurements:
        g = by_lo.get(round(m.t_lo, 9))
        if g is None or g.index == 0:
            continue
        dE = g.energy_end - g.energy_start                       # exact (dm_energy)
        losses = ground_dissipation(m) + gait_damping(m)          # (32), (49)
        flight = dE + losses - flight_actuator_work(m)            # (47), flight reading
        whole = dE + losses - (m.actuator_work_flight + m.actuator_work_stance)
        W_s = m.actuator_work_stance
        assert abs(W_s) > 0.01
        assert flight == pytest.approx(W_s, abs=0.02 * abs(W_s) + 1e-4)
        assert abs(whole - W_s) > 0.9 * abs(W_s)
        checked += 1
    assert checked >= 4


def test_torque_is_bounded_and_programs_saturate(moderate_run):
    ctrl, res = moderate_run
    assert np.max(np.abs(res.tau)) <= TABLE4_ROBOT.tau_max + 1e-9
    assert all(abs(s.tau_s) <= TABLE4_ROBOT.tau_max for s in ctrl.steps)


def _run_on(terrain, controller="xmp2"):
    return studies.closed_loop(controller, TABLE3_TERRAINS[terrain], h_des=0.33, xdot_des=0.8,
                               h0=0.32, xdot0=1.0, duration=3.8)


def _settled_rows(run):
    """The gait rows after the SETTLE_GAITS allowed to settle, of a run that neither failed
    nor fell (at least 4 of them)."""
    assert run.error is None and not run.fell
    rows = run.gait_rows()[SETTLE_GAITS:]
    assert len(rows) >= 4
    return rows


@pytest.fixture(scope="module")
def table3_runs():
    return {name: _run_on(name) for name in ("stiff", "moderate", "soft")}


@pytest.fixture(scope="module")
def table3_full_runs():
    return {name: _run_on(name, "xmp2_full") for name in ("stiff", "moderate", "soft")}


@pytest.mark.slow
@pytest.mark.parametrize("terrain", ["stiff", "moderate", "soft"])
def test_xmp2_keeps_hopping_and_holds_apex_height_on_each_table3_terrain(terrain, table3_runs):
    """From Fig. 10's start (0.32 m, 1.0 m/s) to (0.33 m, 0.8 m/s): no fall, no simulator
    failure, and within 8 gaits the apex error is below 5 mm."""
    for r in _settled_rows(table3_runs[terrain]):
        assert abs(r["apex_height_m"] - 0.33) < APEX_TOLERANCE_M


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "x-MP-II as specified (energies (45), (46) without the leg mass) settles about 0.09 m/s "
    "below xdot_des: in steady state E_lo(46) = E_des(45) to 0.01 J, but between liftoff "
    "and apex the body gives the 0.5 kg leg ~0.15 J per gait (the leg leaves the ground at "
    "half the body's speed and 4 cm lower relative to it) that (45)-(46) do not count. The "
    "full-energy variant (43), (44) meets the acceptance (next test); the extra shortfall "
    "scales with m_l (test_the_table2_extra_speed_shortfall_scales_with_the_leg_mass). "
    "REPORT.md fig10."))
@pytest.mark.parametrize("terrain", ["stiff", "moderate", "soft"])
def test_xmp2_meets_the_speed_acceptance_on_each_table3_terrain(terrain, table3_runs):
    """The acceptance of monopod.studies: within 8 gaits the mean-speed error is below
    0.05 m/s."""
    for r in _settled_rows(table3_runs[terrain]):
        assert abs(r["mean_speed_mps"] - 0.8) < SPEED_TOLERANCE_MPS


@pytest.mark.slow
@pytest.mark.parametrize("terrain", ["stiff", "moderate", "soft"])
def test_xmp2_with_full_energies_43_44_meets_the_acceptance_on_each_table3_terrain(
        terrain, table3_full_runs):
    """energy_model="full": the leg's energy counted, mean speed and apex within the
    acceptance bounds of monopod.studies within 8 gaits after the start, no fall."""
    run = table3_full_runs[terrain]
    assert run.controller.energy_model == "full"
    for r in _settled_rows(run):
        assert abs(r["mean_speed_mps"] - 0.8) < SPEED_TOLERANCE_MPS
        assert abs(r["apex_height_m"] - 0.33) < APEX_TOLERANCE_M


def test_cli_simulate_writes_npz_and_gait_json(tmp_path, capsys):
    out, js = tmp_path / "run.npz", tmp_path / "gaits.json"
    code = cli.main(["simulate", "--controller", "xmp2", "--terrain", "stiff", "--duration",
                     "0.8", "--out", str(out), "--json", str(js)])
    assert code == 0
    document = json.loads(js.read_text())
    assert document["status"] == "complete"
    gaits = document["gaits"]
    assert gaits and {"apex_height_m", "apex_speed_mps"} <= set(gaits[0])
    assert out.exists() and "apex" in capsys.readouterr().out


def test_raibert_on_the_sm_fig2_case_settles_its_speed_with_the_chosen_gain():
    """The criterion behind RAIBERT_KX and RAIBERT_STANCE_TORQUE_SM (controllers/raibert.py):
    on the Fig. 2 case the speed settles within 0.05 m/s in at most 8 gaits, and the apex
    of the energy-neutral torque ends near h_des; a tenth of the gain leaves a large
    steady speed error (the constant torque pushes the body forward)."""
    run = studies.run_study("raibert", FIG2)
    e = studies.segment_errors(run)["rigid"]
    assert run.error is None and not run.fell
    assert e["settle_gaits"] is not None and e["settle_gaits"] <= SETTLE_GAITS
    assert e["apex_error_m"] < APEX_TOLERANCE_M
    weak = studies.segment_errors(studies.run_study("raibert", FIG2, k_x=0.015))["rigid"]
    assert weak["speed_error_mps"] > 3 * e["speed_error_mps"]


def test_apex_energy_breakdown_closes_and_its_split_is_the_apex_state(table3_full_runs):
    """energy_audit.apex_energy_breakdown: the books from liftoff to apex close against the
    generated dm_energy to integration accuracy, the losses are losses, and the body's terms
    are the apex's own: ½ M (ẋ_apex² − ẋ_des²) and M g (y_apex − h_des)."""
    run = table3_full_runs["moderate"]
    rows = energy_audit.apex_energy_breakdown(run)
    assert len(rows) >= 10
    apex = {g.index: g for g in run.result.gaits}
    M, g = TABLE4_ROBOT.M, TABLE4_ROBOT.g
    for r in rows:
        assert abs(r["residual"]) < 1e-4
        assert r["hip_damping"] > 0.0 and r["leg_damping"] >= 0.0
        a = apex[r["gait"]]
        assert r["body_speed"] == pytest.approx(0.5 * M * (a.apex_speed ** 2 - 0.8 ** 2), abs=1e-6)
        assert r["body_height"] == pytest.approx(M * g * (a.apex_height - 0.33), abs=1e-6)
    with pytest.raises(ValueError, match="x-MP-II"):
        energy_audit.apex_energy_breakdown(_run_on("stiff", "raibert"))


def test_report_words_are_decided_by_the_numbers():
    """fig2/fig10 comments: 'opposite', 'grows', 'falls' come from the data."""
    assert common.trend([1.0, 2.0, 3.0]) == "grows"
    assert common.trend([3.0, 2.0, 1.0]) == "falls"
    assert common.trend([1.0, 3.0, 2.0]) == "is not monotonic"
    seg = type("Seg", (), {"h_des": 0.33, "xdot_des": 0.8})
    hist = lambda settle: {"settle": settle, "steady": 0.01, "overshoot": -0.05}
    assert "opposite" in fig2.speed_comment({"raibert": hist(6), "mp": hist(1)}, seg)
    assert fig2.speed_comment({"raibert": hist(1), "mp": hist(6)}, seg).startswith("Agrees")


@pytest.mark.slow
def test_the_table2_extra_speed_shortfall_scales_with_the_leg_mass():
    """The explanation of the xfail above as a physics check. The Table-2 variant's speed
    shortfall = the full-energy variant's (the liftoff-to-apex flight terms (47) does not aim
    at, independent of m_l) + the leg-mass term (45), (46) drop, which is proportional to m_l:
    a ten times lighter leg must leave about a tenth of the extra shortfall (stiff ground,
    steady start, mean over the last 5 gaits)."""
    def tail_speed_error(robot, energy_model):
        res = sim.simulate(robot, TABLE3_TERRAINS["stiff"],
                           XMP2Controller(robot, energy_model=energy_model),
                           sim.flight_state(robot, 0.33, 0.8), 3.0, Targets(0.33, 0.8))
        speeds = [g.apex_speed for g in res.gaits if np.isfinite(g.apex_speed)][-5:]
        assert len(speeds) == 5
        return abs(float(np.mean(speeds)) - 0.8)

    light_leg = TABLE4_ROBOT.with_(m_l=TABLE4_ROBOT.m_l / 10)
    full = tail_speed_error(TABLE4_ROBOT, "full")
    extra_heavy = tail_speed_error(TABLE4_ROBOT, "approximate") - full
    extra_light = tail_speed_error(light_leg, "approximate") - full
    assert extra_heavy > SPEED_TOLERANCE_MPS      # most of the xfail's shortfall
    assert abs(extra_light) < 0.2 * extra_heavy   # ~1/10 expected (measured ~0.11)
