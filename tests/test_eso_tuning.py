"""ESO tuning (12), discretisation (18) and modal equivalence (19) against the paper's numbers."""

import math

import pytest

from wmr_cosim.core.eso_tuning import eso_tuning, pifc_tuning, quasi_continuous_pi
from wmr_cosim.core.errors import ParameterError


def printed(value, digits=4):
    """The ways a printed 4-decimal number can come from ``value``: rounded or truncated."""
    scale = 10**digits
    return {round(value * scale) / scale, math.floor(value * scale + 1e-9) / scale}


def test_paper_case_numbers():
    """Section IV: K_P = 0.4938, K_I = 0.0125, lambda = 0.0253, and the scale factors of (19)."""
    c1 = pifc_tuning(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.3)
    c2 = pifc_tuning(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.45)
    assert 0.4938 in printed(c1.K_P)
    assert 0.0125 in printed(c1.K_I)
    assert 0.0253 in printed(c1.lam)
    assert 0.0076 in printed(c1.B_de)
    assert 0.0037 in printed(c1.B_du)
    assert 0.0114 in printed(c2.B_de)
    assert 0.0056 in printed(c2.B_du)


@pytest.mark.parametrize("beta, T, k_p", [(4, 1, 1), (9, 0.5, 2.0), (2.2, 3.0, 0.4)])
def test_tuning_satisfies_eq_23(beta, T, k_p):
    """(23) writes the controller gain as k_c T_c = 1 / (sqrt(beta) k_p T_sigma), and T_c = beta T_sigma."""
    k_c, T_c = eso_tuning(beta, T, k_p)
    assert T_c == pytest.approx(beta * T)
    assert k_c * T_c == pytest.approx(1 / (math.sqrt(beta) * k_p * T))
    assert 1 / T_c == pytest.approx(1 / (beta * T))  # x3 gain in (23)


def test_discretisation_identities():
    K_P, K_I, lam = quasi_continuous_pi(0.125, 4.0, 0.1)
    assert lam == pytest.approx(K_I / K_P)
    assert lam == pytest.approx(2 * 0.1 / (2 * 4.0 - 0.1))
    t = pifc_tuning(4, 1, 1, 0.1, 0.3)
    assert t.B_du == pytest.approx(t.K_I * 0.3)  # K_F = K_P lambda = K_I


@pytest.mark.parametrize("kwargs, name", [
    (dict(beta=1.0), "beta"), (dict(beta=0.5), "beta"), (dict(T_sigma=0.0), "T_sigma"),
    (dict(k_p=-1.0), "k_p"), (dict(h=0.0), "h"), (dict(h=8.0), "h"), (dict(B_e=0.0), "B_e"),
])
def test_bad_values_are_refused_by_name(kwargs, name):
    args = dict(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.3) | kwargs
    with pytest.raises(ParameterError, match=rf"^{name} = "):
        pifc_tuning(**args)
