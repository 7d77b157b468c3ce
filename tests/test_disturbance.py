"""Disturbances (20)."""

import pytest

from wmr_cosim.core.disturbance import DisturbanceProfile
from wmr_cosim.core.errors import ParameterError


def test_eq_20_levels():
    d = DisturbanceProfile(0.006)
    expected = {0: 0, 109.9: 0, 110: 0.006, 219.9: 0.006, 220: 0, 439.9: 0, 440: -0.006, 549.9: -0.006,
                550: 0, 769.9: 0, 770: 0.006, 879.9: 0.006, 880: 0, 1200: 0}
    for t, level in expected.items():
        assert d(t) == pytest.approx(level, abs=1e-18), t


def test_accumulated_time_switches_at_the_same_sample():
    """0.1 added 1100 times falls short of 110 by round-off; it still counts as t = 110."""
    t = 0.0
    for _ in range(1100):
        t += 0.1
    assert t != 110.0
    assert DisturbanceProfile(1.0)(t) == 1.0


def test_bad_profiles_are_refused():
    with pytest.raises(ParameterError, match="must not decrease"):
        DisturbanceProfile(1.0, (2.0, 1.0), (1.0, -1.0))
    with pytest.raises(ParameterError, match="pair up"):
        DisturbanceProfile(1.0, (1.0,), (1.0, -1.0))
