"""The paper's figures from a run: Fig. 7 (vector field and reference trajectory), Fig. 8
(reference and actual trajectory), Fig. 9 (u1 versus t) and Fig. 10 (u2 versus t); with people
in the system (a ``wmr_pedestrians`` element, the Intelligent Space), the trajectory among the
people's paths with time marks and the clearance versus time; and on request an animation.

They need the roles of Fig. 3 in the system: a ``wmr_planner`` element (reference,
obstacles, goal) and a ``wmr_plant`` element whose inputs u1, u2 are fed by the
controllers.  Each figure function returns its :class:`matplotlib.figure.Figure`
(:func:`wmr_cosim.figures.new_figure`), and writes it as a PNG file when given a path
(:func:`wmr_cosim.figures.save_figure`); :func:`draw_figures` returns them all by key
of :data:`FIGURES`, so what is drawn can be read back from the artists.
"""

import numpy as np

from ..components.registry import COMPONENTS
from ..core.clearance import clearance_series
from ..core.potential_field import field
from ..orchestrator.results import clearance_targets
from . import new_figure, save_figure

__all__ = ["FIGURES", "ANIMATION", "draw_figures", "write_figures", "figure7", "figure8", "figure_control",
           "figure_space", "figure_clearance", "write_animation"]

FIGURES = {
    "fig7": "fig7_vector_field.png",
    "fig8": "fig8_trajectory.png",
    "fig9": "fig9_u1.png",
    "fig10": "fig10_u2.png",
    "space": "space_trajectory.png",
    "clearance": "clearance.png",
}
ANIMATION = "animation.gif"
# Fixed margins (fractions of the figure) of the 7.2 x 3.6 in figures versus time, for tick labels of
# up to five characters (larger and smaller values get a power of ten above the axis): what
# tight_layout finds for them, without measuring every text first (a fifth of the time of all four figures).
_WIDE_MARGINS = dict(left=0.12, right=0.97, bottom=0.16, top=0.9)
TIME_MARK = 100.0  # s between the time marks of the trajectory among the people


def _source_of(result, target):
    return next((s for s, t in result.links if t == target), None)


def _save(fig, path):
    """``fig``, written to ``path`` first if one is given."""
    if path is not None:
        save_figure(fig, path)
    return fig


def _new(width, height):
    """A figure with one axes: ``(fig, ax)``."""
    fig, axes = new_figure(width, height)
    return fig, axes[0, 0]


def _scene(ax, planner):
    """Obstacles, goal and start of the planner's parameters."""
    for j, ob in enumerate(planner.obstacles, start=1):
        ax.plot(ob.x, ob.y, "o", ms=6 + 40 * ob.q, mfc="#d62728", mec="k", label="obstacles" if j == 1 else None)
    ax.plot(planner.x_goal, planner.y_goal, "*", ms=16, mfc="#2ca02c", mec="k", label="goal")
    ax.plot(planner.x_start, planner.y_start, "s", ms=8, mfc="#1f77b4", mec="k", label="start")


def _limits(planner, *paths):
    xs = [planner.x_start, planner.x_goal] + [o.x for o in planner.obstacles]
    ys = [planner.y_start, planner.y_goal] + [o.y for o in planner.obstacles]
    for px, py in paths:
        xs += [np.nanmin(px), np.nanmax(px)]
        ys += [np.nanmin(py), np.nanmax(py)]
    margin = 0.08 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    return (min(xs) - margin, max(xs) + margin), (min(ys) - margin, max(ys) + margin)


def _finish_plane(fig, ax, planner, limits, title, path):
    """Scene, axes in metres at equal scale, legend, file: what Figs. 7 and 8 share."""
    _scene(ax, planner)
    (x0, x1), (y0, y1) = limits
    ax.set(xlim=(x0, x1), ylim=(y0, y1), xlabel="x [m]", ylabel="y [m]", aspect="equal", title=title)
    ax.legend(loc="center left", fontsize=8, framealpha=0.9)
    return _save(fig, path)


def figure7(result, planner_name, planner, path=None):
    x_r, y_r = result.signal(f"{planner_name}.x_r"), result.signal(f"{planner_name}.y_r")
    limits = (x0, x1), (y0, y1) = _limits(planner, (x_r, y_r))
    gx, gy = np.meshgrid(np.linspace(x0, x1, 25), np.linspace(y0, y1, 25))
    rho = np.array([field(planner.sources, a, b) for a, b in zip(gx.ravel(), gy.ravel())])
    norm = np.hypot(rho[:, 0], rho[:, 1])
    norm[norm == 0] = np.nan
    fig, ax = _new(6.4, 6.4)
    ax.quiver(gx.ravel(), gy.ravel(), rho[:, 0] / norm, rho[:, 1] / norm, color="0.55", angles="xy",
              scale_units="xy", scale=1.8 / ((x1 - x0) / 25), width=0.003)
    ax.plot(x_r, y_r, "b-", lw=1.8, label="reference trajectory $(x_r, y_r)$")
    return _finish_plane(fig, ax, planner, limits, "Fig. 7: vector field and reference trajectory", path)


def figure8(result, planner_name, plant_name, planner, path=None):
    x_r, y_r = result.signal(f"{planner_name}.x_r"), result.signal(f"{planner_name}.y_r")
    x, y = result.signal(f"{plant_name}.x"), result.signal(f"{plant_name}.y")
    fig, ax = _new(6.4, 6.4)
    ax.plot(x_r, y_r, "k:", lw=2.0, label="reference trajectory")
    ax.plot(x, y, "b-", lw=1.2, label="actual trajectory")
    return _finish_plane(fig, ax, planner, _limits(planner, (x_r, y_r), (x, y)),
                  "Fig. 8: reference and actual trajectory", path)


def figure_control(result, column, number, label, path=None):
    """Fig. 9 or 10: ``column``, the plant's input ``label`` (unit 1), versus time.

    Steps ending at each row's time: row k + 1 holds what the block output over [t_k, t_k+1]
    (docs/cosimulation.md).
    """
    fig, ax = _new(7.2, 3.6)
    ax.plot(result.times, result.signal(column), drawstyle="steps-pre", lw=1.0, color="b", label=column)
    ax.set(xlabel="t [s]", ylabel=f"{label} [-]", xlim=(result.times[0], result.times[-1]),
           title=f"Fig. {number}: control signal {label} versus time")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))  # short tick labels: the margins fit them
    ax.grid(True, lw=0.4, alpha=0.6)
    fig.subplots_adjust(**_WIDE_MARGINS)
    return _save(fig, path)


def _people(result):
    """``[(label, x, y)]`` of the people walking in ``result`` (the targets that move)."""
    return [(t.name, np.asarray(t.x), np.asarray(t.y)) for t in clearance_targets(result) if np.ndim(t.x)]


def figure_space(result, planner_name, plant_name, planner, path=None):
    """The robot's trajectory and the reference among the people's paths, with time marks every
    :data:`TIME_MARK` seconds on the robot and on each person, and the closest approach."""
    x_r, y_r = result.signal(f"{planner_name}.x_r"), result.signal(f"{planner_name}.y_r")
    x, y = result.signal(f"{plant_name}.x"), result.signal(f"{plant_name}.y")
    people = _people(result)
    fig, ax = _new(6.4, 6.4)
    ax.plot(x_r, y_r, "k:", lw=1.5, label="reference trajectory")
    ax.plot(x, y, "b-", lw=1.2, label="robot")
    marks = np.flatnonzero(np.isclose(np.mod(result.times - result.times[0] + 1e-9, TIME_MARK), 0.0, atol=1e-6))
    ax.plot(x[marks], y[marks], "b.", ms=5)
    colours = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#2ca02c")
    for (label, px, py), colour in zip(people, colours):
        ax.plot(px, py, "-", color=colour, lw=1.0, label=f"{label}")
        ax.plot(px[marks], py[marks], ".", color=colour, ms=5)
    for k in marks:
        ax.annotate(f"{result.times[k]:.0f} s", (x[k], y[k]), fontsize=6, color="b", xytext=(3, 3),
                    textcoords="offset points")
    targets = clearance_targets(result)
    distances, _ = clearance_series(list(result.times), list(x), list(y), targets)
    k = int(np.argmin(distances))
    ax.plot([x[k]], [y[k]], "x", color="r", ms=9, mew=2, label=f"closest: {distances[k]:.2f} m at {result.times[k]:.0f} s")
    return _finish_plane(fig, ax, planner, _limits(planner, (x_r, y_r), (x, y), *[(px, py) for _, px, py in people]),
                         "Trajectory among the people (marks every 100 s)", path)


def figure_clearance(result, plant_name, path=None):
    """The robot's distance to the nearest obstacle or person versus time, and the 0.5 m it must keep."""
    from ..core.intelligent_space import REQUIRED_CLEARANCE

    times, x, y = list(result.times), list(result.signal(f"{plant_name}.x")), list(result.signal(f"{plant_name}.y"))
    fig, ax = _new(7.2, 3.6)
    each = []
    for target in clearance_targets(result):
        each.append(clearance_series(times, x, y, [target])[0])
        ax.plot(result.times, each[-1], lw=0.8, label=target.name)
    nearest = np.min(each, axis=0)  # what clearance_series over all the targets gives
    ax.plot(result.times, nearest, "k-", lw=1.6, label="nearest")
    ax.axhline(REQUIRED_CLEARANCE, color="r", ls="--", lw=1.0, label=f"{REQUIRED_CLEARANCE:g} m")
    ax.set(xlabel="t [s]", ylabel="clearance [m]", xlim=(result.times[0], result.times[-1]),
           ylim=(0.0, min(10.0, float(np.max(nearest)) * 1.2 + 0.5)), title="Clearance versus time")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    fig.subplots_adjust(**_WIDE_MARGINS)
    return _save(fig, path)


def write_animation(result, path, frames=120, fps=12):
    """An animation of the run as a GIF (matplotlib's Pillow writer): the robot, the reference point and
    the people moving, ``frames`` frames evenly over the run; returns ``path``."""
    import tempfile
    from pathlib import Path

    from matplotlib.animation import FuncAnimation, PillowWriter

    from ..fileio import atomic_write

    planner_name, plant_name = result.element_of_model("wmr_planner"), result.element_of_model("wmr_plant")
    if not plant_name:
        raise ValueError("an animation needs a wmr_plant element")
    x, y = result.signal(f"{plant_name}.x"), result.signal(f"{plant_name}.y")
    people = _people(result)
    fig, ax = _new(5.6, 5.6)
    if planner_name:
        planner = COMPONENTS["planner"].block.core(result.parameters[planner_name])
        x_r, y_r = result.signal(f"{planner_name}.x_r"), result.signal(f"{planner_name}.y_r")
        ax.plot(x_r, y_r, "k:", lw=1.0)
        _scene(ax, planner)
        (x0, x1), (y0, y1) = _limits(planner, (x_r, y_r), (x, y), *[(px, py) for _, px, py in people])
        ax.set(xlim=(x0, x1), ylim=(y0, y1), aspect="equal", xlabel="x [m]", ylabel="y [m]")
    trail, = ax.plot([], [], "b-", lw=1.0)
    robot, = ax.plot([], [], "bo", ms=7)
    walkers = [ax.plot([], [], "o", color="#ff7f0e", ms=7)[0] for _ in people]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    indices = np.linspace(0, len(result.times) - 1, max(2, int(frames))).round().astype(int)

    def draw(k):
        trail.set_data(x[:k + 1], y[:k + 1])
        robot.set_data([x[k]], [y[k]])
        for artist, (_, px, py) in zip(walkers, people):
            artist.set_data([px[k]], [py[k]])
        clock.set_text(f"t = {result.times[k]:.0f} s")
        return [trail, robot, clock, *walkers]

    animation = FuncAnimation(fig, draw, frames=indices, blit=False)
    with tempfile.TemporaryDirectory(prefix="wmr_animation_") as tmp:
        gif = Path(tmp) / "animation.gif"
        animation.save(gif, writer=PillowWriter(fps=fps))  # the writer names its own file
        with atomic_write(path, "wb") as f:
            f.write(gif.read_bytes())
    return path


def _figure_makers(result):
    """``(key of FIGURES, function drawing that Figure)`` for the figures the system's roles allow."""
    planner_name, plant_name = result.element_of_model("wmr_planner"), result.element_of_model("wmr_plant")
    makers = []
    if planner_name:
        planner = COMPONENTS["planner"].block.core(result.parameters[planner_name])
        makers.append(("fig7", lambda: figure7(result, planner_name, planner)))
        if plant_name:
            makers.append(("fig8", lambda: figure8(result, planner_name, plant_name, planner)))
    if plant_name:
        for number, plant_input, key in ((9, "u1", "fig9"), (10, "u2", "fig10")):
            source = _source_of(result, f"{plant_name}.{plant_input}")
            if source:
                makers.append((key, lambda s=source, n=number, u=plant_input: figure_control(result, s, n, u)))
    if plant_name and _people(result):  # the Intelligent Space
        if planner_name:
            makers.append(("space", lambda: figure_space(result, planner_name, plant_name, planner)))
        makers.append(("clearance", lambda: figure_clearance(result, plant_name)))
    return makers


def draw_figures(result):
    """The figures the system's roles allow: ``{key of FIGURES: Figure}``, in the order of FIGURES."""
    return {key: make() for key, make in _figure_makers(result)}


def write_figures(result, out_dir):
    """Write the figures the system's roles allow, one drawn and saved at a time; returns the paths."""
    written = []
    for key, make in _figure_makers(result):
        _save(make(), out_dir / FIGURES[key])
        written.append(out_dir / FIGURES[key])
    return written
