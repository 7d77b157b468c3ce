"""Reference filters (15), (16): continuous forms and their exact sampled versions."""


import numpy as np
import pytest

# python-control (0.9 s to import) is imported by the tests that use it, not when pytest collects this file.

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.reference_filter import (GOLDEN_RATIO_SQUARED, discrete_reference_filter,
                                             reference_filter_15, reference_filter_16)


@pytest.mark.parametrize("kind, beta, T", [(1, 4.0, 1.0), (2, 4.0, 1.0), (2, 9.0, 0.5), (1, 1.5, 2.0)])
def test_sampled_filter_equals_zoh_discretisation(kind, beta, T):
    """The filter's response to a held input is that of control.sample_system(..., 'zoh')."""
    import control
    h = 0.1
    num, den = (reference_filter_15 if kind == 1 else reference_filter_16)(beta, T)
    Hd = control.sample_system(control.tf(num, den), h, method="zoh")
    rng = np.random.default_rng(1)
    r = np.concatenate([np.zeros(5), rng.normal(size=200)])
    expected = control.forced_response(Hd, U=r).outputs
    f = discrete_reference_filter(kind, beta, T, h)
    f.reset(0.0)
    np.testing.assert_allclose([f(x) for x in r], expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_state_starts_at_the_first_sample(kind):
    f = discrete_reference_filter(kind, 4.0, 1.0, 0.1)
    assert f(0.37) == pytest.approx(0.37)
    assert f(0.37) == pytest.approx(0.37)


def test_filter_16_has_unit_dc_gain_and_real_poles():
    num, den = reference_filter_16(4.0, 1.0)
    assert num[-1] / den[-1] == 1.0
    assert np.isreal(np.roots(den)).all()


def test_filter_16_below_golden_ratio_squared_is_refused():
    assert GOLDEN_RATIO_SQUARED == pytest.approx(2.618034, abs=1e-6)
    with pytest.raises(ParameterError, match="beta = 2.5 is not allowed with reference filter \\(16\\)"):
        reference_filter_16(2.5, 1.0)
    with pytest.raises(ParameterError, match="beta"):
        discrete_reference_filter(2, 2.0, 1.0, 0.1)
    assert reference_filter_16(2.7, 1.0)[1][0] > 0


def test_unknown_filter_is_refused():
    with pytest.raises(ParameterError, match="ref_filter = 3"):
        discrete_reference_filter(3, 4.0, 1.0, 0.1)
