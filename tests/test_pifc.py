"""PI-fuzzy controller (Fig. 4) and its linear mode (17)."""

import numpy as np
import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.fuzzy import FuzzyBlock
from wmr_cosim.core.pifc import MODE_FUZZY, MODE_LINEAR, PIFCParameters, PIFuzzyController


def test_linear_mode_is_the_discrete_pi_from_rest():
    """u_k = K_P e_k + K_I sum_{j<=k} e_j with e_{-1} = 0, u_{-1} = 0 (docs/cosimulation.md)."""
    c = PIFuzzyController(PIFCParameters(mode=MODE_LINEAR, ref_filter=0))
    rng = np.random.default_rng(7)
    r = rng.normal(size=50)
    y = rng.normal(size=50)
    e = r - y
    u = [c.step(a, b) for a, b in zip(r, y)]
    t = c.tuning
    np.testing.assert_allclose(u, t.K_P * e + t.K_I * np.cumsum(e), rtol=1e-12, atol=1e-15)


def test_filter_15_feeds_the_error():
    c = PIFuzzyController(PIFCParameters(mode=MODE_LINEAR, ref_filter=1))
    c.step(0.0, 0.0)
    for _ in range(10):
        c.step(1.0, 0.0)
    a = np.exp(-0.1 / 4.0)
    assert c.r_f == pytest.approx(1 - a**9)
    assert c.e == pytest.approx(c.r_f)


def test_fuzzy_mode_integrates_the_fuzzy_block_output():
    """u_k = u_{k-1} + FC(e_k, e_k - e_{k-1}) with e_{-1} = 0, u_{-1} = 0."""
    c = PIFuzzyController(PIFCParameters(mode=MODE_FUZZY, ref_filter=0))
    fc = FuzzyBlock(c.params.fuzzy_block)
    rng = np.random.default_rng(3)
    e = 0.2 * rng.normal(size=40)
    u, e_prev = 0.0, 0.0
    for ek in e:
        u += fc(ek, ek - e_prev)
        e_prev = ek
        assert c.step(ek, 0.0) == pytest.approx(u, rel=1e-12, abs=1e-15)


def test_instances_are_independent():
    a = PIFuzzyController(PIFCParameters(B_e=0.3))
    b = PIFuzzyController(PIFCParameters(B_e=0.45, beta=6.0))
    ua = [a.step(0.02, 0.0) for _ in range(5)]
    fresh = PIFuzzyController(PIFCParameters(B_e=0.3))
    assert ua == [fresh.step(0.02, 0.0) for _ in range(5)]
    assert b.step(0.02, 0.0) != ua[0]


@pytest.mark.parametrize("kwargs, name", [
    (dict(beta=1.0), "beta"), (dict(T_sigma=0.0), "T_sigma"), (dict(h=-0.1), "h"), (dict(B_e=0.0), "B_e"),
    (dict(m=1.3), "m, n, p"), (dict(p=2.0), "m, n, p"), (dict(mode=2), "mode"), (dict(ref_filter=5), "ref_filter"),
    (dict(beta=2.0, ref_filter=2), "beta"),
])
def test_bad_parameters_name_the_parameter_and_the_range(kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name} = .* not allowed"):
        PIFCParameters(**kwargs)
