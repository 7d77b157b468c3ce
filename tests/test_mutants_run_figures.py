"""Tests written against mutants of the run figures (wmr_cosim/figures/run.py) that the suite let
live (docs/mutation.md): the Intelligent Space's figures and the animation, drawn from a run
made up here, so that every expected value is known in closed form and no FMU is needed.

The made-up run: 401 samples, t = 0 ... 400 s; the robot at rest at (10, 1) (so the time marks
are at t = 0, 100, ..., 400 s); eight people, person i walking from (i, 3) at 0.01 m/s in y,
at distance sqrt((10 - i)^2 + (2 + 0.01 t)^2) from the robot; the paper's three obstacles.
Where a test pins a style (a marker, its size, a colour), that style is what tells the artists
apart in the figure: the robot blue, each person in a colour of their own, marks and labels in
the colour of what they mark.
"""

import math

import matplotlib.animation
import numpy as np
import pytest
from matplotlib.colors import to_rgba

from figure_artists import labelled, the_axes
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.figures import run as figures
from wmr_cosim.orchestrator.master import RunResult

TIMES = np.arange(401.0)
N_PEOPLE = 8
ROBOT = (10.0, 1.0)
OBSTACLES = [(7.0, 2.0), (5.0, 7.0), (1.0, 2.0)]  # the paper's (SPEC section 6)
PERSON_COLOURS = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#2ca02c")


def person(i, speed=0.01):
    return np.full_like(TIMES, float(i)), 3.0 + speed * TIMES


def made_up_run(speed=0.01, x_r_end=1.0, robot=ROBOT, start=0.0):
    """The run of the module docstring; or with the people walking at ``speed``, the reference ending at
    x = ``x_r_end``, the robot at ``robot``, the times starting at ``start``."""
    planner = {v.name: v.start for v in COMPONENTS["planner"].variables if v.causality == "parameter"}
    columns = {"planner.x_r": np.linspace(10.0, x_r_end, TIMES.size), "planner.y_r": np.linspace(1.0, 11.0, TIMES.size),
               "plant.x": np.full_like(TIMES, robot[0]), "plant.y": np.full_like(TIMES, robot[1]),
               "pifc_v.u": np.sin(TIMES), "pifc_theta.u": np.cos(TIMES)}
    for i in range(1, N_PEOPLE + 1):
        columns[f"people.p{i}_x"], columns[f"people.p{i}_y"] = person(i, speed)
    return RunResult.from_columns(times=TIMES + start, columns=list(columns), data=np.column_stack(list(columns.values())),
                     parameters={"planner": planner, "people": {"n_people": N_PEOPLE}},
                     models={"planner": "wmr_planner", "plant": "wmr_plant", "people": "wmr_pedestrians",
                             "pifc_v": "wmr_pifc", "pifc_theta": "wmr_pifc"},
                     links=[("pifc_v.u", "plant.u1"), ("pifc_theta.u", "plant.u2")], algorithm="gauss-seidel",
                     order=[], step_size=1.0, wall_time_s=0.0, unconnected=[], warnings=[])


@pytest.fixture(scope="module")
def result():
    return made_up_run()


@pytest.fixture(scope="module")
def drawn(result):
    return figures.draw_figures(result)


def nearest_distance():
    """The robot's distance to the nearest obstacle or person at every sample, in closed form."""
    fixed = min(math.hypot(ROBOT[0] - x, ROBOT[1] - y) for x, y in OBSTACLES)
    people = np.min([np.hypot(ROBOT[0] - i, 2.0 + 0.01 * TIMES) for i in range(1, N_PEOPLE + 1)], axis=0)
    return np.minimum(fixed, people)


def test_every_figure_of_the_made_up_run_is_drawn(drawn):
    assert list(drawn) == ["fig7", "fig8", "fig9", "fig10", "space", "clearance"]


@pytest.mark.parametrize("key, size", [("fig7", (6.4, 6.4)), ("fig8", (6.4, 6.4)), ("space", (6.4, 6.4)),
                                       ("fig9", (7.2, 3.6)), ("fig10", (7.2, 3.6)), ("clearance", (7.2, 3.6))])
def test_the_planes_are_square_and_the_time_plots_wide(drawn, key, size):
    assert tuple(drawn[key].get_size_inches()) == size


def test_each_person_has_a_colour_of_their_own_and_their_marks_share_it(drawn):
    ax = the_axes(drawn["space"])
    marks = [ln for ln in ax.get_lines() if ln.get_label().startswith("_") and ln.get_marker() == "."]
    robot_marks, people_marks = marks[0], marks[1:]
    assert robot_marks.get_color() == "b" and robot_marks.get_markersize() == 5
    assert len(people_marks) == N_PEOPLE
    for i, (colour, mark) in enumerate(zip(PERSON_COLOURS, people_marks), start=1):
        path = labelled(ax, f"person {i}")
        assert to_rgba(path.get_color()) == to_rgba(colour) == to_rgba(mark.get_color())
        assert mark.get_markersize() == 5
        np.testing.assert_array_equal(mark.get_xdata(), [float(i)] * 5)
        np.testing.assert_array_equal(mark.get_ydata(), 3.0 + np.arange(0.0, 401.0, 100.0) * 0.01)
    assert len({to_rgba(c) for c in PERSON_COLOURS} | {to_rgba("b")}) == N_PEOPLE + 1


def test_the_time_labels_sit_beside_the_robots_marks_in_its_colour(drawn):
    ax = the_axes(drawn["space"])
    labels = ax.texts
    assert [t.get_text() for t in labels] == ["0 s", "100 s", "200 s", "300 s", "400 s"]
    for t in labels:
        assert t.xy == ROBOT and t.xyann == (3, 3) and t.anncoords == "offset points"
        assert t.get_color() == "b" and t.get_fontsize() == 6


def test_the_closest_approach_is_marked_with_a_red_cross(drawn):
    ax = the_axes(drawn["space"])
    d = nearest_distance()
    k = int(np.argmin(d))  # t = 0: person 8 at (8, 3), 2.83 m away
    (cross,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("closest: ")]
    assert cross.get_label() == f"closest: {d[k]:.2f} m at {TIMES[k]:.0f} s" == "closest: 2.83 m at 0 s"
    assert (cross.get_marker(), cross.get_color(), cross.get_markersize(), cross.get_markeredgewidth()) == (
        "x", "r", 9, 2)
    assert list(cross.get_xdata()) == [ROBOT[0]] and list(cross.get_ydata()) == [ROBOT[1]]


def test_the_clearance_axes_leave_a_fifth_and_half_a_metre_above_the_largest_nearest(drawn):
    ax = the_axes(drawn["clearance"])
    d = nearest_distance()
    np.testing.assert_allclose(labelled(ax, "nearest").get_ydata(), d, rtol=1e-12)
    assert ax.get_ylim() == pytest.approx((0.0, min(10.0, 1.2 * d.max() + 0.5)), rel=1e-12)
    legend = ax.get_legend()
    assert legend._loc == 1 and legend._ncols == 2  # "upper right", two columns


def test_the_clearance_axes_stop_at_ten_metres():
    far = made_up_run()
    far.data[:, far.columns.index("plant.x")] = 100.0  # 90 m and more from everything
    ax = the_axes(figures.figure_clearance(far, "plant"))
    assert ax.get_ylim() == (0.0, 10.0)


class RecordedAnimation:
    """matplotlib's FuncAnimation as write_animation uses it, recording each frame instead of encoding it."""

    made = []

    def __init__(self, fig, func, frames, blit):
        self.fig, self.func, self.frames = fig, func, [int(k) for k in frames]
        RecordedAnimation.made.append(self)

    def save(self, filename, writer):
        self.states = []
        for k in self.frames:
            trail, robot, clock, *walkers = self.func(k)
            self.states.append({"trail": [list(v) for v in trail.get_data()],
                                "robot": [list(v) for v in robot.get_data()],
                                "walkers": [[list(v) for v in w.get_data()] for w in walkers],
                                "clock": clock.get_text()})
        with open(filename, "wb") as f:
            f.write(b"GIF89a")


@pytest.fixture(scope="module")
def animation(result, tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(matplotlib.animation, "FuncAnimation", RecordedAnimation)
        path = tmp_path_factory.mktemp("animation") / "animation.gif"
        assert figures.write_animation(result, path, frames=5) == path
    assert path.read_bytes() == b"GIF89a"
    return RecordedAnimation.made[-1]


def test_the_animation_runs_from_the_first_sample_to_the_last(animation):
    assert animation.frames == [0, 100, 200, 300, 400]
    assert [s["clock"] for s in animation.states] == ["t = 0 s", "t = 100 s", "t = 200 s", "t = 300 s", "t = 400 s"]


def test_each_frame_draws_the_trail_so_far_the_robot_and_each_person_where_they_are(animation):
    for k, state in zip(animation.frames, animation.states):
        assert state["trail"] == [[ROBOT[0]] * (k + 1), [ROBOT[1]] * (k + 1)]
        assert state["robot"] == [[ROBOT[0]], [ROBOT[1]]]
        assert state["walkers"] == [[[float(i)], [3.0 + 0.01 * k]] for i in range(1, N_PEOPLE + 1)]


def test_the_robot_and_the_people_are_dots_the_trail_a_line(animation):
    ax = the_axes(animation.fig)
    trail, robot, *walkers = ax.get_lines()[-2 - N_PEOPLE:]  # drawn last, after the scene
    assert (trail.get_color(), trail.get_linestyle(), trail.get_linewidth(), trail.get_marker()) == (
        "b", "-", 1.0, "None")
    assert (robot.get_color(), robot.get_marker(), robot.get_markersize(), robot.get_linestyle()) == (
        "b", "o", 7, "None")
    assert len(walkers) == N_PEOPLE
    for w in walkers:
        assert (w.get_color(), w.get_marker(), w.get_markersize(), w.get_linestyle()) == ("#ff7f0e", "o", 7, "None")


def test_the_planes_leave_a_margin_of_8_percent_of_the_larger_extent(drawn):
    # x: 1 ... 10 (goal, start, obstacles, reference); y: 1 ... 11, the larger: a margin of 0.8 m
    for key in ("fig7", "fig8", "space"):
        ax = the_axes(drawn[key])
        assert ax.get_xlim() == pytest.approx((0.2, 10.8), abs=1e-12)
        assert ax.get_ylim() == pytest.approx((0.2, 11.8), abs=1e-12)
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")


def test_the_scene_sizes_each_obstacle_by_its_strength_and_labels_it_once(drawn):
    ax = the_axes(drawn["fig7"])
    lines = ax.get_lines()
    obstacles = [ln for ln in lines if ln.get_marker() == "o"]
    assert [(ln.get_xdata()[0], ln.get_ydata()[0], ln.get_markersize()) for ln in obstacles] == [
        (7.0, 2.0, 6 + 40 * 0.2), (5.0, 7.0, 6 + 40 * 0.2), (1.0, 2.0, 6 + 40 * 0.1)]  # q of SPEC section 6
    assert [ln.get_label()[:6] for ln in obstacles] == ["obstac", "_child", "_child"]  # unlabelled: matplotlib's
    assert all(to_rgba(ln.get_markerfacecolor()) == to_rgba("#d62728") and ln.get_markeredgecolor() == "k"
               for ln in obstacles)
    goal, start = labelled(ax, "goal"), labelled(ax, "start")
    assert (goal.get_marker(), goal.get_markersize(), to_rgba(goal.get_markerfacecolor())) == (
        "*", 16, to_rgba("#2ca02c"))
    assert (start.get_marker(), start.get_markersize(), to_rgba(start.get_markerfacecolor())) == (
        "s", 8, to_rgba("#1f77b4"))
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "reference trajectory $(x_r, y_r)$", "obstacles", "goal", "start"]


def test_the_field_arrows_are_a_fraction_of_the_grid_spacing(drawn):
    (arrows,) = the_axes(drawn["fig7"]).collections
    spacing = (10.8 - 0.2) / 25  # 25 arrows across the x range
    assert arrows.scale == pytest.approx(1.8 / spacing) and arrows.width == 0.003  # unit arrows 1/1.8 spacing long


def test_fig8_tells_the_reference_from_the_actual_path_by_its_line(drawn):
    ax = the_axes(drawn["fig8"])
    reference, actual = labelled(ax, "reference trajectory"), labelled(ax, "actual trajectory")
    assert (reference.get_color(), reference.get_linestyle(), reference.get_linewidth()) == ("k", ":", 2.0)
    assert (actual.get_color(), actual.get_linestyle(), actual.get_linewidth()) == ("b", "-", 1.2)


def test_each_figure_is_written_where_asked(result, tmp_path):
    planner = COMPONENTS["planner"].block.core(result.parameters["planner"])
    made = {"fig7": lambda p: figures.figure7(result, "planner", planner, path=p),
            "fig8": lambda p: figures.figure8(result, "planner", "plant", planner, path=p),
            "fig9": lambda p: figures.figure_control(result, "pifc_v.u", 9, "u1", path=p),
            "space": lambda p: figures.figure_space(result, "planner", "plant", planner, path=p),
            "clearance": lambda p: figures.figure_clearance(result, "plant", path=p)}
    for key, make in made.items():
        make(tmp_path / f"{key}.png")
        assert (tmp_path / f"{key}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", key


def test_the_space_draws_the_reference_dotted_the_robot_and_the_people_solid(drawn):
    ax = the_axes(drawn["space"])
    reference, robot = labelled(ax, "reference trajectory"), labelled(ax, "robot")
    assert (reference.get_color(), reference.get_linestyle(), reference.get_linewidth()) == ("k", ":", 1.5)
    assert (robot.get_color(), robot.get_linestyle(), robot.get_linewidth()) == ("b", "-", 1.2)
    np.testing.assert_array_equal(reference.get_xdata(), np.linspace(10.0, 1.0, TIMES.size))
    np.testing.assert_array_equal(robot.get_ydata(), np.full_like(TIMES, ROBOT[1]))
    for i in range(1, N_PEOPLE + 1):
        path = labelled(ax, f"person {i}")
        assert (path.get_linestyle(), path.get_linewidth(), path.get_marker()) == ("-", 1.0, "None")
    assert ax.get_title() == "Trajectory among the people (marks every 100 s)"


def test_the_planes_hold_the_reference_the_robot_and_the_people():
    # the reference out to x = 14, the robot at y = -2: x 1 ... 14, y -2 ... 11, a margin of 0.08 * 13 m
    drawn = figures.draw_figures(made_up_run(x_r_end=14.0, robot=(10.0, -2.0)))
    for key, ylim in (("fig7", (1.0 - 1.04, 11.0 + 1.04)), ("fig8", (-2.0 - 1.04, 11.0 + 1.04)),
                      ("space", (-2.0 - 1.04, 11.0 + 1.04))):
        ax = the_axes(drawn[key])
        assert ax.get_xlim() == pytest.approx((1.0 - 1.04, 14.0 + 1.04), abs=1e-12), key
        assert ax.get_ylim() == pytest.approx(ylim, abs=1e-12), key
    people_only = made_up_run(speed=0.05)  # person 1 to y = 23 at 400 s: above everything else
    ax = the_axes(figures.draw_figures(people_only)["space"])
    assert ax.get_ylim() == pytest.approx((1.0 - 0.08 * 22.0, 23.0 + 0.08 * 22.0), abs=1e-12)


def test_the_closest_approach_is_found_over_the_whole_run():
    # the people walk towards the robot's y: person 8, (8, 3 - 0.01 t), is 2 m away at t = 200 s
    ax = the_axes(figures.draw_figures(made_up_run(speed=-0.01))["space"])
    (cross,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("closest: ")]
    assert cross.get_label() == "closest: 2.00 m at 200 s"


def test_the_time_marks_count_from_the_start_of_the_run():
    ax = the_axes(figures.draw_figures(made_up_run(start=30.0))["space"])
    assert [t.get_text() for t in ax.texts] == ["30 s", "130 s", "230 s", "330 s", "430 s"]


def test_the_clearance_draws_each_target_thin_the_nearest_bold_and_the_bound_dashed_against_time():
    result = made_up_run(start=30.0)
    ax = the_axes(figures.figure_clearance(result, "plant"))
    names = ["obstacle 1", "obstacle 2", "obstacle 3"] + [f"person {i}" for i in range(1, N_PEOPLE + 1)]
    for name in names:
        line = labelled(ax, name)
        assert line.get_linewidth() == 0.8
        np.testing.assert_array_equal(line.get_xdata(), TIMES + 30.0)
    nearest = labelled(ax, "nearest")
    assert (nearest.get_color(), nearest.get_linestyle(), nearest.get_linewidth()) == ("k", "-", 1.6)
    np.testing.assert_array_equal(nearest.get_xdata(), TIMES + 30.0)
    bound = labelled(ax, "0.5 m")  # the clearance the robot must keep (SPEC section 8)
    assert (bound.get_color(), bound.get_linestyle(), bound.get_linewidth()) == ("r", "--", 1.0)
    assert list(bound.get_ydata()) == [0.5, 0.5]


def recorded_animation(result, tmp_path, frames):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(matplotlib.animation, "FuncAnimation", RecordedAnimation)
        figures.write_animation(result, tmp_path / "animation.gif", frames=frames)
    return RecordedAnimation.made[-1]


def test_the_animation_shows_the_scene_in_metres_with_its_clock_in_a_corner(tmp_path):
    # the robot at y = -2, the reference out to x = 14: x 1 ... 14, y -2 ... 11, 8 % of 13 m around (the limits
    # hold the reference, the robot, the people and the scene, as in Figs. 7 and 8: the reference is not cut off)
    shown = recorded_animation(made_up_run(x_r_end=14.0, robot=(10.0, -2.0)), tmp_path, frames=5)
    assert tuple(shown.fig.get_size_inches()) == (5.6, 5.6)
    ax = the_axes(shown.fig)
    assert ax.get_xlim() == pytest.approx((1.0 - 1.04, 14.0 + 1.04), abs=1e-12)
    assert ax.get_ylim() == pytest.approx((-2.0 - 1.04, 11.0 + 1.04), abs=1e-12)
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_aspect()) == ("x [m]", "y [m]", 1.0)
    reference = ax.get_lines()[0]
    assert (reference.get_color(), reference.get_linestyle(), reference.get_linewidth()) == ("k", ":", 1.0)
    np.testing.assert_array_equal(reference.get_xdata(), np.linspace(10.0, 14.0, TIMES.size))
    np.testing.assert_array_equal(reference.get_ydata(), np.linspace(1.0, 11.0, TIMES.size))
    assert sum(ln.get_marker() == "o" and ln.get_markersize() > 7 for ln in ax.get_lines()) == 3  # the obstacles
    (clock,) = ax.texts
    assert clock.get_position() == (0.02, 0.97) and clock.get_transform() is ax.transAxes
    assert (clock.get_va(), clock.get_fontsize()) == ("top", 9)


def test_the_animation_has_two_frames_at_least_and_needs_a_plant(tmp_path):
    assert recorded_animation(made_up_run(), tmp_path, frames=1).frames == [0, 400]
    result = made_up_run()
    result.models = {"planner": "wmr_planner"}
    with pytest.raises(ValueError, match="^an animation needs a wmr_plant element$"):
        figures.write_animation(result, tmp_path / "none.gif")


def test_the_clearance_axes_are_named_and_span_the_run():
    ax = the_axes(figures.figure_clearance(made_up_run(start=30.0), "plant"))
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == ("t [s]", "clearance [m]", "Clearance versus time")
    assert ax.get_xlim() == (30.0, 430.0)
    assert [t.get_fontsize() for t in ax.get_legend().get_texts()] == [7] * (3 + N_PEOPLE + 2)


def test_a_plant_input_fed_by_nothing_has_no_control_figure(tmp_path):
    result = made_up_run()
    result.links = [("pifc_v.u", "plant.u1")]
    assert "fig10" not in figures.draw_figures(result)
    written = figures.write_figures(result, tmp_path)
    assert written == [tmp_path / figures.FIGURES[k] for k in ("fig7", "fig8", "fig9", "space", "clearance")]
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in written)
