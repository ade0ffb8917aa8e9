"""Hostile input to `monopod animate`: a missing run, a stride file instead of a run, an
unusable --out: exit 2, saying what the file is and what to run instead."""
from types import SimpleNamespace

import numpy as np

from monopod.ocp.solution import StrideSolution
from tests.helpers.hostile import refused


def _stride_file(path):
    """A file as `monopod optimize --out` writes it (StrideSolution.save), small numbers."""
    fields = dict(objective="effort", terrain="soft", h_des=0.33, xdot_des=0.8,
                  durations=np.ones(3), t=np.linspace(0, 1, 5), phase=np.zeros(5),
                  q=np.zeros((5, 4)), qdot=np.zeros((5, 4)), tau=np.zeros(5),
                  F_t=np.zeros(5), F_g=np.zeros(5), torque_t=np.zeros(3), torque=np.zeros(3),
                  y_e=0.0, cost=1.0, effort=1.0, positive_work=0.5, status="Solve_Succeeded",
                  iterations=10, solve_time_s=1.0, resimulation_defect=1e-6,
                  phases=["flight", "stance", "flight"], in_place=False, speed="apex")
    StrideSolution.save(SimpleNamespace(**fields), path)


def test_a_missing_run_is_named(tmp_path, capsys):
    err = refused(["animate", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "a.gif")],
                  capsys)
    assert f"cannot read the run {tmp_path / 'missing.npz'}" in err


def test_a_stride_file_says_what_it_is_and_what_to_run(tmp_path, capsys):
    stride = tmp_path / "stride.npz"
    _stride_file(stride)
    err = refused(["animate", str(stride), "--out", str(tmp_path / "a.gif")], capsys)
    assert f"{stride} is an optimal stride (saved by 'monopod optimize --out')" in err
    assert (f"monopod optimize --terrain soft --h-des 0.33 --xdot-des 0.8 --speed apex "
            f"--objective effort --guess {stride} --animate FILE.gif") in err


def test_an_unusable_out_is_named(tmp_path, capsys):
    run = str(tmp_path / "run.npz")
    assert "must end in" in refused(["animate", run, "--out", str(tmp_path / "a.avi")], capsys)
    err = refused(["animate", run, "--out", "/proc/a.gif"], capsys)
    assert "--out /proc/a.gif: the folder /proc cannot be written" in err
