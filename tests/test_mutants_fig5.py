"""Tests written against mutants of wmr_cosim/design/fig5.py that the unit tests let live (docs/mutation.md):
the refusals' messages, the edges of what can be resolved, the forms a system may be given in, the grid's ends.

Independent values: closed forms (a first-order lag's step indices), the same system in another form, and
the bounds the functions document.
"""

import math

import numpy as np
import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.design.fig5 import (BETA_DIAGRAM_MAX, GOLDEN_RATIO_SQUARED, beta_grid, design_diagrams,
                                   performance_indices, require_band, require_resolvable, resolvable,
                                   smallest_resolvable_beta, step_indices)


@pytest.mark.parametrize("band", [0.0, 1.0, 1e-7, -0.02])
def test_a_band_outside_its_range_is_refused_naming_it(band):
    with pytest.raises(ParameterError) as e:
        require_band(band)
    assert str(e.value) == (f"band = {band:g} is not allowed: it must satisfy 1e-06 <= band < 1 (0.02 is +-2 %)"
                            if band != 1e-7 else
                            "band = 1e-07 is not allowed: it must satisfy 1e-06 <= band < 1 (0.02 is +-2 %)")


@pytest.mark.parametrize("band, shown", [(math.nan, "nan"), (math.inf, "inf"), ("wide", "'wide'"), (None, "None")])
def test_a_band_that_is_no_finite_number_is_refused_naming_it(band, shown):
    with pytest.raises(ParameterError, match=rf"^band = {shown} is not allowed: it must be a finite number$"):
        require_band(band)


@pytest.mark.parametrize("beta, ref_filter", [(1.0, "none"), (0.5, "none"), (2.0, "16"), (GOLDEN_RATIO_SQUARED, "16")])
def test_below_the_loops_range_nothing_is_resolvable(beta, ref_filter):
    """(13) is stable only for beta > 1; (16) exists only for beta > phi^2 = 2.618."""
    assert resolvable(beta, ref_filter) is False


@pytest.mark.parametrize("ref_filter, floor", [("none", 1.0), ("16", GOLDEN_RATIO_SQUARED)])
def test_the_smallest_resolvable_beta_is_the_edge_to_four_decimals(ref_filter, floor):
    least = smallest_resolvable_beta(ref_filter)
    assert floor < least < 3.0 and round(least, 4) == least
    assert resolvable(least, ref_filter) and not resolvable(least - 1e-4, ref_filter)


@pytest.mark.parametrize("ref_filter, near", [("none", "closer to 1 the step response"),
                                              ("16", "closer to 2.618 the step response")])
def test_an_unresolvable_beta_is_refused_saying_the_smallest_that_is(ref_filter, near):
    least = smallest_resolvable_beta(ref_filter)
    beta = least - 1e-3
    with pytest.raises(ParameterError) as e:
        require_resolvable(beta, ref_filter, 0.02)
    text = str(e.value)
    assert text.startswith(f"beta = {beta:g} is not allowed with band = 0.02 and reference filter ")
    assert f"it must be >= {least:g}" in text and near in text and "more than 200000 samples" in text
    with pytest.raises(ParameterError, match=rf"^beta = {beta:g} is not allowed"):
        performance_indices(beta, ref_filter)


def test_the_largest_beta_of_the_diagrams_has_indices():
    p = performance_indices(BETA_DIAGRAM_MAX)
    assert p.beta == BETA_DIAGRAM_MAX and 0.0 <= p.overshoot_pct < 43.4  # less overshoot than at beta = 4


def test_a_first_order_lag_in_every_form_has_its_closed_form_indices():
    """y = K (1 - exp(-t / T)): no overshoot; it enters the band for good at t = T ln(1 / band)."""
    K, T, band = 2.5, 0.7, 0.02
    expected = T * math.log(1.0 / band)
    forms = [([K], [T, 1.0]),  # (num, den)
             ([[-1.0 / T]], [[1.0]], [[K / T]], [[0.0]]),  # (A, B, C, D) as nested lists
             (np.array([[-1.0 / T]]), np.array([1.0]), np.array([K / T]), np.array(0.0))]  # 1-D and 0-D arrays
    t_end = (math.log(1.0 / band) + 12.0) * T  # the grid's end: ln(1 / band) and 12 more time constants
    for form in forms:
        s = step_indices(form, band)
        assert s.overshoot_pct == 0.0
        # monotone: its "peak" is the grid's last sample (StepIndices), not a refined maximum
        assert s.peak_time == pytest.approx(t_end, rel=1e-12)
        assert s.peak == pytest.approx(K * (1.0 - math.exp(-t_end / T)), rel=1e-12)
        assert s.final_value == pytest.approx(K, rel=1e-12)
        assert s.settling_time == pytest.approx(expected, rel=1e-6)
        assert s.first_settling_time == pytest.approx(expected, rel=1e-6)


def test_a_python_control_system_gives_the_indices_of_its_matrices():
    control = pytest.importorskip("control")
    sys = control.tf([2.0, 1.0], [1.0, 0.8, 1.0])
    A, B, C, D = (np.asarray(m) for m in (control.ss(sys).A, control.ss(sys).B, control.ss(sys).C,
                                         control.ss(sys).D))
    assert step_indices(sys) == step_indices((A, B, C, D))
    assert step_indices(sys) == step_indices(([2.0, 1.0], [1.0, 0.8, 1.0]))


@pytest.mark.parametrize("den", [[1.0, -0.5], [1.0, 0.0], [1.0, 0.0, 1.0]], ids=["unstable", "integrator", "undamped"])
def test_a_system_that_does_not_settle_is_refused(den):
    """A pole on the imaginary axis (an integrator, an undamped oscillator) does not settle either."""
    with pytest.raises(ParameterError, match="^the system is not stable: its step response does not settle$"):
        step_indices(([1.0], den))


def test_the_grid_holds_its_ends_exactly_and_the_points_asked():
    grid = beta_grid(beta_min=1.3, beta_max=17.3, points=7)
    assert len(grid) == 7 and grid[0] == 1.3 and grid[-1] == 17.3
    np.testing.assert_allclose(np.diff(np.log(grid)), math.log(17.3 / 1.3) / 6, rtol=1e-12)


@pytest.mark.parametrize("zeta, wn", [(0.3, 2.0), (0.6, 0.5)])
def test_a_second_order_loop_has_its_closed_form_overshoot_and_peak_time(zeta, wn):
    """wn^2 / (s^2 + 2 zeta wn s + wn^2): overshoot 100 exp(-zeta pi / sqrt(1 - zeta^2)) at t = pi / wd."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    s = step_indices(([wn**2], [1.0, 2.0 * zeta * wn, wn**2]))
    assert s.overshoot_pct == pytest.approx(100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2)), rel=1e-8)
    assert s.peak_time == pytest.approx(math.pi / wd, rel=1e-6)
    assert s.peak == pytest.approx(1.0 + s.overshoot_pct / 100.0, rel=1e-10)
    assert s.first_settling_time < s.settling_time


def test_a_response_inside_the_band_from_the_start_has_settled_at_zero():
    """K (0.99 T s + 1) / (T s + 1): y(0+) = 0.99 K, within 2 % of K from the first instant, rising to K."""
    K, T = 3.0, 2.0
    s = step_indices(([0.99 * T * K, K], [T, 1.0]))
    assert s.settling_time == 0.0 and s.first_settling_time == 0.0 and s.overshoot_pct == 0.0
    assert s.final_value == pytest.approx(K, rel=1e-12)


def test_the_defaults_are_the_papers_diagrams_without_reference_filter_and_a_2_percent_band():
    assert resolvable(4.0) and not resolvable(1.0)
    assert smallest_resolvable_beta() == smallest_resolvable_beta("none", 0.02)
    grid = beta_grid()
    assert len(grid) == 200 and grid[-1] == BETA_DIAGRAM_MAX
    betas = [2.0, 4.0]
    default, explicit = design_diagrams(betas), design_diagrams(betas, "none", 0.02)
    assert default.ref_filter == "none" and default.band == 0.02
    for name in ("overshoot_pct", "settling_time", "first_settling_time", "phase_margin_deg"):
        np.testing.assert_array_equal(getattr(default, name), getattr(explicit, name))


@pytest.mark.parametrize("order", [6, 11, 14])
def test_a_repeated_pole_settles_when_the_regularized_gamma_function_says(order):
    """1 / (s + 1)^N: 1 - y(t) = Q(N, t), the regularized upper incomplete gamma function, so t_s solves
    Q(N, t_s) = band.  From N = 11 on, the response is still outside the band at the end of the first grid
    (its slow mode's residue grows like t^(N-1)): the grid must be extended to find t_s."""
    from scipy.special import gammainccinv

    s = step_indices(([1.0], list(np.poly([-1.0] * order))), 0.02)
    assert s.overshoot_pct == 0.0
    assert s.settling_time == pytest.approx(gammainccinv(order, 0.02), rel=1e-9)
    assert s.first_settling_time == s.settling_time


def test_below_phi_squared_the_filter_16_loop_is_refused_saying_so():
    with pytest.raises(ParameterError, match=r"^beta = 2 is not allowed .*\(closer to 2.618 the step response"):
        performance_indices(2.0, "16")


def test_a_largest_beta_below_the_default_first_one_is_refused():
    with pytest.raises(ParameterError, match=r"^beta_max = 1.05 is not allowed: it must be > 1.05, the default first"):
        beta_grid(beta_max=1.05)


def test_fig5_ticks_reach_the_end_of_the_papers_range():
    from wmr_cosim.figures.design import plot_design

    ax = plot_design(design_diagrams(beta_grid(beta_min=1.5, beta_max=20.0, points=5))).axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1.5", "2", "3", "4", "5", "7", "10", "15", "20"]


def test_a_response_that_starts_at_its_peak_has_it_at_time_zero():
    """(2 s + 1) / (s + 1): y(0+) = 2 falls to 1 as 1 + exp(-t): overshoot 100 % at t = 0."""
    s = step_indices(([2.0, 1.0], [1.0, 1.0]))
    assert s.peak_time == 0.0 and s.peak == pytest.approx(2.0, rel=1e-12)
    assert s.overshoot_pct == pytest.approx(100.0, rel=1e-10)
    assert s.settling_time == pytest.approx(math.log(1.0 / 0.02), rel=1e-9)  # exp(-t) = 0.02
