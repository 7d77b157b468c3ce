"""Figs. 7-10 of a run, read back from what is drawn: each line's data, labels, axes and units.

The figures are inspected as matplotlib keeps them (lines, the quiver, texts), not as pixels.
Every drawn signal is checked twice: against the result column it must come from, and against
something the figure code does not compute, the frozen reference result
tests/data/paper_case_ref.csv (every 10 s) or the field (9) written out here.
"""

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from matplotlib.quiver import Quiver

from figure_artists import labelled, the_axes
from wmr_cosim.figures.run import draw_figures

REFERENCE = Path(__file__).parent / "data" / "paper_case_ref.csv"

# The paper case, section IV of the paper (SPEC section 6), written out here rather than
# taken from the code: obstacles (x, y, q), goal (x, y, q), start.
OBSTACLES = [(7.0, 2.0, 0.2), (5.0, 7.0, 0.2), (1.0, 2.0, 0.1)]
GOAL = (1.0, 11.0, -1.0)
START = (10.0, 1.0)

# The frozen reference and a run agree to 1e-7 (tests/test_paper_case_reference.py says why);
# the smallest change of the math it records moves the path by 2.6e-4.
PATH_TOLERANCE = 1e-7


@pytest.fixture(scope="module")
def result(runs):
    return runs["gauss-seidel", False]


@pytest.fixture(scope="module")
def figures(result):
    return draw_figures(result)


@pytest.fixture(scope="module")
def reference():
    with open(REFERENCE, newline="") as f:
        rows = list(csv.reader(f))
    table = np.array(rows[1:], dtype=float)
    return {name: table[:, i] for i, name in enumerate(rows[0])}


def every_10_s(result, values):
    rows = np.searchsorted(result.times, np.arange(0.0, 1200.0 + 1, 10.0) - 1e-9)
    return np.asarray(values)[rows]


def bracketed(unit):
    """How an axis label writes the unit of a modelDescription: [m], [s], [-] for "1"."""
    return "[-]" if unit == "1" else f"[{unit}]"


def units_of(fmu):
    return {v.name: v.declaredType.unit if v.declaredType else v.unit
            for v in read_model_description(str(fmu)).modelVariables}


def field_9_direction(x, y):
    """Unit vector of rho = sum q_j (p - c_j) / |p - c_j|^2 (9) over the paper's sources; NaN where rho = 0."""
    rx = np.zeros_like(x)
    ry = np.zeros_like(y)
    with np.errstate(invalid="ignore", divide="ignore"):
        for cx, cy, q in OBSTACLES + [GOAL]:
            d2 = (x - cx) ** 2 + (y - cy) ** 2
            rx += q * (x - cx) / d2
            ry += q * (y - cy) / d2
        norm = np.hypot(rx, ry)
        return rx / norm, ry / norm


def test_the_four_figures_and_their_titles(figures):
    assert list(figures) == ["fig7", "fig8", "fig9", "fig10"]
    titles = {key: the_axes(fig).get_title() for key, fig in figures.items()}
    assert titles == {"fig7": "Fig. 7: vector field and reference trajectory",
                      "fig8": "Fig. 8: reference and actual trajectory",
                      "fig9": "Fig. 9: control signal u1 versus time",
                      "fig10": "Fig. 10: control signal u2 versus time"}


@pytest.mark.parametrize("key", ["fig7", "fig8"])
def test_planes_have_metre_axes_at_equal_scale_and_the_scene(figures, fmu_dir, key):
    ax = the_axes(figures[key])
    plant, planner = units_of(fmu_dir / "wmr_plant.fmu"), units_of(fmu_dir / "wmr_planner.fmu")
    assert plant["x"] == plant["y"] == planner["x_r"] == planner["y_r"] == "m"
    assert ax.get_xlabel() == f"x {bracketed(plant['x'])}" and ax.get_ylabel() == f"y {bracketed(plant['y'])}"
    assert ax.get_aspect() == 1.0
    markers = [ln for ln in ax.get_lines() if ln.get_linestyle() == "None"]
    drawn = sorted((float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in markers)
    assert drawn == sorted([(x, y) for x, y, _ in OBSTACLES] + [GOAL[:2], START])
    assert (labelled(ax, "goal").get_xdata()[0], labelled(ax, "goal").get_ydata()[0]) == GOAL[:2]
    assert (labelled(ax, "start").get_xdata()[0], labelled(ax, "start").get_ydata()[0]) == START
    # the scene and every path lie inside the axes
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for ln in ax.get_lines():
        assert x0 < np.min(ln.get_xdata()) and np.max(ln.get_xdata()) < x1
        assert y0 < np.min(ln.get_ydata()) and np.max(ln.get_ydata()) < y1


def test_fig7_reference_path(figures, result, reference):
    ax = the_axes(figures["fig7"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "reference trajectory $(x_r, y_r)$", "obstacles", "goal", "start"]
    path = labelled(ax, "reference trajectory $(x_r, y_r)$")
    x, y = np.asarray(path.get_xdata()), np.asarray(path.get_ydata())
    np.testing.assert_array_equal(x, result.signal("planner.x_r"))
    np.testing.assert_array_equal(y, result.signal("planner.y_r"))
    np.testing.assert_allclose(every_10_s(result, x), reference["x_r"], rtol=0, atol=PATH_TOLERANCE)
    np.testing.assert_allclose(every_10_s(result, y), reference["y_r"], rtol=0, atol=PATH_TOLERANCE)
    assert (x[0], y[0]) == START and math.hypot(x[-1] - GOAL[0], y[-1] - GOAL[1]) < 1e-12
    # the path follows the field (9): each chord of V h = 2 mm along the field at its midpoint
    # (the reference waits at the goal, where (9) is singular, once it is there)
    moving = np.hypot(np.diff(x), np.diff(y)) > 1e-9
    ux, uy = field_9_direction((x[1:] + x[:-1]) / 2, (y[1:] + y[:-1]) / 2)
    chord = np.hypot(np.diff(x), np.diff(y))
    cosine = (np.diff(x) * ux + np.diff(y) * uy)[moving] / chord[moving]
    assert cosine.min() > 1 - 1e-6


def test_fig7_vector_field_is_the_field_9_on_a_grid(figures):
    ax = the_axes(figures["fig7"])
    (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
    X, Y = np.asarray(quiver.X), np.asarray(quiver.Y)
    U, V = np.ma.filled(quiver.U, np.nan), np.ma.filled(quiver.V, np.nan)
    # a regular 25 x 25 grid spanning the axes
    xs, ys = np.unique(X), np.unique(Y)
    assert len(X) == 625 and len(xs) == len(ys) == 25
    np.testing.assert_allclose([xs[0], xs[-1]], ax.get_xlim(), rtol=1e-12)
    np.testing.assert_allclose([ys[0], ys[-1]], ax.get_ylim(), rtol=1e-12)
    np.testing.assert_allclose(np.diff(xs), np.diff(xs)[0], rtol=1e-9)
    # unit arrows along (9); a 1 % change of the field's exponent turns them by ~1e-3
    ux, uy = field_9_direction(X, Y)
    np.testing.assert_allclose(U, ux, rtol=0, atol=1e-12)
    np.testing.assert_allclose(V, uy, rtol=0, atol=1e-12)
    assert np.isfinite(U).all()  # no grid point on a source


def test_fig8_reference_and_actual_trajectory(figures, result, reference):
    ax = the_axes(figures["fig8"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "reference trajectory", "actual trajectory", "obstacles", "goal", "start"]
    ref, actual = labelled(ax, "reference trajectory"), labelled(ax, "actual trajectory")
    np.testing.assert_array_equal(ref.get_xdata(), result.signal("planner.x_r"))
    np.testing.assert_array_equal(ref.get_ydata(), result.signal("planner.y_r"))
    np.testing.assert_array_equal(actual.get_xdata(), result.signal("plant.x"))
    np.testing.assert_array_equal(actual.get_ydata(), result.signal("plant.y"))
    for drawn, name, column in ((ref, "x_r", "get_xdata"), (ref, "y_r", "get_ydata"),
                                (actual, "x", "get_xdata"), (actual, "y", "get_ydata")):
        np.testing.assert_allclose(every_10_s(result, getattr(drawn, column)()), reference[name],
                                   rtol=0, atol=PATH_TOLERANCE, err_msg=name)
    # the robot's path is not the reference: it lags it by up to the largest tracking error
    gap = np.hypot(np.asarray(actual.get_xdata()) - ref.get_xdata(), np.asarray(actual.get_ydata()) - ref.get_ydata())
    assert 0.1 < gap.max() < 0.12
    assert ref.get_linestyle() == ":" and actual.get_linestyle() == "-"


@pytest.mark.parametrize("key, plant_input, controller", [("fig9", "u1", "pifc_v"), ("fig10", "u2", "pifc_theta")])
def test_control_signal_figures(figures, result, reference, fmu_dir, key, plant_input, controller):
    ax = the_axes(figures[key])
    assert (f"{controller}.u", f"plant.{plant_input}") in result.links  # what feeds the plant's input
    (drawn,) = ax.get_lines()
    assert drawn.get_label() == f"{controller}.u"
    t, u = np.asarray(drawn.get_xdata()), np.asarray(drawn.get_ydata())
    np.testing.assert_array_equal(t, result.times)
    np.testing.assert_array_equal(u, result.signal(f"{controller}.u"))
    np.testing.assert_allclose(every_10_s(result, u), reference[plant_input], rtol=0, atol=PATH_TOLERANCE)
    np.testing.assert_allclose(every_10_s(result, t), reference["time"], rtol=0, atol=1e-9)
    unit = units_of(fmu_dir / "wmr_plant.fmu")[plant_input]
    assert ax.get_xlabel() == "t [s]" and ax.get_ylabel() == f"{plant_input} {bracketed(unit)}"
    assert ax.get_xlim() == (0.0, 1200.0)
    # steps ending at their row's time: row k + 1 is what the controller held over [t_k, t_k+1]
    assert drawn.get_drawstyle() == "steps-pre"


def test_u1_and_u2_are_different_signals(figures, reference):
    """Swapping Figs. 9 and 10 must show: the two signals differ by far more than the tolerance."""
    u1 = the_axes(figures["fig9"]).get_lines()[0].get_ydata()
    u2 = the_axes(figures["fig10"]).get_lines()[0].get_ydata()
    assert np.max(np.abs(np.asarray(u1) - u2)) > 1e-3
    assert np.max(np.abs(reference["u1"] - reference["u2"])) > 1e-3


def test_no_plant_no_trajectory_or_control_figures(result):
    """Without a wmr_plant element only Fig. 7 can be drawn."""
    from dataclasses import replace

    models = {e: ("other" if m == "wmr_plant" else m) for e, m in result.models.items()}
    assert list(draw_figures(replace(result, models=models))) == ["fig7"]



@pytest.mark.parametrize("scale", [1e-7, 0.0075, 1.0, 999.0, 12_345.0, 1e6])
def test_every_text_of_a_control_figure_lies_inside_it(result, scale):
    """The figures versus time have fixed margins: their tick labels, axis labels and the power of ten
    above the axis must fit in them for any size of signal (a label cut at the edge fails here)."""
    from dataclasses import replace

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from wmr_cosim.figures.run import figure_control

    table = result.table.copy()
    column = 1 + result.columns.index("pifc_v.u")
    table[:, column] = -scale * np.sin(np.linspace(0.0, 7.0, len(table)))  # negative labels are widest
    fig = figure_control(replace(result, table=table), "pifc_v.u", 9, "u1")
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    ax = the_axes(fig)
    texts = [ax.yaxis.label, ax.xaxis.label, ax.title, ax.yaxis.get_offset_text(),
             *(t for t in ax.get_yticklabels() + ax.get_xticklabels() if t.get_visible() and t.get_text())]
    width, height = fig.bbox.width, fig.bbox.height
    for text in texts:
        box = text.get_window_extent(renderer)
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= width and box.y1 <= height, (text.get_text(), box)
