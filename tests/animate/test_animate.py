"""Animations: frame counts, what is drawn where (pixels), the three file formats read
back, the CLI's exit codes, and the terrain memory replayed from the events against the
simulator's own memory."""
import math

import imageio
import matplotlib.colors as mcolors
import numpy as np
import pytest
from PIL import Image

from monopod import StrideSolution, animate, xmp2_stride  # facade: stable across the ocp split
from monopod.cli import main
from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import MODERATE, SOFT, STIFF, TABLE4_ROBOT, permanent_deformation
from monopod.results import SimResult
from monopod.sim import SimOptions, flight_state, simulate
from monopod.terrain import TerrainSchedule

CLAY = permanent_deformation(STIFF, max_lambda=3.0)


@pytest.fixture(scope="module")
def run() -> SimResult:
    """0.7 s of x-MP-II on stiff ground with permanent deformation (max λ 3, Fig. 12): three
    stances, each with recompressions that deepen its crater."""
    robot = TABLE4_ROBOT
    return simulate(robot, CLAY, XMP2Controller(robot), flight_state(robot, 0.33, 0.8), 0.7,
                    Targets(0.33, 0.8))


def rgb_at(scene, ax, x, y) -> np.ndarray:
    """RGB (0-255) of the rendered canvas at data point (x, y) of ax."""
    px, py = ax.transData.transform((x, y))
    w, h = scene.canvas.get_width_height()
    buf = np.asarray(scene.canvas.buffer_rgba()).reshape(h, w, 4)
    return buf[round(h - py), round(px), :3].astype(float)


def colour(name) -> np.ndarray:
    return 255.0 * np.array(mcolors.to_rgb(name))


def test_frame_times_count_and_spacing():
    # 5 s at 0.1x and 30 fps is a 50 s video: 1500 frames, 1/300 s of simulated time apart
    times = animate.frame_times(0.0, 5.0, speed=0.1, fps=30)
    assert len(times) == 1500
    assert np.allclose(np.diff(times), 0.1 / 30)
    # 0.125 s at 0.1x, 30 fps: 37.5 frames of video time -> the 37 that start inside it
    assert len(animate.frame_times(1.0, 1.125, speed=0.1, fps=30)) == 37
    assert len(animate.frame_times(2.0, 2.0001, speed=0.1, fps=30)) == 1
    for bad in ({"speed": 0.0}, {"fps": -1.0}, {"speed": math.nan}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            animate.frame_times(0.0, 1.0, **{"speed": 0.1, "fps": 30, **bad})
    with pytest.raises(ValueError, match="t_to > t_from"):
        animate.frame_times(1.0, 1.0)


def test_scene_has_the_frames_of_its_window(run):
    scene = animate.run_scene(run, t_from=0.2, t_to=0.5, speed=0.1, fps=10)
    assert scene.n_frames == 30
    with pytest.raises(ValueError, match="window"):
        animate.run_scene(run, t_from=0.5, t_to=0.2)
    with pytest.raises(ValueError, match="window"):
        animate.run_scene(run, t_from=0.0, t_to=run.t[-1] + 1.0)


def test_replayed_craters_match_the_simulators_memory(run):
    """The crater history rebuilt from the events ends where the simulator's terrain memory
    ended (stats["terrain_points"]: x, y_e, i of every point)."""
    history = animate.crater_history(run)
    held = [c for c in history if math.isinf(c.t_end)]
    memory = run.stats["terrain_points"]
    assert len(memory) == len(held) >= 2
    for crater, point in zip(held, memory, strict=True):
        assert crater.x == pytest.approx(point["x"], abs=1e-12)
        assert crater.depths[-1] == pytest.approx(point["y_e"], abs=1e-15)
        assert crater.impacts[-1] == point["i"]
    # a crater deepens as the foot lands in it again (recompressions, Eqs. (19), (22))
    first = held[0]
    assert first.impacts[-1] >= 3
    assert first.depth_at(first.t_start) == 0.0
    assert np.all(np.diff(first.depths) >= 0.0)
    deepening = sorted(set(first.depths) - {0.0})
    assert len(deepening) >= 3 and deepening[-1] > 1.2 * deepening[0]


def test_a_terrain_change_replaces_the_craters_as_the_simulator_does():
    """Stiff then moderate deforming ground from 0.45 s: the craters made on the stiff part
    end at the change; the replay ends with the moderate ground's memory."""
    robot = TABLE4_ROBOT
    schedule = TerrainSchedule(((0.0, CLAY), (0.45, permanent_deformation(MODERATE, 3.0))))
    result = simulate(robot, schedule, XMP2Controller(robot), flight_state(robot, 0.33, 0.8),
                      0.9, Targets(0.33, 0.8))
    change = result.event_times("terrain_change")[0]
    history = animate.crater_history(result)
    before = [c for c in history if c.t_start < change]
    after = [c for c in history if c.t_start > change]
    assert before and after
    assert all(c.t_end == pytest.approx(change) for c in before)   # the change was in flight
    memory = result.stats["terrain_points"]
    assert [(c.x, c.depths[-1], c.impacts[-1]) for c in after] == [
        (p["x"], p["y_e"], p["i"]) for p in memory]


def test_the_foot_is_drawn_where_the_state_puts_it(run):
    for follow in (False, True):
        scene = animate.run_scene(run, t_from=0.0, t_to=0.6, speed=0.1, fps=5, follow=follow)
        robot_view = scene.parts[0]
        assert [robot_view.track.friction[k] != "flight" for k in (3, 5, 10)] == [0, 1, 0]
        for k in (3, 5, 10):   # flight, stance, flight
            t = robot_view.track.t[k]
            x_ft, y_ft = (np.interp(t, run.t, run.q[:, j]) for j in (2, 3))
            x_body = np.interp(t, run.t, run.body_pos[:, 0])
            scene.update(k)
            scene.canvas.draw()
            x_drawn = x_ft - x_body if follow else x_ft
            assert np.allclose(rgb_at(scene, robot_view.ax, x_drawn, y_ft),
                               colour(animate.FOOT_COLOUR), atol=40), (follow, k)
            # and not 4 cm to the side at its height
            assert not np.allclose(rgb_at(scene, robot_view.ax, x_drawn + 0.04, y_ft + 0.01),
                                   colour(animate.FOOT_COLOUR), atol=40)


def test_a_crater_is_drawn_where_the_terrain_memory_has_one(run):
    """Just after the first liftoff the close-up shows the crater the stance left: air
    between the surface and its floor at depth y_e (from the foot-off event), ground below
    its floor and beside it."""
    touchdown = run.events_of("touchdown")[0]
    foot_off = next(e for e in run.events_of("foot_off") if e.info["liftoff"])
    x_crater, y_e = touchdown.info["x"], foot_off.info["y_e"]
    assert y_e > 5e-4
    t = foot_off.t + 0.004
    scene = animate.run_scene(run, t_from=t, t_to=t + 0.001, speed=0.1, fps=30)
    scene.update(0)
    scene.canvas.draw()
    zoom = scene.parts[1].ax
    x_ft = np.interp(t, run.t, run.q[:, 2])
    centre = 1e3 * (x_crater - x_ft)
    radius = 1e3 * SimOptions().contact_radius
    assert abs(centre) < 1e3 * animate.ZOOM_HALF_WIDTH - radius
    sky, ground = colour(animate.SKY_COLOUR), colour(animate.GROUND_COLOUR)
    depth = 1e3 * y_e
    assert np.allclose(rgb_at(scene, zoom, centre, -0.5 * depth), sky, atol=12)
    assert np.allclose(rgb_at(scene, zoom, centre, -1.5 * depth), ground, atol=12)
    beside = centre + (radius + 2.0) * (1 if centre < 0 else -1)
    assert np.allclose(rgb_at(scene, zoom, beside, -0.5 * depth), ground, atol=12)


@pytest.fixture(scope="module")
def window():
    """A window of 6 frames: 0.06 s at 0.1x and 10 fps."""
    return {"t_from": 0.25, "t_to": 0.31, "speed": 0.1, "fps": 10}


def test_gif_is_written_with_its_frames(run, window, tmp_path):
    info = run.animate(tmp_path / "run.gif", **window)
    assert info.frames == 6
    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames == 6
        assert gif.size == (640, 640)


def test_mp4_is_written_with_its_frames(run, window, tmp_path):
    info = run.animate(tmp_path / "run.mp4", **window)
    with imageio.get_reader(tmp_path / "run.mp4", format="FFMPEG") as reader:
        assert reader.count_frames() == info.frames == 6
        assert reader.get_data(0).shape == (640, 640, 3)


def test_html_holds_every_frame(run, tmp_path):
    info = run.animate(tmp_path / "run.html", t_from=0.25, t_to=0.28, speed=0.1, fps=10)
    text = (tmp_path / "run.html").read_text()
    assert info.frames == 3
    assert text.count("data:image/png;base64,") == 3
    assert "<script" in text and 'src="http' not in text   # plays offline


def test_another_extension_is_refused(run, tmp_path):
    with pytest.raises(ValueError, match="extension"):
        run.animate(tmp_path / "run.avi")
    assert not (tmp_path / "run.avi").exists()


def test_stride_animation_side_by_side(tmp_path):
    """animate_stride on x-MP-II's stride against itself dressed as a StrideSolution (the
    OCP is tested in test_ocp.py): one frame per speed/fps up to the longer period."""
    ref = xmp2_stride(TABLE4_ROBOT, SOFT, 0.33, 0.8, duration_s=2.0)
    t = ref.t
    solution = StrideSolution(
        objective="effort", h_des=0.33, xdot_des=0.8, terrain="soft",
        durations=ref.guess.durations, t=t, phase=np.zeros(len(t), int), q=ref.q,
        qdot=ref.qdot, tau=ref.tau, F_t=np.zeros(len(t)), F_g=np.zeros(len(t)),
        torque_t=t[:-1], torque=ref.tau[:-1], y_e=ref.guess.y_e, cost=ref.effort,
        effort=ref.effort, positive_work=ref.positive_work, status="Solve_Succeeded",
        iterations=0, solve_time_s=0.0, build_time_s=0.0, guess_source="xmp2")
    info = animate.animate_stride(solution, ref, tmp_path / "stride.gif", speed=0.5, fps=10)
    expected = math.floor(float(np.sum(ref.guess.durations)) / 0.5 * 10 + 1e-9)
    assert info.frames == expected
    with Image.open(tmp_path / "stride.gif") as gif:
        assert gif.n_frames == expected


def test_cli_animate_exit_codes(run, tmp_path, capsys):
    saved = tmp_path / "run.npz"
    run.save(saved)
    out = tmp_path / "run.gif"
    assert main(["animate", str(saved), "--out", str(out), "--from", "0.3", "--to", "0.33",
                 "--fps", "10"]) == 0
    with Image.open(out) as gif:
        assert gif.n_frames == 3
    assert main(["animate", str(tmp_path / "missing.npz"), "--out", str(out)]) == 2
    (tmp_path / "junk.npz").write_text("not a run")
    assert main(["animate", str(tmp_path / "junk.npz"), "--out", str(out)]) == 2
    assert main(["animate", str(saved), "--out", str(tmp_path / "run.avi")]) == 2
    assert not (tmp_path / "run.avi").exists()
    assert main(["animate", str(saved), "--out", str(out), "--from", "0.5", "--to", "0.2"]) == 2
    (tmp_path / "taken.gif").mkdir()
    assert main(["animate", str(saved), "--out", str(tmp_path / "taken.gif"), "--from", "0.3",
                 "--to", "0.31", "--fps", "10"]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["animate", str(saved), "--out", str(out), "--speed", "-1"])
    assert exc.value.code == 2
    assert "must end in" in capsys.readouterr().err


def test_result_plot_returns_the_run_figure(run):
    run.stats["study"] = {"title": "xmp2 on clay", "controller": "xmp2",
                          "segments": [{"key": "clay", "t_start_s": 0.0, "duration_s": 0.7,
                                        "h_des_m": 0.33, "xdot_des_mps": 0.8,
                                        "terrain": CLAY.name}]}
    try:
        fig = run.plot()
    finally:
        del run.stats["study"]
    assert fig._suptitle.get_text() == "xmp2 on clay"
    apex_axes = fig.axes[0]
    heights = [g.apex_height for g in run.gaits if math.isfinite(g.apex_height)]
    assert np.allclose(apex_axes.lines[0].get_ydata(), heights)
    assert [c.get_segments()[0][0][1] for c in apex_axes.collections] == [0.33]
