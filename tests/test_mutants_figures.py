"""Tests written against mutants of the design figures (wmr_cosim/figures/design.py) that the unit
tests let live (docs/mutation.md): what each panel draws, read back from the artists.

Expected data are the diagrams the figure is given (a figure must draw its data, not recompute
it) and the labels the paper's Fig. 5 uses; the numbers themselves are checked elsewhere
(tests/test_design_fig5.py) against an independent simulation.
"""

import numpy as np
import pytest

from wmr_cosim.design.fig5 import beta_grid, design_diagrams
from wmr_cosim.figures.design import plot_design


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
