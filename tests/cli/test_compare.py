"""`monopod compare`: one table and --json of the optimum and the controllers; exit 0, 2 on
bad input, 4 when the optimisation failed (the controllers' rows still printed), 130 when
interrupted."""
import importlib
import json

import pytest

from monopod import cli, comparison, ocp

NEAREST = importlib.import_module("monopod.ocp.nearest")


def test_the_optimum_beside_a_controller_in_the_table_and_the_json(tmp_path, capsys):
    out = tmp_path / "compare.json"
    assert cli.main(["compare", "--terrain", "soft", "--h-des", "0.33", "--xdot-des", "0.8",
                     "--controllers", "xmp2_robust", "--duration", "3",
                     "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "optimal" in printed and "xmp2_robust" in printed and "N²m²s" in printed
    data = json.loads(out.read_text())
    optimal, robust = data["rows"]
    assert (optimal["name"], robust["name"]) == ("optimal", "xmp2_robust")
    assert data["ocp_failed"] is False
    assert robust["held"] and robust["ratio"] == pytest.approx(robust["effort_N2m2s"]
                                                               / optimal["effort_N2m2s"])
    assert f"{robust['ratio']:.3g}" in printed


@pytest.mark.parametrize("argv", [["--controllers", "xmp3"], ["--controllers", ","],
                                  ["--json", "table.txt"], ["--h-des", "0.2"],
                                  ["--max-iterations", "0"]])
def test_bad_input_is_2(argv, capsys):
    try:
        code = cli.main(["compare", *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2


def test_a_failed_optimisation_is_4_and_the_controllers_are_still_printed(monkeypatch,
                                                                          tmp_path, capsys):
    def failing(*args, **kwargs):
        raise ocp.OcpFailed("every route failed", "Infeasible_Problem_Detected", 12, 0.5)

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(comparison, "solve_stride", failing)
    monkeypatch.setattr(NEAREST, "nearest_strides", lambda *args, **kwargs: [])
    out = tmp_path / "compare.json"
    assert cli.main(["compare", "--controllers", "xmp2_robust", "--duration", "2",
                     "--json", str(out)]) == 4
    printed = capsys.readouterr().out
    assert "xmp2_robust" in printed and "no stride found (Infeasible_Problem_Detected)" in printed
    assert "cause: infeasible" in printed and "next:" in printed
    data = json.loads(out.read_text())
    assert data["ocp_failed"] is True and data["rows"][1]["effort_N2m2s"] is not None


def test_an_interrupt_is_130(monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(comparison, "compare", interrupted)
    assert cli.main(["compare", "--controllers", "xmp2_robust"]) == 130


@pytest.mark.slow
def test_the_reported_terrain_gives_the_controllers_row_and_says_why_no_optimum(tmp_path,
                                                                                 capsys):
    """The report's ground (k_g 1e5, μ 0.5/0.4, max λ 2.5) at 0.34 m and 0.6 m/s: route auto
    finds no stride within a budget of 100 iterations (the first route, the replay, spends
    it), so the exit status is 4 and the advice names that budget; xmp2_robust's row is
    there, with its effort, and without a ratio, since its apex stays below the set point."""
    out = tmp_path / "compare.json"
    code = cli.main(["compare", "--terrain", "kg=100000,mu_s=0.5,mu_c=0.4,max_lambda=2.5",
                     "--h-des", "0.34", "--xdot-des", "0.6", "--controllers", "xmp2_robust",
                     "--max-iterations", "100", "--json", str(out)])
    assert code == 4
    printed = capsys.readouterr().out
    assert "cause: budget" in printed and "--max-iterations N (now 100)" in printed
    robust = json.loads(out.read_text())["rows"][1]
    assert robust["name"] == "xmp2_robust" and not robust["fell"]
    assert robust["effort_N2m2s"] > 0 and robust["ratio"] is None and not robust["held"]
