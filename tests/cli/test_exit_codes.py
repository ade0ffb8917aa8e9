"""Exit codes of every command (0 ok, 1 fell, 2 bad input or unusable output path, 3 simulator
stopped, 4 optimisation failed, 130 interrupted) and output paths checked before the run."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from monopod import cli
from monopod.results import SimResult

SHORT = ["--duration", "0.4"]


def test_simulate_ok_is_0_and_a_fall_is_1(tmp_path):
    assert cli.main(["simulate", "--terrain", "moderate", *SHORT]) == 0
    # the fixed PD's defaults fall within a few gaits on the Detailed Model
    assert cli.main(["simulate", "--controller", "pd", "--terrain", "moderate",
                     "--duration", "3"]) == 1


def test_a_stopped_simulator_is_3_and_keeps_the_partial_result(tmp_path, capsys):
    """Heavy ground damping (c_a = 5 s/m) pulls the foot out faster than the force law can
    follow: a tensile release, which the model does not describe."""
    out, js = tmp_path / "run.npz", tmp_path / "gaits.json"
    code = cli.main(["simulate", "--terrain", "kg=200000,mu_s=0.6,mu_c=0.5,c_a=5",
                     "--duration", "1", "--out", str(out), "--json", str(js)])
    assert code == 3
    assert "simulator stopped" in capsys.readouterr().err
    assert json.loads(js.read_text())["status"].startswith("error: tensile release")
    assert SimResult.load(out).status.startswith("error")


@pytest.mark.parametrize("option, name", [
    ("--out", "run.csv"), ("--out", "run"), ("--json", "gaits.txt"), ("--plot", "fig"),
    ("--plot", "fig.jpg"), ("--animate", "run.avi")])
def test_a_wrong_extension_is_refused_before_the_run(option, name, tmp_path, capsys):
    path = tmp_path / name
    assert cli.main(["simulate", option, str(path), *SHORT]) == 2
    err = capsys.readouterr().err
    assert option in err or name in err
    assert "must end in" in err
    assert not list(tmp_path.iterdir())          # nothing written, not even renamed


def test_a_directory_or_a_missing_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "runs.npz"
    folder.mkdir()
    assert cli.main(["simulate", "--out", str(folder), *SHORT]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert cli.main(["simulate", "--out", str(tmp_path / "nowhere" / "run.npz"), *SHORT]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    assert cli.main(["simulate", "--json", str(folder / "g.json"), *SHORT]) == 2


def test_bad_input_is_2_for_every_command(tmp_path, capsys):
    assert cli.main(["animate", str(tmp_path / "missing.npz"), "--out",
                     str(tmp_path / "a.gif")]) == 2
    assert cli.main(["optimize", "--out", str(tmp_path / "stride.csv")]) == 2
    assert cli.main(["demo", "--plot", str(tmp_path / "demo.txt")]) == 2
    assert cli.main(["stability", "--json", str(tmp_path / "mu.txt")]) == 2
    assert cli.main(["reproduce", "no_such_figure"]) == 2


@pytest.mark.slow
def test_ctrl_c_stops_the_run_keeps_it_and_exits_130(tmp_path):
    """SIGINT during a long run: exit 130, no traceback, the partial result written to
    --out and --json and marked interrupted."""
    out, js = tmp_path / "run.npz", tmp_path / "gaits.json"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen([sys.executable, "-m", "monopod.cli", "simulate", "--duration",
                             "300", "--out", str(out), "--json", str(js)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(6.0)     # well past the imports and the integrators' construction
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    status = json.loads(js.read_text())["status"]
    assert status.startswith("interrupted at t = ")
    result = SimResult.load(out)
    assert result.status == status and 0.0 < result.t[-1] < 300.0
