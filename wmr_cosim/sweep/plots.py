"""The figures of a sweep, from its table (and, for the worst runs, those runs made again with full results).

* ``sweep_metrics.png`` (grids and ranges): every metric against the first swept
  parameter, one line per value of the others (at most eight); runs that did not finish are
  red crosses on the axis;
* ``sweep_histograms.png`` and ``sweep_cdf.png`` (Monte Carlo): a histogram and the empirical
  distribution function of every metric over the runs that finished;
* ``sweep_worst.png``: the worst runs (failed or diverged first, earliest end first, then by
  largest tracking error) over the nominal run (no swept parameter changed): the path and the
  tracking error, or the controlled variables of a system without planner.  These runs are
  made again where the sweep ran (:func:`~.runner.sweep`), with their full results: a run
  depends on its parameters alone.
"""

import math

import numpy as np

from ..figures import new_figure, save_figure
from .metrics import TRACKING_COLUMNS, loops

__all__ = ["FIGURES", "write_figures", "metric_figure", "distribution_figures", "worst_figure", "worst_runs"]

FIGURES = ("sweep_metrics.png", "sweep_histograms.png", "sweep_cdf.png", "sweep_worst.png")
_MAX_LINES = 8
_LABELS = {
    "final_distance_to_goal": "final distance to goal (m)",
    "max_tracking_error": "largest tracking error (m)",
    "rms_tracking_error": "rms tracking error (m)",
}


def _label(name):
    if name in _LABELS:
        return _LABELS[name]
    kind, _, rest = name.partition("_")
    loop, _, unit = rest.rpartition("_")
    if kind == "overshoot":
        return f"overshoot of {loop} (%)"
    if kind == "settling":
        return f"settling time of {loop} (s)"
    if kind == "effort":
        return f"control effort of {name[7:]}, sum |du|"
    return name


def _metrics(table, parameters):
    skip = set(parameters) | {"status", "reason", "end_time", "result"}
    names = [c for c in table.columns if c not in skip]
    ok = table[table["status"] == "ok"]
    return [n for n in names if np.isfinite(ok[n].to_numpy(dtype=float)).any()]


def _grid(n):
    cols = 2 if n > 1 else 1
    return math.ceil(n / cols), cols


def metric_figure(table, parameters):
    """Every metric against ``parameters[0]``, a line per combination of the other parameters."""
    names = _metrics(table, parameters)
    if not names:
        return None
    rows, cols = _grid(len(names))
    fig, axes = new_figure(5.0 * cols, 2.8 * rows + 0.6, rows, cols, constrained=True)
    x_name, others = parameters[0], list(parameters[1:])
    groups = [((), table)] if not others else list(table.groupby(others, sort=True))
    for k, name in enumerate(names):
        ax = axes[k // cols, k % cols]
        for j, (key, group) in enumerate(groups[:_MAX_LINES]):
            group = group.sort_values(x_name)
            ok = group["status"] == "ok"
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{o} = {v:g}" for o, v in zip(others, key)) or None
            ax.plot(group[x_name][ok], group[name][ok], marker="o", ms=3, color=f"C{j}", label=label)
            bad = group[x_name][~ok]
            if len(bad):
                ax.plot(bad, np.zeros(len(bad)), "x", color="red", transform=ax.get_xaxis_transform(), clip_on=False,
                        label="did not finish" if j == 0 else None)
        ax.set_xlabel(x_name)
        ax.set_ylabel(_label(name))
        ax.grid(True, alpha=0.4)
        if k == 0 and (others or (table["status"] != "ok").any()):
            ax.legend(fontsize="small")
    for k in range(len(names), rows * cols):
        axes[k // cols, k % cols].set_visible(False)
    return fig


def distribution_figures(table, parameters):
    """(histograms, empirical CDFs) of every metric over the runs that finished."""
    names = _metrics(table, parameters)
    if not names:
        return None, None
    ok = table[table["status"] == "ok"]
    rows, cols = _grid(len(names))
    figures = []
    for kind in ("histogram", "cdf"):
        fig, axes = new_figure(5.0 * cols, 2.8 * rows + 0.6, rows, cols, constrained=True)
        for k, name in enumerate(names):
            ax = axes[k // cols, k % cols]
            values = ok[name].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            if kind == "histogram":
                ax.hist(values, bins=max(5, min(50, int(math.sqrt(len(values))) + 1)), color="C0")
                ax.set_ylabel("runs")
            else:
                xs = np.sort(values)
                ax.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color="C0")
                ax.set_ylim(0.0, 1.0)
                ax.set_ylabel("fraction of runs")
            ax.set_xlabel(_label(name))
            ax.grid(True, alpha=0.4)
        for k in range(len(names), rows * cols):
            axes[k // cols, k % cols].set_visible(False)
        n_bad = int((table["status"] != "ok").sum())
        fig.suptitle(f"{len(ok)} runs that finished" + (f" ({n_bad} did not)" if n_bad else ""))
        figures.append(fig)
    return tuple(figures)


def worst_runs(table, count):
    """The run numbers of the ``count`` worst runs (module docstring)."""
    bad = table[table["status"] != "ok"].sort_values("end_time", kind="stable")
    ok = table[table["status"] == "ok"]
    key = next((c for c in TRACKING_COLUMNS[1:2] if c in ok and np.isfinite(ok[c]).any()), None)
    if key is None:
        key = next((c for c in ok.columns if c.startswith("overshoot_")), None)
    ranked = list(bad.index)
    if key is not None:
        ranked += list(ok.sort_values(key, ascending=False, kind="stable").index)
    return ranked[:count]


def worst_figure(results, nominal):
    """The runs ``results`` ({label: RunResult}) drawn over ``nominal`` (a RunResult)."""
    models = nominal.models
    plant = next((e for e, m in models.items() if m == "wmr_plant"), None)
    planner = next((e for e, m in models.items() if m == "wmr_planner"), None)
    panels = []
    if plant and planner:
        panels = ["path", "error"]
    else:
        panels = [c for _, _, _, c in loops(models, nominal.links)][:2]
    if not panels:
        return None
    fig, axes = new_figure(6.0 * len(panels), 5.0, 1, len(panels), constrained=True)
    for ax, panel in zip(axes[0], panels):
        for k, (label, r, style) in enumerate([("nominal", nominal, dict(color="black", lw=2.5, zorder=1))]
                                              + [(run, res, dict(lw=1.0, color=f"C{j}", zorder=2))
                                                 for j, (run, res) in enumerate(results.items())]):
            if panel == "path":
                ax.plot(r.signal(f"{plant}.x"), r.signal(f"{plant}.y"), label=label, **style)
                if k == 0:
                    ax.plot(r.signal(f"{planner}.x_r"), r.signal(f"{planner}.y_r"), color="0.5", ls="--",
                            label="nominal reference")
            elif panel == "error":
                ax.plot(r.times, np.hypot(r.signal(f"{planner}.e_x"), r.signal(f"{planner}.e_y")), label=label, **style)
            else:
                ax.plot(r.times, r.signal(panel), label=label, **style)
        if panel == "path":
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_aspect("equal", adjustable="datalim")
        else:
            ax.set_xlabel("time (s)")
            ax.set_ylabel("tracking error (m)" if panel == "error" else panel)
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize="small")
    return fig


def write_figures(table, plan, out, reruns=None):
    """Write the figures that fit the sweep into ``out``; return their paths.

    ``reruns``: ``(nominal, {label: result})``, the nominal run and the worst runs made again with
    their full results (``sweep_worst.png``), or None.
    """
    written = []
    if plan.axes:
        fig = metric_figure(table, [a.name for a in plan.axes])
        if fig is not None:
            written.append(save_figure(fig, out / FIGURES[0]))
    if plan.draws:
        figures = distribution_figures(table, plan.parameters)
        for name, fig in zip(FIGURES[1:3], figures):
            if fig is not None:
                written.append(save_figure(fig, out / name))
    if reruns is not None and reruns[0] is not None:
        fig = worst_figure(reruns[1], reruns[0])
        if fig is not None:
            written.append(save_figure(fig, out / FIGURES[3]))
    return written
