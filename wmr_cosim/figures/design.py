"""The design diagrams: Fig. 5 (performance indices of the ESO loop versus beta) and the
sensitivity responses of the closed loop (24).

They draw what :mod:`wmr_cosim.design.fig5` and :mod:`wmr_cosim.design.sensitivity`
compute (a :class:`~wmr_cosim.design.fig5.Fig5Diagrams`, a
:class:`~wmr_cosim.design.sensitivity.SensitivityResponse`) and return the
:class:`~matplotlib.figure.Figure`; those modules write it next to its CSV.
"""

import numpy as np

from . import new_figure

__all__ = ["DRAWN_SAMPLES", "visible_samples", "plot_design", "plot_sensitivity"]

_LOG_TICKS = (1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 70, 100, 150, 200, 300, 500, 700, 1000, 2000, 5000)
_PARAM_TEX = {"k_p": r"k_p", "T_sigma": r"T_\Sigma"}
# Fixed margins (fractions of the figure) for the labels these figures carry: matplotlib's
# constrained layout finds about the same ones but measures every text twice to do it, more
# than half the time of drawing the figure.
_DESIGN_MARGINS = dict(left=0.075, right=0.985, bottom=0.075, top=0.93, wspace=0.25, hspace=0.28)
_SENSITIVITY_MARGINS = dict(left=0.09, right=0.98, bottom=0.075, top=0.95, hspace=0.18)
# A response of more samples than this is drawn through the smallest and the largest sample of
# each of half as many runs of samples: on a figure 1000 pixels wide the eye sees the same curve,
# every peak included, and the drawing does not grow with --points (up to 1e6).
DRAWN_SAMPLES = 4000


def visible_samples(t, y):
    """``(t, y)`` as drawn: all of it up to :data:`DRAWN_SAMPLES`, else each run's extremes, in time order."""
    n = len(t)
    if n <= DRAWN_SAMPLES:
        return t, y
    runs = DRAWN_SAMPLES // 2
    size = -(-n // runs)
    padded = np.concatenate([y, np.full(runs * size - n, y[-1])]).reshape(runs, size)
    start = np.arange(runs) * size
    keep = np.concatenate([[0, n - 1], start + np.argmin(padded, axis=1), start + np.argmax(padded, axis=1)])
    keep = np.unique(np.minimum(keep, n - 1))
    return t[keep], y[keep]


def _filter_title(ref_filter):
    return {"none": "no reference filter", "15": "reference filter (15)", "16": "reference filter (16)"}[ref_filter]


def plot_design(diagrams):
    """The four Fig. 5 curves on a 2 x 2 grid, beta on a logarithmic axis: return the figure."""
    fig, axes = new_figure(10.0, 7.0, 2, 2)
    fig.subplots_adjust(**_DESIGN_MARGINS)
    pct = f"{100 * diagrams.band:g} %"
    panels = (
        ("overshoot_pct", r"overshoot $\sigma_1$ (%)"),
        ("settling_time", rf"settling time $t_s/T_\Sigma$ (band $\pm${pct})"),
        ("first_settling_time", rf"first settling time $t_1/T_\Sigma$ (band $\pm${pct})"),
        ("phase_margin_deg", r"phase margin $\varphi_r$ (deg), of (14)"),
    )
    lo, hi = diagrams.beta[0], diagrams.beta[-1]
    ticks = [lo] + [t for t in (1.5, 2, 3, 4, 5, 7, 10, 15, 20) if 1.15 * lo < t <= hi]
    for ax, (name, label) in zip(axes.flat, panels):
        ax.plot(diagrams.beta, getattr(diagrams, name), color="C0")
        ax.set_xscale("log")
        ax.minorticks_off()
        if name == "settling_time":  # t_s grows without bound as beta -> 1: logarithmic axis
            ax.set_yscale("log")
            values = diagrams.settling_time
            yt = [v for v in _LOG_TICKS if values.min() / 1.05 <= v <= values.max() * 1.05]
            ax.set_yticks(yt, [f"{v:g}" for v in yt])
            ax.minorticks_off()
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.set_xlim(lo, hi)
        ax.set_xlabel(r"$\beta$")
        ax.set_ylabel(label)
        if name == "overshoot_pct":
            ax.set_ylim(bottom=0.0, top=max(1.0, 1.05 * float(np.max(diagrams.overshoot_pct))))
        ax.grid(True, alpha=0.4)
    fig.suptitle(rf"Fig. 5: performance indices of the ESO loop (13), (14) versus $\beta$, "
                 f"{_filter_title(diagrams.ref_filter)}")
    return fig


def plot_sensitivity(response):
    """Output y (with the prediction and the perturbed output) and the sensitivity functions: return the figure."""
    r = response
    fig, axes = new_figure(9.0, 7.0, 2, 1)
    fig.subplots_adjust(**_SENSITIVITY_MARGINS)
    top, bottom = axes[:, 0]
    a = _PARAM_TEX[r.param]
    top.plot(*visible_samples(r.time, r.y), color="C0", label=r"nominal $y_0$")
    if r.delta is not None:
        change = f"{100 * r.delta:+g} %"
        top.plot(*visible_samples(r.time, r.y_perturbed), color="C3", label=rf"true $y$, ${a}$ {change}")
        top.plot(*visible_samples(r.time, r.y_predicted), color="C2", ls="--",
                 label=rf"prediction $y_0 + \sigma\,\Delta {a}$, ${a}$ {change}")
    top.set_ylabel("y")
    top.legend(loc="best")
    top.set_title(f"{r.input} step, sensitivity to ${a}$ ($\\beta$ = {r.loop.beta:g}, "
                  f"$T_{{\\Sigma 0}}$ = {r.loop.T_sigma0:g} s, $k_{{p0}}$ = {r.loop.k_p0:g})")
    labels = (r"$\sigma = \lambda_1$", r"$\lambda_2$", r"$\lambda_3$")
    for i, (values, label) in enumerate(zip(r.lambdas, labels)):
        bottom.plot(*visible_samples(r.time, values), color=f"C{i}", lw=2.0 if i == 0 else 1.0, label=label)
    bottom.set_ylabel(rf"$\partial x_j / \partial {a}$")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="best")
    for ax in (top, bottom):
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_xlim(r.time[0], r.time[-1])
        ax.grid(True, alpha=0.4)
    return fig
