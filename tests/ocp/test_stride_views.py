"""An optimal stride plots itself and animates beside x-MP-II's from the command line."""
from PIL import Image

from monopod import cli
from monopod.ocp import solve_stride
from monopod.params import SOFT, TABLE4_ROBOT


def test_a_stride_plots_itself():
    stride = solve_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, objective="effort", guess="crude")
    fig = stride.plot()
    assert len(fig.axes) == 3
    assert fig.axes[0].get_lines()            # the torque is drawn


def test_optimize_animates_the_optimum_beside_x_mp_ii(tmp_path, capsys):
    gif = tmp_path / "stride.gif"
    code = cli.main(["optimize", "--terrain", "soft", "--h-des", "0.33", "--xdot-des", "0.8",
                     "--guess", "crude", "--animate", str(gif)])
    assert code == 0, capsys.readouterr()
    with Image.open(gif) as image:
        assert image.n_frames > 10
    assert cli.main(["optimize", "--animate", str(tmp_path / "stride.avi")]) == 2
