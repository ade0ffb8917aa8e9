"""Bad input on the command line: `monopod simulate` exits 2 and names the parameter as the
value given (a repeated terrain parameter, NaN or huge targets)."""
import pytest

from monopod import cli


def _cli_error(args, capsys) -> str:
    """The message of `monopod simulate ARGS`, which must exit 2 (bad input; argparse's own
    errors exit through SystemExit)."""
    try:
        code = cli.main(["simulate", *args])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    return capsys.readouterr().err


@pytest.mark.parametrize("terrain, named", [("kg=2e5,kg=3e5,mu_s=0.6,mu_c=0.5", "kg repeats kg"),
                                            ("kg=2e5,k_g=3e5,mu_s=0.6,mu_c=0.5", "k_g repeats kg"),
                                            ("kg=2e5,mu_s=0.6,mu_c=0.5,mu_s=0.7", "mu_s repeats")])
def test_the_cli_refuses_a_terrain_parameter_given_twice(terrain, named, capsys):
    assert named in _cli_error([f"--terrain={terrain}"], capsys)


@pytest.mark.parametrize("option, value, named", [
    ("--h-des", "nan", "nan must be a finite number"), ("--h-des", "1e300", "h_des = 1e+300"),
    ("--xdot-des", "-1e300", "xdot_des = -1e+300"), ("--xdot-des", "nan", "xdot_des = nan")])
def test_the_cli_names_nan_and_huge_targets_as_themselves(option, value, named, capsys):
    err = _cli_error([f"{option}={value}"], capsys)
    assert named in err and "leg length" not in err
