"""Every bound of a parameter range, tried on both sides: the last value allowed and the first refused.

"Just inside" is the next float where the bound is computed exactly (math.nextafter); where the
bound itself is the result of rounding (beta > ((1 + sqrt 5)/2)^2 for (16)) a margin of a few
rounding errors is taken and said.  Messages name the parameter and the range.
"""

import math

import pytest

from wmr_cosim.core.disturbance import DisturbanceProfile
from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.eso_tuning import eso_tuning, quasi_continuous_pi
from wmr_cosim.core.fuzzy import FuzzyBlockParameters
from wmr_cosim.core.pifc import PIFCParameters
from wmr_cosim.core.planner import PlannerParameters
from wmr_cosim.core.plant import PlantParameters
from wmr_cosim.core.reference_filter import GOLDEN_RATIO_SQUARED, reference_filter_16
from wmr_cosim.design.fig5 import beta_grid, require_band
from wmr_cosim.design.sensitivity import NominalLoop, sensitivity_response

TINY = math.ulp(0.0)  # the smallest positive float
below, above = (lambda x: math.nextafter(x, -math.inf)), (lambda x: math.nextafter(x, math.inf))  # noqa: E731


def planner(**kw):
    return PlannerParameters(**kw)


def fuzzy(m=0.5, n=1.0, p=1.5, B_e=0.3, B_de=0.01, B_du=0.004):
    return FuzzyBlockParameters(B_e, B_de, B_du, m, n, p)


# (what, build(value), allowed, refused, message of the refusal)
BOUNDS = [
    *[(f"planner {k} > 0", lambda v, k=k: planner(**{k: v}), TINY, 0.0, rf"^{k} = 0 is not allowed: it must be > 0")
      for k in ("speed", "eps_x", "eps_y", "h", "max_tracking_error")],
    ("planner q_goal < 0", lambda v: planner(q_goal=v), -TINY, 0.0, r"^q_goal = 0 is not allowed: it must be < 0"),
    ("obstacle q > 0", lambda v: planner(obstacles=((1.0, 2.0, v),)), TINY, 0.0, r"^obs1_q = 0 is not allowed"),
    # an obstacle at least 1e-6 m from the start: (0, 0) and (d, 0) are exactly d apart
    ("obstacle 1e-6 m from the start", lambda d: planner(x_start=0.0, y_start=0.0, obstacles=((d, 0.0, 0.1),)),
     1e-6, below(1e-6), r"^obs1_x, obs1_y = .* it is on the start"),
    ("planner increment 0 or 1", lambda v: planner(increment=v), 1, 2, r"^increment = 2 is not allowed"),
    ("planner increment 0 or 1 (below)", lambda v: planner(increment=v), 0, -1, r"^increment = -1 is not allowed"),
    ("fuzzy m > 0", lambda v: fuzzy(m=v), TINY, 0.0, "0 < m < n < p < 2"),
    ("fuzzy m < n", lambda v: fuzzy(m=v), below(1.0), 1.0, "0 < m < n < p < 2"),
    ("fuzzy n < p", lambda v: fuzzy(n=v), below(1.5), 1.5, "0 < m < n < p < 2"),
    ("fuzzy p < 2", lambda v: fuzzy(p=v), below(2.0), 2.0, "0 < m < n < p < 2"),
    *[(f"fuzzy {k} > 0", lambda v, k=k: fuzzy(**{k: v}), TINY, 0.0, rf"^{k} = 0 is not allowed")
      for k in ("B_e", "B_de", "B_du")],
    ("ESO beta > 1", lambda v: eso_tuning(v, 1.0, 1.0), above(1.0), 1.0, r"^beta = 1 is not allowed"),
    ("ESO T_sigma > 0", lambda v: eso_tuning(4.0, v, 1.0), 1e-100, 0.0, r"^T_sigma = 0 is not allowed"),
    ("ESO k_p > 0", lambda v: eso_tuning(4.0, 1.0, v), 1e-100, 0.0, r"^k_p = 0 is not allowed"),
    # T_c = 4 s: h < 2 T_c = 8 s (step 5), and h > 0
    ("quasi-continuous h < 2 T_c", lambda h: quasi_continuous_pi(0.125, 4.0, h), below(8.0), 8.0,
     r"^h = 8 s is not allowed: it must be < 2 T_c = 8 s"),
    ("quasi-continuous h > 0", lambda h: quasi_continuous_pi(0.125, 4.0, h), TINY, 0.0, r"^h = 0 is not allowed"),
    # beta - sqrt(beta) - 1 > 0 is computed with a rounding error of ~4e-16: 1e-14 either side is decided
    ("filter (16) beta > 2.618", lambda b: reference_filter_16(b, 1.0), GOLDEN_RATIO_SQUARED + 1e-14,
     GOLDEN_RATIO_SQUARED - 1e-14, r"reference filter \(16\): it needs beta > 2\.6180"),
    ("PI-FC mode 0 or 1", lambda v: PIFCParameters(mode=v), 1, 2, r"^mode = 2 is not allowed"),
    ("PI-FC ref_filter 0..2", lambda v: PIFCParameters(ref_filter=v), 2, 3, r"^ref_filter = 3 is not allowed"),
    ("PI-FC ref_filter 0..2 (below)", lambda v: PIFCParameters(ref_filter=v), 0, -1, r"^ref_filter = -1 is not"),
    ("plant T_sigma1 > 0", lambda v: PlantParameters(T_sigma1=v), TINY, 0.0, r"^T_sigma1 = 0 is not allowed"),
    ("plant T_sigma2 > 0", lambda v: PlantParameters(T_sigma2=v), TINY, 0.0, r"^T_sigma2 = 0 is not allowed"),
    ("plant k_p1 finite", lambda v: PlantParameters(k_p1=v), 1.7e308, math.inf, r"^k_p1 = inf is not allowed"),
    ("disturbance times do not decrease", lambda t: DisturbanceProfile(1.0, (1.0, t), (1.0, -1.0)), 1.0,
     below(1.0), "must not decrease"),
    ("design beta > 1", lambda b: NominalLoop(beta=b), above(1.0), 1.0, r"^beta = 1 is not allowed: it must satisfy"),
    ("design beta < 20", lambda b: NominalLoop(beta=b), below(20.0), 20.0,
     r"^beta = 20 is not allowed: .*1 < beta < 20"),
    ("diagram beta_max <= 20", lambda b: beta_grid(beta_max=b, points=2), 20.0, above(20.0),
     r"^beta_max = 20\.0000000000000\d* is not allowed: .*1 < beta_max <= 20"),
    # near 1 the step response is too slow to resolve: the least beta_min is 1.0064 at the default band
    ("diagram beta_min > 1", lambda b: beta_grid(beta_min=b, points=2), 1.0064, 1.0, r"^beta_min = 1 is not"),
    ("diagram beta_min < beta_max", lambda b: beta_grid(beta_min=b, beta_max=3.0, points=2), below(3.0), 3.0,
     r"^beta_min = 3 is not allowed: it must be < beta_max = 3"),
    ("diagram points >= 2", lambda n: beta_grid(points=n), 2, 1, r"^points = 1 is not allowed: it must be in 2..10000"),
    ("diagram points <= 10000", lambda n: beta_grid(points=n), 10000, 10001, r"^points = 10001 is not allowed"),
    ("band >= 1e-6", require_band, 1e-6, below(1e-6), r"^band = 9\.99999999999\d*e-07 is not allowed: .*1e-06 <= band < 1"),
    ("band < 1", require_band, below(1.0), 1.0, r"^band = 1 is not allowed"),
    # k_p0 (1 + delta) must stay >= 1e-12: delta >= -1 + 1e-12
    ("sensitivity delta > -1", lambda d: sensitivity_response(NominalLoop(), "k_p", points=11, delta=d),
     -0.999999999999, -1.0, r"^delta = -1 is not allowed: it must be from -0.999999999999 to"),
    ("sensitivity points >= 2", lambda n: sensitivity_response(NominalLoop(), "k_p", points=n), 2, 1,
     r"^points = 1 is not allowed"),
    # the least stop time is 1e-6 T_c = 4e-6 s for beta = 4, T_sigma = 1 s
    ("sensitivity stop_time > 0", lambda t: sensitivity_response(NominalLoop(), "k_p", stop_time=t, points=11), 4e-6,
     0.0, r"^stop_time = 0 is not allowed"),
]


@pytest.mark.parametrize("what, build, allowed, refused, message", BOUNDS, ids=[b[0] for b in BOUNDS])
def test_bound_on_both_sides(what, build, allowed, refused, message):
    build(allowed)  # the last value inside: accepted
    with pytest.raises(ParameterError, match=message):
        build(refused)


def test_a_switching_time_on_both_sides():
    """s(t - t_j) of (20) is 1 from t_j on (a relative 1e-9 absorbs the round-off of accumulated time)."""
    d = DisturbanceProfile(0.006)
    for t_j, level in ((110.0, 0.006), (220.0, 0.0), (440.0, -0.006)):
        tolerance = 1e-9 * t_j
        assert d(t_j) == pytest.approx(level, abs=1e-18)
        assert d(t_j - 0.5 * tolerance) == pytest.approx(level, abs=1e-18)
        assert d(t_j - 2.0 * tolerance) != pytest.approx(level, abs=1e-18)
