"""Fuzzy block: Table I, membership functions (Fig. 6), MAX-MIN and centre of gravity."""

import itertools
import math

import pytest

from wmr_cosim.core.eso_tuning import pifc_tuning
from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.fuzzy import (INPUT_TERMS, OUTPUT_TERMS, FuzzyBlock, FuzzyBlockParameters,
                                  decision_table, input_memberships)

TUNING = pifc_tuning(4, 1, 1, 0.1, 0.3)


def block(m=0.5, n=1.0, p=1.5, t=TUNING, B_e=0.3):
    return FuzzyBlock(FuzzyBlockParameters(B_e, t.B_de, t.B_du, m, n, p))


def test_table_I_is_the_saturated_index_sum():
    """Output term index = e index + de index, saturated to +-3 (docs/cosimulation.md)."""
    rules = decision_table()
    for i, j in itertools.product(range(5), range(5)):
        assert rules[i][j] - 3 == max(-3, min(3, (i - 2) + (j - 2)))


def test_memberships_peak_overlap_and_saturate():
    B = 0.3
    for k, term in enumerate(INPUT_TERMS):
        mu = input_memberships((k - 2) * B / 2, B)
        assert mu[k] == pytest.approx(1.0) and sum(mu) == pytest.approx(1.0)
    for value in (-0.31, -0.2, -0.05, 0.0, 0.01, 0.12, 0.29):
        mu = input_memberships(value, B)
        assert sum(mu) == pytest.approx(1.0)
        assert sum(m > 0 for m in mu) <= 2
    assert input_memberships(5.0, B) == (0, 0, 0, 0, 1)
    assert input_memberships(-5.0, B) == (1, 0, 0, 0, 0)
    assert input_memberships(0.075, B) == pytest.approx((0, 0, 0.5, 0.5, 0))


@pytest.mark.parametrize("m, n, p", [(0.8, 1.2, 1.4), (0.5, 1.0, 1.5), (0.3, 0.9, 1.9)])
def test_rule_peaks_give_the_table_singleton(m, n, p):
    fc = block(m, n, p)
    positions = (-p, -n, -m, 0.0, m, n, p)
    rules = decision_table()
    for i, j in itertools.product(range(5), range(5)):
        e = (i - 2) * 0.3 / 2
        de = (j - 2) * TUNING.B_de / 2
        assert fc(e, de) == pytest.approx(positions[rules[i][j]] * TUNING.B_du, rel=1e-12, abs=1e-15)


def test_equals_linear_pi_at_rule_peaks_for_m_n_p_half_one_three_halves():
    """m, n, p = 0.5, 1, 1.5: the fuzzy block is the linear PI (17) at every rule peak whose
    sum of indices stays within +-3; at the two saturated corners it gives +-p B_du instead."""
    fc = block(0.5, 1.0, 1.5)
    for i, j in itertools.product(range(-2, 3), repeat=2):
        e = i * 0.3 / 2
        de = j * TUNING.B_de / 2
        linear = TUNING.K_P * (de + TUNING.lam * e)
        if abs(i + j) <= 3:
            assert fc(e, de) == pytest.approx(linear, rel=1e-9, abs=1e-15)
        else:
            assert fc(e, de) == pytest.approx(1.5 * TUNING.B_du * (1 if i > 0 else -1), rel=1e-12)


def test_max_min_and_centre_of_gravity_between_peaks():
    """e one quarter of the way from ZE to PS, de half way from NS to ZE (hand computed)."""
    fc = block(0.8, 1.2, 1.4)
    e = 0.25 * 0.15  # mu_ZE = 0.75, mu_PS = 0.25
    de = -0.5 * TUNING.B_de / 2  # mu_NS = 0.5, mu_ZE = 0.5
    # rules: (ZE,NS)->NS 0.5, (ZE,ZE)->ZE 0.5, (PS,NS)->ZE 0.25, (PS,ZE)->PS 0.25; MAX per term
    mu = {"NS": 0.5, "ZE": 0.5, "PS": 0.25}
    s = {"NS": -0.8, "ZE": 0.0, "PS": 0.8}
    expected = sum(mu[k] * s[k] for k in mu) / sum(mu.values()) * TUNING.B_du
    assert fc(e, de) == pytest.approx(expected, rel=1e-12)


def test_output_saturates_beyond_the_scale_factors():
    fc = block(0.8, 1.2, 1.4)
    assert fc(10.0, 10.0) == pytest.approx(1.4 * TUNING.B_du)
    assert fc(-10.0, -10.0) == pytest.approx(-1.4 * TUNING.B_du)
    assert fc(10.0, -10.0) == pytest.approx(0.0, abs=1e-18)


def test_odd_symmetry():
    fc = block(0.8, 1.2, 1.4)
    for e, de in [(0.01, 0.002), (-0.2, 0.004), (0.33, -0.01)]:
        assert fc(-e, -de) == pytest.approx(-fc(e, de), rel=1e-12)


@pytest.mark.parametrize("m, n, p", [(0.0, 1, 1.5), (1.0, 1.0, 1.5), (0.5, 1.6, 1.5), (0.5, 1, 2.0), (-1, 1, 1.5)])
def test_singleton_order_is_enforced(m, n, p):
    with pytest.raises(ParameterError, match="0 < m < n < p < 2"):
        FuzzyBlockParameters(0.3, 0.01, 0.004, m, n, p)


def test_term_names():
    assert OUTPUT_TERMS == ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_saturation_at_plus_minus_B_on_both_sides(sign):
    """Fig. 6: at +-B the outer term has membership 1, and stays 1 beyond; just inside it shares with
    its neighbour.  The same for the block: e = B_e, de = B_de fire (PB, PB) alone, output p B_du."""
    B = 0.3
    outer, inner = (4, 3) if sign > 0 else (0, 1)
    at = sign * B
    beyond = math.nextafter(at, sign * math.inf)
    inside = at * (1 - 1e-9)
    for value in (at, beyond, 10 * at):
        mu = input_memberships(value, B)
        assert mu[outer] == 1.0 and sum(mu) == 1.0, value
    mu = input_memberships(inside, B)
    assert 0.0 < mu[inner] < 1e-8 and mu[outer] == pytest.approx(1.0 - mu[inner], rel=1e-15)
    fc = block(0.8, 1.2, 1.4)
    B_de = TUNING.B_de
    corner = sign * 1.4 * TUNING.B_du  # Table I (PB, PB) = PB, (NB, NB) = NB
    assert fc(at, sign * B_de) == pytest.approx(corner, rel=1e-15)
    assert fc(beyond, math.nextafter(sign * B_de, sign * math.inf)) == pytest.approx(corner, rel=1e-15)
    assert fc(100 * at, 100 * sign * B_de) == pytest.approx(corner, rel=1e-15)
    assert 0 < abs(corner) - abs(fc(inside, sign * B_de * (1 - 1e-9))) < 1e-8 * abs(corner)
    # e saturated alone, de on ZE: rule (PB, ZE) = PM, (NB, ZE) = NM
    assert fc(at, 0.0) == fc(10 * at, 0.0) == pytest.approx(sign * 1.2 * TUNING.B_du, rel=1e-15)
