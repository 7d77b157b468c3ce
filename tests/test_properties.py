"""Property tests of the core math (hypothesis): bounds, symmetries, invariances and closed forms
that hold for every admissible input, not only for the paper's values.

Each property says in its docstring which slips in the code it catches; those marked "tried"
were put into the code by hand, one at a time, and the property failed on each.  The settings are derandomized and
keep no example database, so a run in CI sees the same examples as a run here.
"""

import math

import numpy as np
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from wmr_cosim.core.fuzzy import FuzzyBlock, FuzzyBlockParameters
from wmr_cosim.core.pifc import MODE_LINEAR, PIFCParameters, PIFuzzyController
from wmr_cosim.core.plant import PlantParameters, PlantState, WheeledMobileRobot
from wmr_cosim.core.potential_field import Source, field, field_direction, potential
from wmr_cosim.core.reference_filter import (GOLDEN_RATIO_SQUARED, REF_FILTER_15, REF_FILTER_16,
                                             discrete_reference_filter, reference_filter_tf)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)

EPS = np.finfo(float).eps
# beta above which the step response of filter (16) is monotone: y'(0+) of (16) has the sign of
# r^3 - r^2 - 3 r - 1 = (r + 1)(r^2 - 2 r - 1), r = sqrt(beta), so beta >= (1 + sqrt 2)^2.
BETA_MONOTONE_16 = 3.0 + 2.0 * math.sqrt(2.0)


def finite(lo, hi):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


def positive(lo, hi):
    """Floats in [lo, hi], spread over the orders of magnitude between them."""
    return finite(math.log(lo), math.log(hi)).map(math.exp)


# --- fuzzy block (Table I) ------------------------------------------------------------------

singleton_positions = (st.lists(finite(1e-3, 1.999), min_size=3, max_size=3, unique=True)
                       .map(sorted).filter(lambda v: v[0] < v[1] < v[2]))
fuzzy_blocks = st.builds(lambda B_e, B_de, B_du, mnp: FuzzyBlockParameters(B_e, B_de, B_du, *mnp),
                         positive(1e-6, 1e6), positive(1e-6, 1e6), positive(1e-6, 1e6), singleton_positions)
any_finite = st.floats(allow_nan=False, allow_infinity=False)  # 1e308 and subnormals included
# Times B: the rules' region, where MAX-MIN and the centroid matter.  Every example also sweeps
# this grid of it (hypothesis' floats cluster at 0 and at the ends of a range, and the regions
# where a slip shows can be a few per cent of the plane).
RULE_GRID = [(i / 12.0 + 1e-3, j / 12.0 - 2e-3) for i in range(-15, 16) for j in range(-15, 16)]


def _fuzzy_points(params, e, de, e_units, de_units):
    yield e, de
    for a, b in [(e_units, de_units)] + RULE_GRID:
        yield a * params.B_e, b * params.B_de


@PROPERTY
@given(fuzzy_blocks, any_finite, any_finite, finite(-1.25, 1.25), finite(-1.25, 1.25))
def test_fuzzy_output_is_bounded_by_the_outer_singletons(params, e, de, e_units, de_units):
    """|FC(e, de)| <= p B_du for any finite input: centre of gravity of singletons in [-p B_du, p B_du].

    Catches the centre of gravity without its division by the sum of the strengths (tried:
    ``return num`` fails, e.g. at e = 0.75 B_e, de = 0.25 B_de, where PS, PM and PB fire at 0.5
    each and 0.5 (m + n + p) > p when m + n > p)."""
    fc = FuzzyBlock(params)
    bound = params.p * params.B_du * (1.0 + 8 * EPS)
    for a, b in _fuzzy_points(params, e, de, e_units, de_units):
        du = fc(a, b)
        assert math.isfinite(du) and abs(du) <= bound, (a, b, du)


@PROPERTY
@given(fuzzy_blocks, any_finite, any_finite, finite(-1.25, 1.25), finite(-1.25, 1.25))
def test_fuzzy_output_is_odd(params, e, de, e_units, de_units):
    """FC(-e, -de) = -FC(e, de): Table I is antisymmetric and the terms are symmetric about 0.

    Catches any entry of Table I changed alone (tried: the first entry of the NB row, NB -> NM,
    fails), and singletons placed asymmetrically.  Rounding of e / B + 2 differs between e and
    -e, so the two agree to a few ulps of p B_du, not bit for bit."""
    fc = FuzzyBlock(params)
    for a, b in _fuzzy_points(params, e, de, e_units, de_units):
        assert abs(fc(a, b) + fc(-a, -b)) <= 1e-12 * params.p * params.B_du, (a, b)


# --- PI-FC in linear mode, (17), (18) -------------------------------------------------------

@PROPERTY
@given(beta=finite(1.01, 19.9), T_sigma=positive(1e-3, 1e3), k_p=positive(1e-3, 1e3),
       h_over_Tc=finite(1e-3, 1.99), samples=st.lists(st.tuples(finite(-1e3, 1e3), finite(-1e3, 1e3)),
                                                      min_size=1, max_size=40))
def test_linear_pifc_is_the_closed_form_digital_pi(beta, T_sigma, k_p, h_over_Tc, samples):
    """u_k = K_P e_k + K_I sum_{j<=k} e_j (the sum of (17) from rest), with K_P, K_I of (12), (18)
    written out here, for any sequence of references and outputs (no reference filter).

    Catches a slip in (18) (tried: lambda = 2h / (2 T_c + h) fails) or in the increment (tried:
    the previous error not kept, so de_k = e_k, fails)."""
    T_c = beta * T_sigma
    h = h_over_Tc * T_c
    k_c = 1.0 / (beta**1.5 * T_sigma**2 * k_p)  # (12)
    K_P, K_I = k_c * T_c * (1.0 - h / (2.0 * T_c)), k_c * h  # (18)
    pifc = PIFuzzyController(PIFCParameters(beta, T_sigma, k_p, h, B_e=1.0, mode=MODE_LINEAR, ref_filter=0))
    e_sum = e_abs_sum = de_abs_sum = e_prev = 0.0
    for r, y in samples:
        u = pifc.step(r, y)
        e = r - y
        e_sum += e
        e_abs_sum += abs(e)
        de_abs_sum += abs(e - e_prev)
        e_prev = e
        # rounding grows with the increments summed, K_P |de_j| + K_I |e_j| per sample
        assert abs(u - (K_P * e + K_I * e_sum)) <= 1e-12 * (K_P * de_abs_sum + K_I * e_abs_sum) + 1e-300


# --- potential field (8), (9) ---------------------------------------------------------------

coordinate = finite(-20.0, 20.0)
# |q| from 1e-3 to 10 or 0: subnormal strengths (|q| ~ 1e-310) leave the field too few bits for a unit vector
strength = st.one_of(st.just(0.0), st.builds(math.copysign, positive(1e-3, 10.0), st.sampled_from((1.0, -1.0))))
sources = st.lists(st.builds(Source, coordinate, coordinate, strength), min_size=1, max_size=6)
MIN_DISTANCE = 1e-3


@st.composite
def scenes(draw):
    """Sources and a point, as often near a source (1e-3 to 30 m from the first) as anywhere."""
    srcs = draw(sources)
    distance, angle = draw(positive(MIN_DISTANCE, 30.0)), draw(finite(-math.pi, math.pi))
    x, y = srcs[0].x + distance * math.cos(angle), srcs[0].y + distance * math.sin(angle)
    return srcs, x, y


def _distances(srcs, x, y):
    return [math.hypot(x - s.x, y - s.y) for s in srcs]


@PROPERTY
@given(scenes())
def test_field_is_finite_away_from_its_sources(scene):
    """At distance >= 1e-3 m from every source, potential (8) and field (9) are finite and
    |rho| <= sum |q_i| / d_i (the triangle inequality on (9), each term of size |q| / d).

    Catches a wrong power of the distance in (9) (tried: q (p - c) / |p - c|^3, which exceeds
    the bound within 1 m of a source, fails)."""
    srcs, x, y = scene
    d = _distances(srcs, x, y)
    assume(min(d) >= MIN_DISTANCE)
    rx, ry = field(srcs, x, y)
    assert math.isfinite(rx) and math.isfinite(ry) and math.isfinite(potential(srcs, x, y))
    assert math.hypot(rx, ry) <= sum(abs(s.q) / di for s, di in zip(srcs, d)) * (1.0 + 1e-12)


@PROPERTY
@given(scenes(), positive(1e-3, 1e3))
def test_field_direction_does_not_depend_on_the_scale_of_the_strengths(scene, factor):
    """Scaling every q by the same factor > 0 scales rho (9) and keeps its direction, hence the
    reference path (10).  Away from stagnation points (|rho| not lost in the cancellation of the
    terms) the unit vectors agree to rounding.

    Catches any term not linear in q, such as a per-source clip of the field near the singular
    point (tried: ``k = max(-1, min(1, q / r^2))`` fails) or a uniform flow added to (9)."""
    srcs, x, y = scene
    d = _distances(srcs, x, y)
    assume(min(d) >= MIN_DISTANCE)
    rx, ry = field(srcs, x, y)
    scale = sum(abs(s.q) / di for s, di in zip(srcs, d))
    assume(math.hypot(rx, ry) > 1e-6 * scale)
    scaled = [Source(s.x, s.y, s.q * factor) for s in srcs]
    ux, uy = field_direction(srcs, x, y)
    vx, vy = field_direction(scaled, x, y)
    assert abs(math.hypot(ux, uy) - 1.0) <= 1e-12 and math.hypot(ux - vx, uy - vy) <= 1e-8


# --- plant (1), (2) -------------------------------------------------------------------------

plant_parameters = st.builds(PlantParameters, finite(-5.0, 5.0), finite(-5.0, 5.0),
                             positive(0.05, 10.0), positive(0.05, 10.0))
plant_states = st.builds(PlantState, finite(-100, 100), finite(-100, 100), finite(-10, 10),
                         finite(-5, 5), finite(-5, 5), finite(-5, 5))
held_inputs = st.tuples(finite(-5, 5), finite(-5, 5), finite(-1, 1), finite(-1, 1))


def _speed_bound(params, state, inputs, dt):
    """A bound on |v| and |theta'| over the step, for tolerances: v(s) = v0 + U s + (a0 - U) T (1 - e^{-s/T})."""
    u1, u2, d1, d2 = inputs
    U1, U2 = params.k_p1 * (u1 + d1), params.k_p2 * (u2 + d2)
    v = abs(state.v) + abs(U1) * dt + abs(state.a_v - U1) * params.T_sigma1
    return v, abs(U1) + abs(state.a_v), abs(state.theta) + abs(U2) * dt + abs(state.omega - U2) * params.T_sigma2, \
        abs(U2) + abs(state.omega)


@PROPERTY
@given(plant_parameters, plant_states, held_inputs, positive(0.01, 20.0), st.integers(2, 12))
def test_plant_step_equals_n_steps_of_a_nth(params, state, inputs, dt, n):
    """One step of dt and n steps of dt / n with the inputs held give the same state.

    Tolerance: v, a_v, theta, omega are closed forms of the linear part, exact up to rounding
    (1e-12 of their size).  x and y are composite Gauss-Legendre sums on sub-intervals of at
    most 0.25 / rate; the module bounds their relative error by 1e-12, and rounding over the
    at most a few thousand nodes adds ~1e-13, so both runs are within 1e-10 of the path length
    (|v| max times dt) of the exact x, y.  Catches a quadrature that does not resolve the
    step (tried: the nodes of every sub-interval put at its midpoint, ``s = s0 + 0.5 * length``,
    is off by ~1e-3 of the path), or a linear part that is not exact (e.g. Euler)."""
    long = WheeledMobileRobot(params, state).advance(*inputs, dt)
    robot = WheeledMobileRobot(params, state)
    for _ in range(n):
        short = robot.advance(*inputs, dt / n)
    v_max, a_max, theta_max, omega_max = _speed_bound(params, state, inputs, dt)
    path = v_max * dt
    tolerance = {"x": 1e-10 * (path + abs(state.x)), "y": 1e-10 * (path + abs(state.y)),
                 "theta": 1e-12 * n * theta_max, "v": 1e-12 * n * v_max,
                 "a_v": 1e-12 * n * a_max, "omega": 1e-12 * n * omega_max}
    for name in PlantState._fields:
        assert abs(getattr(long, name) - getattr(short, name)) <= tolerance[name] + 1e-300, name


def _lag_integrator_exact(y0, rate0, gain_times_input, T, t):
    """y, y' of k/(s (1 + T s)) under a held input, from the state-space form's matrix exponential."""
    M = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / T, gain_times_input / T], [0.0, 0.0, 0.0]])
    y, rate, _ = scipy.linalg.expm(M * t) @ np.array([y0, rate0, 1.0])
    return y, rate


@PROPERTY
@given(plant_parameters, plant_states, held_inputs, positive(1e-3, 50.0))
def test_plant_speed_and_heading_are_the_transfer_function_of_eq_2(params, state, inputs, dt):
    """v, a_v (input u1 + d1) and theta, omega (input u2 + d2) after a held-input step are the
    responses of k_p / (s (1 + T s)) (2) from their initial values, computed here by expm.

    Catches a slip in the closed form (tried: the sign of the (rate0 - forcing) T term in
    ``lag_integrator_response`` flipped fails) or the disturbance not added to the control signal."""
    u1, u2, d1, d2 = inputs
    s = WheeledMobileRobot(params, state).advance(*inputs, dt)
    v_max, a_max, theta_max, omega_max = _speed_bound(params, state, inputs, dt)
    for (y, rate), (y0, rate0, k, u, T), (y_size, rate_size) in (
        ((s.v, s.a_v), (state.v, state.a_v, params.k_p1, u1 + d1, params.T_sigma1), (v_max, a_max)),
        ((s.theta, s.omega), (state.theta, state.omega, params.k_p2, u2 + d2, params.T_sigma2),
         (theta_max, omega_max)),
    ):
        y_exact, rate_exact = _lag_integrator_exact(y0, rate0, k * u, T, dt)
        # scipy.linalg.expm of a matrix of norm up to dt / T = 1e3 keeps ~1e-13 of the result's size
        assert abs(y - y_exact) <= 1e-10 * y_size + 1e-300
        assert abs(rate - rate_exact) <= 1e-10 * rate_size + 1e-300


# --- reference filters (15), (16) -----------------------------------------------------------

def _time_constants(kind, beta, T_sigma):
    tau1 = beta * T_sigma
    return (tau1,) if kind == REF_FILTER_15 else (tau1, (beta - math.sqrt(beta) - 1.0) * T_sigma)


filter_cases = st.one_of(
    st.tuples(st.just(REF_FILTER_15), finite(1.01, 20.0)),
    st.tuples(st.just(REF_FILTER_16), finite(GOLDEN_RATIO_SQUARED + 0.01, 20.0)),
)


@PROPERTY
@given(filter_cases, positive(1e-2, 1e2), finite(0.1, 1.5), finite(-10, 10), finite(-10, 10), finite(-10, 10))
def test_reference_filters_have_unit_dc_gain(case, T_sigma, h_over_T, r, x1, x2):
    """H_RF(0) = 1 for (15) and (16), continuous, and the sampled filter settles on a held
    reference r from any state, after enough samples for its slowest lag to decay by e^-35.

    Catches a sampled lag whose input gain is not 1 - a (e.g. forward Euler, h / tau, tried:
    fails at once) and a wrong constant term in (15), (16)."""
    kind, beta = case
    num, den = reference_filter_tf(kind, beta, T_sigma)
    assert num[-1] / den[-1] == 1.0  # s = 0 in descending powers
    h = h_over_T * T_sigma
    f = discrete_reference_filter(kind, beta, T_sigma, h)
    f.set_state((x1, x2)[:len(f.gains)])
    slowest = max(_time_constants(kind, beta, T_sigma))
    for _ in range(math.ceil(35.0 * slowest / h)):
        out = f(r)
    assert abs(out - r) <= 1e-12 * (1.0 + abs(f.feedthrough) + sum(map(abs, f.gains))) * (abs(r) + abs(x1) + abs(x2))


def _sampled_step(kind, beta, T_sigma, h, steps):
    f = discrete_reference_filter(kind, beta, T_sigma, h)
    return np.array([f(0.0)] + [f(1.0) for _ in range(steps)])


@PROPERTY
@given(filter_cases, positive(1e-2, 1e2), finite(0.05, 1.0))
def test_reference_filter_step_response_is_monotone_where_the_theory_says(case, T_sigma, h_over_T):
    """(15), a first-order lag, always rises monotonically to 1.  (16) does exactly when
    beta >= 3 + 2 sqrt 2 = 5.83: its response y = 1 - c1 e^{-t/tau1} - c2 e^{-t/tau2} starts at
    D = 1 / (beta - sqrt(beta) - 1) and ends rising (c1 > 0, tau1 > tau2), and y'(0+) =
    (b1 - D (tau1 + tau2)) / (tau1 tau2) is >= 0 exactly from there (BETA_MONOTONE_16); below
    (with margin, 5.5) it first moves down, which the samples (h <= T_sigma) see.

    Catches partial fractions of (16) that are wrong but keep D + c1 + c2 = 1 (tried: D =
    b2 / (tau1 + tau2) makes the response non-monotone at large beta)."""
    kind, beta = case
    h = h_over_T * T_sigma
    y = _sampled_step(kind, beta, T_sigma, h, math.ceil(10.0 * beta * T_sigma / h))
    rises = np.diff(y)
    if kind == REF_FILTER_15 or beta >= BETA_MONOTONE_16:
        assert rises.min() >= -1e-13 and y.max() <= 1.0 + 1e-12
    elif beta <= 5.5:
        assert rises.min() < -1e-6


def test_hypothesis_is_loaded_as_installed_not_rewritten_by_pytest():
    """conftest.pytest_configure: pytest compiled hypothesis's modules anew in every worker (0.5 s each)."""
    import hypothesis.core
    from _pytest.assertion.rewrite import AssertionRewritingHook

    assert not isinstance(hypothesis.core.__spec__.loader, AssertionRewritingHook)
    assert not isinstance(st.__spec__.loader, AssertionRewritingHook)
