"""Exit codes of every command (0 ok, 1 fell, 2 bad input or unusable output path, 3 simulator
stopped, 4 optimisation failed, 130 interrupted). Each command's bad input, output paths
included, is in its own module, test_<command>.py."""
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


@pytest.mark.slow
def test_ctrl_c_stops_the_run_keeps_it_and_exits_130(tmp_path):
    """SIGINT during a long run: exit 130, no traceback, the partial result written to
    --out and --json and marked interrupted."""
    out, js = tmp_path / "run.npz", tmp_path / "gaits.json"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    # SIGINT's default action, as a terminal's foreground command has it (a suite run in the
    # background, e.g. under nohup, passes SIGINT on ignored, and an ignored Ctrl-C stays so)
    proc = subprocess.Popen([sys.executable, "-m", "monopod.cli", "simulate", "--duration",
                             "300", "--out", str(out), "--json", str(js)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(6.0)     # well past the imports and the integrators' construction
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    status = json.loads(js.read_text())["status"]
    assert status.startswith("interrupted at t = ")
    result = SimResult.load(out)
    assert result.status == status and 0.0 < result.t[-1] < 300.0
