"""The paper's figures from a run: Fig. 7 (vector field and reference trajectory), Fig. 8
(reference and actual trajectory), Fig. 9 (u1 versus t) and Fig. 10 (u2 versus t).

They need the roles of Fig. 3 in the system: a ``wmr_planner`` element (reference,
obstacles, goal) and a ``wmr_plant`` element whose inputs u1, u2 are fed by the
controllers.  Each figure function returns its :class:`matplotlib.figure.Figure`
(:func:`wmr_cosim.figures.new_figure`), and writes it as a PNG file when given a path
(:func:`wmr_cosim.figures.save_figure`); :func:`draw_figures` returns them all by key
of :data:`FIGURES`, so what is drawn can be read back from the artists.
"""

import numpy as np

from ..components.registry import COMPONENTS
from ..core.potential_field import field
from . import new_figure, save_figure

__all__ = ["FIGURES", "draw_figures", "write_figures", "figure7", "figure8", "figure_control"]

FIGURES = {
    "fig7": "fig7_vector_field.png",
    "fig8": "fig8_trajectory.png",
    "fig9": "fig9_u1.png",
    "fig10": "fig10_u2.png",
}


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
    ax.grid(True, lw=0.4, alpha=0.6)
    fig.tight_layout()
    return _save(fig, path)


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
