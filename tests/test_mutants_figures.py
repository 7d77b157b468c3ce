"""Tests written against mutants of the design figures (wmr_cosim/figures/design.py) that the unit
tests let live (docs/mutation.md): what each panel draws, read back from the artists.

Expected data are the diagrams the figure is given (a figure must draw its data, not recompute
it) and the labels the paper's Fig. 5 uses; the numbers themselves are checked elsewhere
(tests/test_design_fig5.py) against an independent simulation.
"""

import numpy as np
import pytest

from wmr_cosim.design.fig5 import beta_grid, design_diagrams
from wmr_cosim.figures.design import DRAWN_SAMPLES, plot_design, plot_sensitivity, visible_samples


@pytest.fixture(scope="module")
def diagrams():
    return design_diagrams(beta_grid(beta_min=1.5, beta_max=16.0, points=12), ref_filter="15")


def test_fig5_draws_each_index_against_beta_on_its_own_panel(diagrams):
    fig = plot_design(diagrams)
    panels = fig.axes
    assert len(panels) == 4
    names = ("overshoot_pct", "settling_time", "first_settling_time", "phase_margin_deg")
    labels = (r"overshoot $\sigma_1$ (%)", r"settling time $t_s/T_\Sigma$ (band $\pm$2 %)",
              r"first settling time $t_1/T_\Sigma$ (band $\pm$2 %)", r"phase margin $\varphi_r$ (deg), of (14)")
    for ax, name, label in zip(panels, names, labels):
        (line,) = ax.get_lines()
        np.testing.assert_array_equal(line.get_xdata(), diagrams.beta)
        np.testing.assert_array_equal(line.get_ydata(), getattr(diagrams, name))
        assert ax.get_xlabel() == r"$\beta$" and ax.get_ylabel() == label
        assert ax.get_xscale() == "log"
        assert ax.get_xlim() == pytest.approx((1.5, 16.0))
    assert [ax.get_yscale() for ax in panels] == ["linear", "log", "linear", "linear"]
    # the overshoot axis starts at 0 and leaves 5 % above the largest overshoot
    assert panels[0].get_ylim() == pytest.approx((0.0, max(1.0, 1.05 * float(np.max(diagrams.overshoot_pct)))))
    assert fig.get_suptitle() == (r"Fig. 5: performance indices of the ESO loop (13), (14) versus $\beta$, "
                                  "reference filter (15)")


@pytest.mark.parametrize("ref_filter, words", [("none", "no reference filter"), ("16", "reference filter (16)")])
def test_fig5_names_its_reference_filter(ref_filter, words):
    d = design_diagrams(beta_grid(beta_min=3.0, beta_max=5.0, points=3, ref_filter=ref_filter), ref_filter=ref_filter)
    assert plot_design(d).get_suptitle().endswith(", " + words)


def test_fig5_ticks_name_beta_at_the_round_values_inside_the_range(diagrams):
    ax = plot_design(diagrams).axes[0]
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert ticks == ["1.5", "2", "3", "4", "5", "7", "10", "15"]


# -- what the figures draw of a long response: visible_samples ------------------------------------

def _runs_extremes(y, runs):
    """Independently of the figure code: for each of ``runs`` consecutive runs of ceil(n / runs) samples
    (the last one shorter), the indices of its smallest and largest sample."""
    size = -(-len(y) // runs)
    wanted = set()
    for start in range(0, len(y), size):
        run = list(y[start:start + size])
        wanted.add(start + run.index(min(run)))
        wanted.add(start + run.index(max(run)))
    return wanted


def test_a_short_response_is_drawn_whole():
    t = np.linspace(0.0, 1.0, DRAWN_SAMPLES)
    y = np.sin(7 * t)
    drawn_t, drawn_y = visible_samples(t, y)
    assert drawn_t is t and drawn_y is y  # DRAWN_SAMPLES samples still are all drawn


@pytest.mark.parametrize("n", [DRAWN_SAMPLES + 1, 3 * DRAWN_SAMPLES + 5, 7 * DRAWN_SAMPLES // 2,
                               10 * DRAWN_SAMPLES + 7])
def test_a_long_response_is_drawn_through_every_runs_extremes_in_time_order(n):
    """n = 4001: the last run holds two samples and is padded; n = 14000: 2000 full runs of 7, no padding,
    the last sample neither its run's smallest nor its largest (drawn for being the response's end)."""
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.5, 1.5, n))
    y = rng.standard_normal(n)
    y[-3], y[-2], y[-1] = 5.0, -5.0, 0.0
    y[1] = y.min() - 1.0  # the smallest: padding the last run with copies of it would hide that run's minimum
    drawn_t, drawn_y = visible_samples(t, y)
    index = np.searchsorted(t, drawn_t)
    np.testing.assert_array_equal(t[index], drawn_t)  # samples of the response, not new points
    np.testing.assert_array_equal(y[index], drawn_y)
    assert np.all(np.diff(index) > 0)  # in time order, each once
    assert {0, n - 1} <= set(index)  # its ends
    assert _runs_extremes(y, DRAWN_SAMPLES // 2) <= set(index)
    assert len(index) <= DRAWN_SAMPLES + 2
    assert drawn_y.min() == y.min() and drawn_y.max() == y.max()


# -- the sensitivity figure: its frame and styles ---------------------------------------------------

@pytest.fixture(scope="module")
def sensitivity():
    from wmr_cosim.design.sensitivity import NominalLoop, sensitivity_response

    return sensitivity_response(NominalLoop(4.0, 1.0, 1.0), "k_p", "reference", stop_time=30.0,
                                points=3 * DRAWN_SAMPLES, delta=0.2)


def _named_lines(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def test_the_sensitivity_figure_frame(sensitivity):
    r = sensitivity
    fig = plot_sensitivity(r)
    assert tuple(fig.get_size_inches()) == (9.0, 7.0)
    top, bottom = fig.axes
    assert top.get_title() == (r"reference step, sensitivity to $k_p$ ($\beta$ = 4, $T_{\Sigma 0}$ = 1 s, "
                               r"$k_{p0}$ = 1)")
    assert top.get_ylabel() == "y" and bottom.get_ylabel() == r"$\partial x_j / \partial k_p$"
    assert bottom.get_xlabel() == "time (s)"
    for ax in (top, bottom):
        assert ax.get_xlim() == (r.time[0], r.time[-1])
        assert all(line.get_visible() for line in ax.get_xgridlines() + ax.get_ygridlines())
        assert ax.xaxis.get_gridlines()[0].get_alpha() == 0.4
        (zero,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("_")]
        assert list(zero.get_ydata()) == [0.0, 0.0] and zero.get_color() == "0.6" and zero.get_linewidth() == 0.5
        assert ax.get_legend() is not None and ax.get_legend()._loc == 0  # "best"


def test_the_sensitivity_figure_tells_its_curves_apart(sensitivity):
    """Each curve its own colour; the prediction dashed; sigma = lambda_1 drawn heavier than lambda_2, 3;
    every curve through the extremes of what it draws (3 x DRAWN_SAMPLES samples here)."""
    from matplotlib.colors import to_hex

    r = sensitivity
    top, bottom = plot_sensitivity(r).axes
    y0, y_true, y_pred = _named_lines(top)
    assert [to_hex(ln.get_color()) for ln in (y0, y_true, y_pred)] == ["#1f77b4", "#d62728", "#2ca02c"]
    assert [ln.get_linestyle() for ln in (y0, y_true, y_pred)] == ["-", "-", "--"]
    lambdas = _named_lines(bottom)
    assert [to_hex(ln.get_color()) for ln in lambdas] == ["#1f77b4", "#ff7f0e", "#2ca02c"]
    assert [ln.get_linewidth() for ln in lambdas] == [2.0, 1.0, 1.0]
    for line, values in zip((y0, y_true, y_pred, *lambdas), (r.y, r.y_perturbed, r.y_predicted, *r.lambdas)):
        drawn_t, drawn_y = visible_samples(r.time, values)
        np.testing.assert_array_equal(line.get_xdata(), drawn_t)
        np.testing.assert_array_equal(line.get_ydata(), drawn_y)
        assert len(drawn_t) < len(r.time)


def test_fig5_frame_and_styles(diagrams):
    from matplotlib.colors import to_hex

    fig = plot_design(diagrams)
    assert tuple(fig.get_size_inches()) == (10.0, 7.0)
    for ax in fig.axes:
        (line,) = ax.get_lines()
        assert to_hex(line.get_color()) == "#1f77b4"
        assert all(g.get_visible() and g.get_alpha() == 0.4 for g in ax.get_xgridlines())
    # the settling-time panel's ticks: the round values (the paper's) within 5 % of its range
    settling = fig.axes[1]
    values = diagrams.settling_time
    round_values = (1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 70, 100, 150, 200, 300, 500, 700, 1000, 2000, 5000)
    expected = [v for v in round_values if values.min() / 1.05 <= v <= values.max() * 1.05]
    assert [float(v) for v in settling.get_yticks()] == [float(v) for v in expected]
    assert [t.get_text() for t in settling.get_yticklabels()] == [f"{v:g}" for v in expected]


def test_fig5_overshoot_axis_of_a_loop_without_overshoot_shows_one_percent():
    d = design_diagrams(beta_grid(beta_min=12.0, beta_max=16.0, points=3), ref_filter="15")
    if float(np.max(d.overshoot_pct)) * 1.05 >= 1.0:
        pytest.skip("these loops overshoot by 1 % or more")
    assert plot_design(d).axes[0].get_ylim() == (0.0, 1.0)
