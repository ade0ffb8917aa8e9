"""`monopod optimize` on failure: the cause with its evidence, the nearest set points with a
stride (the envelope table when it covers the ground, else a short scan), the option that
raises the budget, exit status 4; the routes and budgets --help states are the code's."""
import importlib

import pytest

from monopod import cli, ocp
from monopod.ocp import stride
from monopod.ocp.solution import RouteAttempt

SPENT = (RouteAttempt(route="slip", outcome="Maximum_Iterations_Exceeded", iterations=300),
         RouteAttempt(route="xmp2", outcome="Maximum_Iterations_Exceeded", iterations=300),
         RouteAttempt(route="held_gait", outcome="not_tried", iterations=0,
                      detail="the budget of 600 IPOPT iterations was spent"))


@pytest.fixture
def failing(monkeypatch, tmp_path):
    """optimize in an empty folder (no envelope table), x-MP-II without a stride, and a
    solve that spends its budget; the arguments solve_stride got are in the dict."""
    got = {}

    def no_reference(*args, **kwargs):
        raise ocp.WarmStartError("x-MP-II fell")

    def spent(*args, **kwargs):
        got.update(kwargs)
        raise ocp.OcpFailed("every route failed", "Maximum_Iterations_Exceeded", 300, 9.0,
                            attempts=SPENT)

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(ocp, "xmp2_stride", no_reference)
    monkeypatch.setattr(ocp, "solve_stride", spent)
    return got


def test_a_spent_budget_says_so_names_a_stride_nearby_and_the_option(failing, capsys):
    assert cli.main(["optimize", "--terrain", "soft", "--h-des", "0.33",
                     "--xdot-des", "0.8"]) == 4
    out = capsys.readouterr().out
    assert "cause: budget" in out
    assert "iteration limit reached by slip (300 iterations), xmp2 (300 iterations)" in out
    assert "not tried: held_gait" in out
    # the scan solves for real: the spring-mass stride at 0.7 m/s on soft ground exists
    assert "a stride exists nearby at: h_des 0.33 m, xdot_des 0.7 m/s (scan)" in out
    assert "next: raise the budget: --max-iterations N (now 600)" in out
    assert "wrote" not in out


def test_the_envelope_table_answers_for_its_own_grounds(failing, tmp_path, capsys):
    import pandas as pd

    (tmp_path / "reproduction").mkdir()
    pd.DataFrame([{"kg": 5e4, "max_lambda": 1.0, "h_des": 0.36, "mu_s": 0.6, "mu_c": 0.5,
                   "c_a": 0.2, "n": 1.5, "allow_slip": True, "intervals_mps": "[[0.3, 0.6]]",
                   "intervals_no_slip_mps": "[[0.3, 0.6]]", "speeds": "[]"}]).to_parquet(
        tmp_path / "reproduction" / "envelope.parquet")
    assert cli.main(["optimize", "--terrain", "kg=50000", "--h-des", "0.36",
                     "--xdot-des", "1.2"]) == 4
    assert ("a stride exists nearby at: h_des 0.36 m, xdot_des 0.6 m/s (envelope)"
            in capsys.readouterr().out)


def test_max_iterations_reaches_the_solver(failing, monkeypatch):
    monkeypatch.setattr(importlib.import_module("monopod.ocp.nearest"), "nearest_strides",
                        lambda *args, **kwargs: [])
    assert cli.main(["optimize", "--max-iterations", "1500"]) == 4
    assert failing["max_iterations"] == 1500
    cli.main(["optimize"])
    assert failing["max_iterations"] is None      # solve_stride's default: 600 with auto


@pytest.mark.parametrize("bad", ["0", "-5", "2.5", "many"])
def test_a_bad_budget_is_bad_input(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["optimize", "--max-iterations", bad])
    assert exc.value.code == 2
    assert "--max-iterations" in capsys.readouterr().err


def test_help_lists_every_route_and_the_budgets_of_the_code(capsys):
    with pytest.raises(SystemExit):
        cli.main(["optimize", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in stride.ROUTES:
        assert f"{name}:" in text
    assert "auto tries " + ", ".join(stride.AUTO_ROUTES) in text
    assert "crude tries " + ", ".join(stride.CRUDE_ROUTES) in text
    assert f"default with auto: {stride.AUTO_BUDGET_ITERATIONS}" in text
    assert f"stopping after {stride.AUTO_SOLVE_ITERATIONS}" in text
    assert "not seconds" in text


@pytest.mark.parametrize("argv", [["optimize", "--terrain", "soft"],
                                  ["compare", "--duration", "1"]])
def test_the_advice_quotes_the_budget_given(failing, monkeypatch, capsys, argv):
    """With --max-iterations N the advice to raise the budget names N, not the default."""
    from monopod import comparison
    from monopod.ocp import nearest

    monkeypatch.setattr(comparison, "solve_stride", ocp.solve_stride)   # the spent budget
    monkeypatch.setattr(nearest, "nearest_strides", lambda *args, **kwargs: [])
    assert cli.main([*argv, "--h-des", "0.33", "--xdot-des", "0.8",
                     "--max-iterations", "150"]) == 4
    assert "next: raise the budget: --max-iterations N (now 150)" in capsys.readouterr().out


@pytest.mark.parametrize("terminal", [True, False])
def test_the_scan_for_nearby_strides_has_a_bar_on_a_terminal(monkeypatch, terminal):
    """On a terminal the scan gets a bar's callback (it may take a minute), else none."""
    import io
    import sys

    from monopod.cli.optimize import failure_report
    from monopod.ocp import nearest
    from monopod.params import SOFT, TABLE4_ROBOT

    given = []

    def scan(*args, progress=None, **kwargs):
        given.append(progress)
        for set_point in ((0.33, 0.7), (0.33, 0.9)):
            if progress is not None:
                progress(set_point)
        return []

    class Stream(io.StringIO):
        def isatty(self):
            return terminal

    monkeypatch.setattr(nearest, "nearest_strides", scan)
    monkeypatch.setattr(sys, "stderr", Stream())
    failed = ocp.OcpFailed("every route failed", "Maximum_Iterations_Exceeded", 300, 9.0,
                           attempts=SPENT)
    failure_report(failed, TABLE4_ROBOT, SOFT, 0.33, 0.8, log=lambda line: None)
    assert len(given) == 1 and callable(given[0]) is terminal
