"""The development-steps calculator against the paper's numbers and the closed forms (12), (18), (19)."""

import math

import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.design.tuning import development_steps


def printed(value, digits=4):
    """The ways a printed 4-decimal number can come from ``value``: rounded or truncated."""
    scale = 10**digits
    return {round(value * scale) / scale, math.floor(value * scale + 1e-9) / scale}


def test_paper_case():
    """Section IV: K_P 0.4938, K_I 0.0125, lambda 0.0253, B_de 0.0076, B_du 0.0037 (0.00375 truncated)."""
    d = development_steps(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.3).as_dict()
    expected = {"K_P": 0.4938, "K_I": 0.0125, "lambda": 0.0253, "B_de": 0.0076, "B_du": 0.0037}
    for key, value in expected.items():
        assert value in printed(d[key]), key
    assert d["B_du"] == pytest.approx(0.00375, rel=1e-12)
    assert 0.0056 in printed(development_steps(4, 1, 1, 0.1, 0.45).as_dict()["B_du"])


@pytest.mark.parametrize("beta, T, k_p, h, B_e", [(4, 1, 1, 0.1, 0.3), (9, 0.5, 2.0, 0.05, 1.0), (1.5, 3, 0.2, 1.0, 2.0)])
def test_closed_forms(beta, T, k_p, h, B_e):
    d = development_steps(beta, T, k_p, h, B_e).as_dict()
    k_c, T_c = 1 / (math.sqrt(beta**3) * T**2 * k_p), beta * T
    K_P = k_c * T_c * (1 - h / (2 * T_c))
    assert d["k_c"] == pytest.approx(k_c, rel=1e-12)
    assert d["T_c"] == pytest.approx(T_c, rel=1e-12)
    assert d["K_P"] == pytest.approx(K_P, rel=1e-12)
    assert d["K_I"] == pytest.approx(k_c * h, rel=1e-12)
    assert d["lambda"] == pytest.approx(2 * h / (2 * T_c - h), rel=1e-12)
    assert d["B_de"] == pytest.approx(d["lambda"] * B_e, rel=1e-12)
    assert d["B_du"] == pytest.approx(K_P * d["lambda"] * B_e, rel=1e-12)


def test_singletons_are_placed_by_m_n_p():
    s = development_steps(4, 1, 1, 0.1, 0.3, m=0.5, n=1.0, p=1.5)
    b = s.tuning.B_du
    assert list(s.singletons()) == ["NB", "NM", "NS", "ZE", "PS", "PM", "PB"]
    assert list(s.singletons().values()) == pytest.approx([-1.5 * b, -b, -0.5 * b, 0, 0.5 * b, b, 1.5 * b])
    default = development_steps(4, 1, 1, 0.1, 0.3).singletons()
    assert default["PB"] == pytest.approx(1.4 * 0.00375) and default["PS"] == pytest.approx(0.8 * 0.00375)


def test_table_shows_more_digits_than_the_paper():
    text = development_steps(4, 1, 1, 0.1, 0.3).table()
    for fragment in ("0.49375", "0.0253165", "0.00759494", "0.00375", "-0.00525"):
        assert fragment in text


@pytest.mark.parametrize("kwargs, message", [
    (dict(beta=20.0), "beta = 20 is not allowed.*Fig. 5 diagrams stop at beta = 20"),
    (dict(beta=25.0), "beta = 25 is not allowed"),
    (dict(beta=1.0), "beta = 1 is not allowed.*needs beta > 1"),
    (dict(beta=float("nan")), "beta = nan"),
    (dict(h=8.0), "h = 8 s is not allowed: it must be < 2 T_c = 8 s"),
    (dict(h=0.0), "h = 0 is not allowed"),
    (dict(T_sigma=-1.0), "T_sigma = -1 is not allowed"),
    (dict(k_p=0.0), "k_p = 0 is not allowed"),
    (dict(B_e=0.0), "B_e = 0 is not allowed"),
    (dict(m=1.3), "m, n, p = 1.3, 1.2, 1.4 are not allowed"),
])
def test_bad_values_are_refused(kwargs, message):
    args = dict(beta=4.0, T_sigma=1.0, k_p=1.0, h=0.1, B_e=0.3) | kwargs
    with pytest.raises(ParameterError, match=message):
        development_steps(**args)


# Every module with an Examples section (grep -rl ">>>" wmr_cosim); loops has none.
@pytest.mark.parametrize("module", ["design.tuning", "design.fig5", "design.sensitivity", "core.eso_tuning"])
def test_docstring_examples_hold(module):
    """The Examples sections a notebook user copies must give what they show."""
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"wmr_cosim.{module}"), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0  # a module whose examples were lost would pass on nothing
    assert result.failed == 0
