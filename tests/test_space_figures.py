"""The Intelligent Space's figures read back from their artists, and the animation's frames."""

import numpy as np
import pytest
from PIL import Image

from wmr_cosim.cli import main
from wmr_cosim.core.clearance import clearance_series
from wmr_cosim.figures.run import FIGURES, draw_figures, write_animation
from wmr_cosim.orchestrator.results import clearance_targets
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.intelligent_space import SSP_NAME


@pytest.fixture(scope="module")
def result(fmu_dir):
    return simulate_ssp(fmu_dir / SSP_NAME, stop_time=400.0)  # person 1 comes and goes


@pytest.fixture(scope="module")
def drawn(result):
    return draw_figures(result)


def _line(ax, label):
    found = [line for line in ax.get_lines() if line.get_label() == label]
    assert len(found) == 1, [line.get_label() for line in ax.get_lines()]
    return found[0]


def test_a_system_with_people_gets_the_two_figures_of_the_space(drawn):
    assert list(drawn) == list(FIGURES)


def test_the_trajectory_shows_the_robot_and_each_persons_path(result, drawn):
    ax = drawn["space"].axes[0]
    np.testing.assert_array_equal(_line(ax, "robot").get_xdata(), result.signal("plant.x"))
    np.testing.assert_array_equal(_line(ax, "reference trajectory").get_ydata(), result.signal("planner.y_r"))
    for i in (1, 2):
        person = _line(ax, f"person {i}")
        np.testing.assert_array_equal(person.get_xdata(), result.signal(f"pedestrians.p{i}_x"))
        np.testing.assert_array_equal(person.get_ydata(), result.signal(f"pedestrians.p{i}_y"))
    # time marks at 0, 100, ..., 400 s on the robot
    marks = [line for line in ax.get_lines() if line.get_marker() == "." and line.get_color() == "b"][0]
    np.testing.assert_array_equal(marks.get_xdata(), result.signal("plant.x")[::1000])
    assert [t.get_text() for t in ax.texts] == [f"{t} s" for t in (0, 100, 200, 300, 400)]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"


def test_the_clearance_figure_is_the_distance_to_the_nearest(result, drawn):
    ax = drawn["clearance"].axes[0]
    x, y = result.signal("plant.x"), result.signal("plant.y")
    nearest = _line(ax, "nearest").get_ydata()
    # independently: distance to person 1 straight from the results
    to_person = np.hypot(x - result.signal("pedestrians.p1_x"), y - result.signal("pedestrians.p1_y"))
    np.testing.assert_allclose(_line(ax, "person 1").get_ydata(), to_person, rtol=0, atol=1e-12)
    assert np.all(nearest <= to_person + 1e-12)
    expected, _ = clearance_series(list(result.times), list(x), list(y), clearance_targets(result))
    np.testing.assert_array_equal(nearest, expected)
    assert _line(ax, "0.5 m").get_ydata()[0] == 0.5
    assert ax.get_xlabel() == "t [s]" and ax.get_ylabel() == "clearance [m]"


def test_the_animation_is_a_gif_of_the_frames_asked(result, tmp_path):
    path = write_animation(result, tmp_path / "a.gif", frames=12, fps=6)
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 12
        assert gif.info["duration"] == pytest.approx(1000 / 6, abs=10)  # GIF keeps hundredths of a second
        first = np.asarray(gif.convert("RGB"))
        gif.seek(11)
        assert np.abs(np.asarray(gif.convert("RGB")).astype(int) - first).sum() > 0  # the robot moved


def test_run_animate_writes_the_animation_with_the_results(fmu_dir, tmp_path, capsys):
    status = main(["run", str(fmu_dir / SSP_NAME), "--out", str(tmp_path), "--stop-time", "50", "--no-plots",
                   "--animate", "5", "--quiet"])
    assert status == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["animation.gif", "results.csv", "summary.json"]
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == 5


@pytest.mark.parametrize("frames, message", [("1", "1 frames is not allowed: from 2 to 5000"),
                                             ("many", "'many' is not a whole number of frames")])
def test_a_bad_number_of_frames_is_refused_by_name(tmp_path, capsys, frames, message):
    with pytest.raises(SystemExit) as e:
        main(["run", "--out", str(tmp_path), "--animate", frames])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
