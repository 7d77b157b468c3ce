"""Tests written against mutants of wmr_cosim/core that the rest of the suite let live (docs/mutation.md).

Each test checks public behaviour against a closed form, a value worked out by hand from the
paper's equations, or the message the project promises; none takes its expected value from the
code under test.
"""

import math

import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.eso_tuning import eso_tuning, modal_equivalence, pifc_tuning, quasi_continuous_pi
from wmr_cosim.core.plant import PlantParameters, plant_derivatives
from wmr_cosim.core.reference_filter import (GOLDEN_RATIO_SQUARED, discrete_reference_filter,
                                             reference_filter_16)


def test_plant_derivatives_are_the_right_hand_side_of_1():
    # x' = v cos(theta), y' = v sin(theta), theta' = omega, v' = a_v,
    # T1 a_v' = k_p1 (u1 + d1) - a_v, T2 omega' = k_p2 (u2 + d2) - omega; every factor distinct.
    params = PlantParameters(k_p1=3.0, k_p2=5.0, T_sigma1=2.0, T_sigma2=4.0)
    state = (1.0, 2.0, math.pi / 6, 0.5, 0.25, 0.75)
    d = plant_derivatives(state, 2.0, 3.0, 0.5, 1.5, params)
    assert d == pytest.approx((0.5 * math.sqrt(3) / 2, 0.25, 0.75, 0.25,
                               (3.0 * 2.5 - 0.25) / 2.0, (5.0 * 4.5 - 0.75) / 4.0), rel=1e-15)


# --- reference filter (16) ---------------------------------------------------------------------

def test_filter_16_is_refused_where_its_second_time_constant_is_exactly_zero():
    # beta = phi^2 is the double where beta - sqrt(beta) - 1 evaluates to 0.0: (16) degenerates to a
    # zero time constant, which is refused like the negative ones below it.
    assert GOLDEN_RATIO_SQUARED - math.sqrt(GOLDEN_RATIO_SQUARED) - 1.0 == 0.0
    with pytest.raises(ParameterError, match=r"not allowed with reference filter \(16\)"):
        reference_filter_16(GOLDEN_RATIO_SQUARED, 1.0)


def test_filter_16_names_beta_and_t_sigma_when_it_refuses_them():
    with pytest.raises(ParameterError) as e:
        reference_filter_16(1.0, 1.0)
    assert str(e.value) == "beta = 1 is not allowed: it must be > 1"
    with pytest.raises(ParameterError) as e:
        reference_filter_16(4.0, 0.0)
    assert str(e.value) == "T_sigma = 0 is not allowed: it must be > 0"
    # Between 1 and phi^2 beta passes the general bound and is refused for (16) alone.
    with pytest.raises(ParameterError, match=r"beta = 1.5 is not allowed with reference filter \(16\)"):
        reference_filter_16(1.5, 1.0)


@pytest.mark.parametrize("kind, lags", [(1, 1), (2, 2)])
def test_filter_memory_is_none_before_the_first_sample_and_restores_to_it(kind, lags):
    f = discrete_reference_filter(kind, 4.0, 1.0, 0.1)
    assert f.get_state() is None
    f(2.0)
    f(3.0)
    assert len(f.get_state()) == lags
    f.set_state(None)  # back to "before the first sample": the state starts at the next one
    assert f.get_state() is None
    assert f(0.37) == pytest.approx(0.37, rel=1e-15)


def test_filter_memory_of_the_wrong_length_is_refused_by_count():
    f = discrete_reference_filter(2, 4.0, 1.0, 0.1)
    with pytest.raises(ValueError) as e:
        f.set_state((1.0,))
    assert str(e.value) == "the filter has 2 lag states, the state gives 1"


# --- state of the plant and of the outer loop, as the FMUs save and restore it ------------------

def test_plant_state_round_trips_and_a_restored_robot_continues_like_the_original():
    from wmr_cosim.core.plant import PlantState, WheeledMobileRobot

    params = PlantParameters(k_p1=1.0, k_p2=1.0, T_sigma1=1.0, T_sigma2=1.0)
    robot = WheeledMobileRobot(params, PlantState(10.0, 1.0, 2.0, 0.0, 0.0, 0.0))
    robot.advance(0.3, -0.2, 0.01, 0.02, 1.0)
    saved = robot.get_state()
    assert saved == tuple(robot.state) and type(saved) is tuple
    later = robot.advance(0.1, 0.1, 0.0, 0.0, 0.5)
    other = WheeledMobileRobot(params, PlantState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    other.set_state(list(saved))
    assert other.get_state() == saved
    assert other.advance(0.1, 0.1, 0.0, 0.0, 0.5) == later  # bit for bit: the same arithmetic


def test_plant_state_of_the_wrong_length_is_refused_naming_the_six_values():
    from wmr_cosim.core.plant import PlantState, WheeledMobileRobot

    robot = WheeledMobileRobot(PlantParameters(), PlantState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError) as e:
        robot.set_state((1.0, 2.0, 3.0, 4.0, 5.0))
    assert str(e.value) == "the plant state has 6 values (x, y, theta, v, a_v, omega), the state gives 5"
    assert robot.get_state() == (0.0,) * 6


def _outer_loop_run(loop, poses, t0=0.0):
    return [loop.step(t0 + 0.1 * i, *pose) for i, pose in enumerate(poses)]


def test_outer_loop_state_restores_the_sample_index_and_outputs():
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    params = PlannerParameters()
    poses = [(10.0 - 0.001 * i, 1.0 + 0.002 * i, 2.0) for i in range(40)]
    loop = OuterLoop(params)
    loop.initialize(10.0, 1.0, 2.0)
    _outer_loop_run(loop, poses[:25])
    saved = loop.get_state()
    assert saved[0] == 25
    expected = _outer_loop_run(loop, poses[25:], 2.5)
    other = OuterLoop(params)
    other.set_state(saved)
    assert other.get_state() == saved
    assert _outer_loop_run(other, poses[25:], 2.5) == expected


@pytest.mark.parametrize("k", [-1, 2.0, "3", True])
def test_outer_loop_state_refuses_a_sample_index_that_is_no_whole_number(k):
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    loop = OuterLoop(PlannerParameters())
    before = loop.get_state()
    if k is True:  # bool is an int: True is sample 1, which is allowed
        loop.set_state((k, 10.0, 1.0, 0.0, 2.0, 0.0, 0.0))
        assert loop.get_state()[0] == 1
        return
    with pytest.raises(ValueError) as e:
        loop.set_state((k, 10.0, 1.0, 0.0, 2.0, 0.0, 0.0))
    assert str(e.value) == f"sample index k = {k!r} is not allowed: it must be a whole number >= 0"
    assert loop.get_state() == before


def test_outer_loop_state_accepts_sample_zero():
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    loop = OuterLoop(PlannerParameters())
    loop.set_state((0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    assert loop.get_state() == (0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


# --- unit step of (20) -------------------------------------------------------------------------

@pytest.mark.parametrize("t_switch, below, inside", [
    (110.0, 2e-7, 0.5e-7),    # tolerance 1e-9 * 110 = 1.1e-7 s
    (-110.0, 2e-7, 0.5e-7),   # |t_j| sets the scale on both sides of 0
    (0.5, 2e-9, 0.5e-9),      # below 1 s the tolerance is 1e-9 s
])
def test_unit_step_switches_within_its_tolerance_and_not_before(t_switch, below, inside):
    from wmr_cosim.core.disturbance import unit_step

    assert unit_step(t_switch, t_switch) == 1.0
    assert unit_step(t_switch + 1.0, t_switch) == 1.0
    assert unit_step(t_switch - inside, t_switch) == 1.0
    assert unit_step(t_switch - below, t_switch) == 0.0
    assert unit_step(t_switch - 1.0, t_switch) == 0.0


def test_unit_step_is_one_exactly_at_its_threshold():
    from wmr_cosim.core.disturbance import unit_step

    threshold = 110.0 - 1e-9 * 110.0  # t >= t_j - tol, tol = 1e-9 max(1 s, |t_j|)
    assert unit_step(threshold, 110.0) == 1.0


# --- the paper case as data --------------------------------------------------------------------

def test_initial_heading_uses_the_goal_it_is_given():
    from wmr_cosim.core.paper_case import initial_heading
    from wmr_cosim.core.potential_field import Source

    # One attracting source: the field (9) q (p - c) / |p - c|^2 points from the start at the goal.
    assert initial_heading(start=(0.0, 0.0), obstacles=(), goal=Source(3.0, 4.0, -1.0)) == \
        pytest.approx(math.atan2(4.0, 3.0), abs=1e-15)
    # The goal of the paper, (1, 11) from the start (10, 1), with no obstacles: up and to the left.
    assert initial_heading(obstacles=()) == pytest.approx(math.atan2(10.0, -9.0), abs=1e-15)


# --- parameter checks (errors.py) --------------------------------------------------------------

def test_integer_range_accepts_both_ends_and_whole_floats():
    from wmr_cosim.core.errors import require_integer_range

    assert require_integer_range("n", 0, 0, 3) == 0
    assert require_integer_range("n", 3, 0, 3) == 3
    value = require_integer_range("n", 2.0, 0, 3)
    assert value == 2 and type(value) is int


@pytest.mark.parametrize("value, message", [
    (2.5, "n = 2.5 is not allowed: it must be an integer in 0..3"),
    (-1, "n = -1 is not allowed: it must be in 0..3"),
    (4, "n = 4 is not allowed: it must be in 0..3"),
    (4.0, "n = 4 is not allowed: it must be in 0..3"),
])
def test_integer_range_refuses_with_one_line_naming_the_range(value, message):
    from wmr_cosim.core.errors import require_integer_range

    with pytest.raises(ParameterError) as e:
        require_integer_range("n", value, 0, 3)
    assert str(e.value) == message


def test_disturbance_profile_holds_its_values_as_floats():
    from wmr_cosim.core.disturbance import DisturbanceProfile

    profile = DisturbanceProfile(delta=2, times=[1, 3], weights=[1, -2])
    assert type(profile.delta) is float and profile.delta == 2.0
    assert profile.times == (1.0, 3.0) and all(type(t) is float for t in profile.times)
    assert profile.weights == (1.0, -2.0) and all(type(w) is float for w in profile.weights)
    assert (profile(0.0), profile(1.0), profile(3.0)) == (0.0, 2.0, -2.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(delta=math.nan), "delta = nan is not allowed: it must be a finite number"),
    (dict(times=(1.0, math.nan), weights=(1.0, 1.0)), "t_2 = nan is not allowed: it must be a finite number"),
    (dict(times=(math.inf,), weights=(1.0,)), "t_1 = inf is not allowed: it must be a finite number"),
    (dict(times=(1.0, 2.0), weights=(1.0, -math.inf)), "w_2 = -inf is not allowed: it must be a finite number"),
    (dict(times=(1.0,), weights=(math.nan,)), "w_1 = nan is not allowed: it must be a finite number"),
])
def test_disturbance_profile_names_the_value_it_refuses(kwargs, message):
    from wmr_cosim.core.disturbance import DisturbanceProfile

    with pytest.raises(ParameterError) as e:
        DisturbanceProfile(**kwargs)
    assert str(e.value) == message


# --- the loop of Fig. 3 in one process ---------------------------------------------------------

def test_closed_loop_counts_its_steps_from_the_start_time():
    from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop

    times, signals = simulate_closed_loop(paper_case_setup(), stop_time=100.5, step=0.1, start_time=100.0)
    assert times == pytest.approx([100.0 + 0.1 * k for k in range(6)], abs=1e-12)
    assert all(len(column) == 6 for column in signals.values())


def test_closed_loop_names_an_unknown_algorithm():
    from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop

    with pytest.raises(ValueError) as e:
        simulate_closed_loop(paper_case_setup(), 1.0, 0.1, algorithm="newton")
    assert str(e.value) == "unknown algorithm 'newton'"


def test_disturbance_switching_tolerance_below_one_second_is_1e_9_s():
    from wmr_cosim.core.disturbance import DisturbanceProfile

    profile = DisturbanceProfile(delta=1.0, times=(0.5,), weights=(1.0,))
    assert profile(0.5 - 0.5e-9) == 1.0  # within 1e-9 * max(1 s, 0.5 s) = 1e-9 s
    assert profile(0.5 - 1.5e-9) == 0.0  # beyond it


# --- the plant's sub-intervals follow its fastest time constant --------------------------------

@pytest.mark.parametrize("T1, T2, omega0, u2, dt", [(0.01, 1.0, -0.5, 0.7, 1.0), (1.0, 0.01, -0.5, 0.7, 1.0),
                                                    (1.0, 1.0, 12.0, 0.7, 1.0), (1.0, 1.0, 0.0, 12.0, 4.0)])
def test_one_long_step_resolves_a_fast_lag_or_a_fast_turn(T1, T2, omega0, u2, dt):
    # A lag 100 times faster than the step, started off its equilibrium, or a turn of 12 rad/s
    # decaying with the lag, or one the input drives towards 12 rad/s over 4 s: x, y integrate v cos(theta),
    # v sin(theta) through its fast transient. DOP853 at rtol 1e-12 is the independent reference; the
    # quadrature's error on resolved sub-intervals is ~1e-12 relative (plant.py), so 1e-9 is decisive.
    import numpy as np
    from scipy.integrate import solve_ivp

    from wmr_cosim.core.plant import PlantState, WheeledMobileRobot

    params = PlantParameters(k_p1=1.0, k_p2=1.0, T_sigma1=T1, T_sigma2=T2)
    state = PlantState(0.0, 0.0, 0.3, 0.5, 3.0, omega0)
    inputs = (0.4, u2, 0.0, 0.0)
    sol = solve_ivp(lambda t, z: plant_derivatives(z, *inputs, params), (0.0, dt), state,
                    method="DOP853", rtol=1e-12, atol=1e-13)
    s = WheeledMobileRobot(params, state).advance(*inputs, dt)
    np.testing.assert_allclose(s, sol.y[:, -1], rtol=1e-9, atol=1e-10)


# --- every refusal of a parameter object, word for word ----------------------------------------

def _message(build):
    with pytest.raises(ParameterError) as e:
        build()
    return str(e.value)


NAN = math.nan
FINITE = "is not allowed: it must be a finite number"


@pytest.mark.parametrize("kwargs, message", [
    *[(dict([(k, NAN)]), f"{k} = nan {FINITE}") for k in ("x_start", "y_start", "x_goal", "y_goal", "q_goal")],
    (dict(q_goal=0.5), "q_goal = 0.5 is not allowed: it must be < 0 (the goal attracts)"),
    (dict(increment=2), "increment = 2 is not allowed: it must be 0 (x_r,k - x_r,k-1) or 1 (x_r,k+1 - x_r,k)"),
    (dict(x_goal=10.0, y_goal=1.0),
     "x_goal, y_goal = (10, 1) is not allowed: it is on the start (10, 1), where the field (9) is singular and "
     "there is no path to plan; keep them more than 1e-06 m apart"),
    (dict(obstacles=((1.0, 2.0, 0.1), (NAN, 2.0, 0.1))), f"obs2_x = nan {FINITE}"),
    (dict(obstacles=((1.0, math.inf, 0.1),)), f"obs1_y = inf {FINITE}"),
    (dict(obstacles=((1.0, 2.0, -0.1),)), "obs1_q = -0.1 is not allowed: it must be > 0"),
    (dict(obstacles=((10.0, 1.0, 0.1),)),
     "obs1_x, obs1_y = (10, 1) is not allowed: it is on the start (10, 1), where the field (9) is singular; "
     "keep them more than 1e-06 m apart"),
    (dict(obstacles=((5.0, 5.0, 0.1), (1.0, 11.0, 0.1))),
     "obs2_x, obs2_y = (1, 11) is not allowed: it is on the goal (1, 11), where the field (9) is singular; "
     "keep them more than 1e-06 m apart"),
])
def test_planner_parameters_refuse_with_one_exact_line(kwargs, message):
    from wmr_cosim.core.planner import PlannerParameters

    assert _message(lambda: PlannerParameters(**kwargs)) == message


def test_planner_parameters_hold_floats_and_their_obstacles_as_sources():
    from wmr_cosim.core.planner import PlannerParameters
    from wmr_cosim.core.potential_field import Source

    p = PlannerParameters(x_start=1, y_start=2, x_goal=3, y_goal=4, q_goal=-2, speed=1, eps_x=1, eps_y=2, h=1,
                          max_tracking_error=3, obstacles=[(5, 6, 1)])
    values = (p.x_start, p.y_start, p.x_goal, p.y_goal, p.q_goal, p.speed, p.eps_x, p.eps_y, p.h,
              p.max_tracking_error)
    assert values == (1.0, 2.0, 3.0, 4.0, -2.0, 1.0, 1.0, 2.0, 1.0, 3.0)
    assert all(type(v) is float for v in values)
    assert p.obstacles == (Source(5.0, 6.0, 1.0),) and type(p.obstacles[0]) is Source
    assert all(type(v) is float for v in p.obstacles[0])
    assert p.goal == Source(3.0, 4.0, -2.0)
    assert p.sources == (Source(5.0, 6.0, 1.0), Source(3.0, 4.0, -2.0))


@pytest.mark.parametrize("kwargs, message", [
    (dict(B_e=0.0), "B_e = 0 is not allowed: it must be > 0"),
    (dict(B_de=-1.0), "B_de = -1 is not allowed: it must be > 0"),
    (dict(B_du=NAN), f"B_du = nan {FINITE}"),
    (dict(m=1.0, n=0.5), "m, n, p = 1, 0.5, 1.5 are not allowed: they must satisfy 0 < m < n < p < 2"),
    (dict(m=NAN), "m, n, p = nan, 1, 1.5 are not allowed: they must satisfy 0 < m < n < p < 2"),
    (dict(p=math.inf), "m, n, p = 0.5, 1, inf are not allowed: they must satisfy 0 < m < n < p < 2"),
])
def test_fuzzy_block_parameters_refuse_with_one_exact_line(kwargs, message):
    from wmr_cosim.core.fuzzy import FuzzyBlockParameters

    args = dict(B_e=0.3, B_de=0.01, B_du=0.004, m=0.5, n=1.0, p=1.5) | kwargs
    assert _message(lambda: FuzzyBlockParameters(**args)) == message


def test_fuzzy_block_parameters_hold_floats_and_place_the_singletons():
    from wmr_cosim.core.fuzzy import FuzzyBlockParameters

    from fractions import Fraction

    p = FuzzyBlockParameters(B_e=1, B_de=2, B_du=10, m=Fraction(1, 2), n=1, p=Fraction(3, 2))
    assert (p.B_e, p.B_de, p.B_du, p.m, p.n, p.p) == (1.0, 2.0, 10.0, 0.5, 1.0, 1.5)
    assert all(type(v) is float for v in (p.B_e, p.B_de, p.B_du, p.m, p.n, p.p))
    # -p, -n, -m, 0, m, n, p times B_du (Table I's seven output terms)
    assert p.singletons() == (-15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(mode=2), "mode = 2 is not allowed: it must be 0 (fuzzy) or 1 (linear PI)"),
    (dict(ref_filter=3), "ref_filter = 3 is not allowed: it must be 0 (none), 1 (eq. 15) or 2 (eq. 16)"),
    (dict(beta=2.0, ref_filter=2),
     "beta = 2 is not allowed with reference filter (16): it needs beta > 2.6180 so that "
     "(beta - sqrt(beta) - 1) T_sigma > 0"),
    (dict(m=1.3), "m, n, p = 1.3, 1.2, 1.4 are not allowed: they must satisfy 0 < m < n < p < 2"),
])
def test_pifc_parameters_refuse_with_one_exact_line(kwargs, message):
    from wmr_cosim.core.pifc import PIFCParameters

    assert _message(lambda: PIFCParameters(**kwargs)) == message


def test_pifc_parameters_carry_the_tuning_into_the_fuzzy_block():
    from wmr_cosim.core.pifc import PIFCParameters

    # (12), (18), (19) by hand for beta = 9, T_sigma = 2 s, k_p = 0.5, h = 0.5 s, B_e = 0.2:
    # k_c = 1 / (27 * 4 * 0.5) = 1/54, T_c = 18 s, K_P = k_c T_c (1 - h / (2 T_c)) = (1/3)(35.5/36),
    # K_I = k_c h = 1/108, lambda = 2h / (2 T_c - h) = 1/35.5, B_de = lambda B_e, B_du = K_I B_e.
    p = PIFCParameters(beta=9.0, T_sigma=2.0, k_p=0.5, h=0.5, B_e=0.2, m=0.3, n=0.6, p=0.9)
    lam = 1.0 / 35.5
    assert p.tuning.k_c == pytest.approx(1 / 54, rel=1e-14)
    assert p.tuning.T_c == pytest.approx(18.0, rel=1e-15)
    assert p.tuning.K_P == pytest.approx(35.5 / 108, rel=1e-14)
    assert p.tuning.K_I == pytest.approx(1 / 108, rel=1e-14)
    assert p.tuning.lam == pytest.approx(lam, rel=1e-14)
    fb = p.fuzzy_block
    assert (fb.B_e, fb.m, fb.n, fb.p) == (0.2, 0.3, 0.6, 0.9)
    assert fb.B_de == pytest.approx(lam * 0.2, rel=1e-14)
    assert fb.B_du == pytest.approx(0.2 / 108, rel=1e-14)


@pytest.mark.parametrize("build, message", [
    (lambda: PlantParameters(k_p1=NAN), f"k_p1 = nan {FINITE}"),
    (lambda: PlantParameters(k_p2=math.inf), f"k_p2 = inf {FINITE}"),
    (lambda: PlantParameters(T_sigma1=-2.0), "T_sigma1 = -2 is not allowed: it must be > 0"),
    (lambda: PlantParameters(T_sigma2=0.0), "T_sigma2 = 0 is not allowed: it must be > 0"),
])
def test_plant_parameters_refuse_with_one_exact_line(build, message):
    assert _message(build) == message


def test_plant_parameters_hold_floats():
    p = PlantParameters(k_p1=2, k_p2=3, T_sigma1=4, T_sigma2=5)
    assert (p.k_p1, p.k_p2, p.T_sigma1, p.T_sigma2) == (2.0, 3.0, 4.0, 5.0)
    assert all(type(v) is float for v in (p.k_p1, p.k_p2, p.T_sigma1, p.T_sigma2))


@pytest.mark.parametrize("build, message", [
    (lambda: eso_tuning(1.0, 1.0, 1.0),
     "beta = 1 is not allowed: it must be > 1"),
    (lambda: eso_tuning(4.0, -1.0, 1.0),
     "T_sigma = -1 is not allowed: it must be > 0"),
    (lambda: eso_tuning(4.0, 1.0, 0.0),
     "k_p = 0 is not allowed: it must be > 0"),
    (lambda: quasi_continuous_pi(0.125, 4.0, 8.5),
     "h = 8.5 s is not allowed: it must be < 2 T_c = 8 s (quasi-continuous digital control, step 5)"),
    (lambda: quasi_continuous_pi(0.125, 4.0, -1.0),
     "h = -1 is not allowed: it must be > 0"),
    (lambda: modal_equivalence(0.5, 0.02, 0.0),
     "B_e = 0 is not allowed: it must be > 0"),
    (lambda: pifc_tuning(1e200, 1.0, 1.0, 0.1, 0.3),
     "beta = 1e+200, T_sigma = 1, k_p = 1, h = 0.1, B_e = 0.3 are not allowed together: the tuning (12), (18), "
     "(19) leaves the range of a double (some gain or scale factor is 0 or infinite); bring them nearer the "
     "paper's beta = 4, T_sigma = 1 s, k_p = 1"),
])
def test_tuning_refuses_with_one_exact_line(build, message):
    assert _message(build) == message


@pytest.mark.parametrize("args, why", [
    ((4.0, 1.0, 1e300, 1e-300, 0.3), "K_I = k_c h = 1.25e-301 * 1e-300 underflows to 0, B_du with it"),
    # h just below 2 T_c = 8 s: lambda = 2h / (2 T_c - h) = 1.8e16 and B_de = lambda B_e overflows,
    # while B_du = (K_P lambda) B_e = 1e300 stays finite: only the check of every value refuses it.
    ((4.0, 1.0, 1.0, math.nextafter(8.0, 0.0), 1e300), "B_de = lambda B_e overflows"),
])
def test_tuning_that_leaves_the_doubles_without_an_exception_is_refused(args, why):
    with pytest.raises(ParameterError, match="are not allowed together: the tuning"):
        pifc_tuning(*args)


# --- state of the PI-FC and of the pedestrians -------------------------------------------------

def test_pifc_state_round_trips_and_a_restored_controller_continues_like_the_original():
    from wmr_cosim.core.pifc import PIFCParameters, PIFuzzyController

    params = PIFCParameters()
    c = PIFuzzyController(params)
    for k in range(20):
        c.step(0.02, 0.001 * k)
    saved = c.get_state()
    later = [c.step(0.02, 0.02 + 0.001 * k) for k in range(10)]
    other = PIFuzzyController(params)
    other.set_state(saved)
    assert other.get_state() == saved
    assert (other.r_f, other.e, other.u) == saved[:3]
    assert [other.step(0.02, 0.02 + 0.001 * k) for k in range(10)] == later  # bit for bit


def test_pedestrians_have_no_state_and_say_so():
    from wmr_cosim.core.pedestrians import Pedestrians

    walkers = Pedestrians(())
    assert walkers.get_state() == {}
    walkers.set_state({})
    with pytest.raises(ValueError) as e:
        walkers.set_state({"k": 1})
    assert str(e.value) == "the pedestrians have no state, got {'k': 1}"


# --- the Intelligent Space's error measures, against their definitions and the published table ---

def test_tracking_errors_are_the_distances_from_the_reference_to_the_robot():
    from types import SimpleNamespace

    from wmr_cosim.core.intelligent_space import rms_tracking_error, tracking_errors

    run = SimpleNamespace(signals={"planner.x_r": [3.0, 1.0, -2.0], "planner.y_r": [4.0, 1.0, 5.0],
                                   "plant.x": [0.0, 1.0, 1.0], "plant.y": [0.0, 2.0, 1.0]})
    assert tracking_errors(run) == [5.0, 1.0, 5.0]  # 3-4-5, (0, 1), (-3, 4)
    assert rms_tracking_error(run) == pytest.approx(math.sqrt((25.0 + 1.0 + 25.0) / 3.0), rel=1e-15)


def _published(point, rms, largest, estimate, diverged):
    """A DegradationPoint against a row of docs/intelligent_space.md, each to half its last printed digit."""
    def half_digit(text):
        decimals = len(text.split(".")[1]) if "." in text else 0
        return 0.5 * 10.0 ** -decimals
    for value, text in ((point.rms_tracking_error, rms), (point.max_tracking_error, largest),
                        (point.max_estimate_error, estimate), (point.diverged_at, diverged)):
        if text is None:
            continue
        assert abs(value - float(text)) <= half_digit(text) + 1e-12, (value, text)


def test_degradation_runs_end_where_the_published_table_says():
    # docs/intelligent_space.md, "Degraded sensing": each of these runs diverges before 130 s, so a
    # run to 130 s gives the table's row (the table's runs are 600 s long). The link is lost at
    # loss_start = 100 s, the default the table uses.
    from wmr_cosim.core.intelligent_space import sensing_degradation

    rows = sensing_degradation(latencies=(80,), sigmas=(0.1,), loss_durations=(8.0,), stop_time=130.0)
    _published(rows["latency"][80], "7.60", "21.7", "17.1", "29.2")
    # (the table prints 5.06 m as the largest tracking error of this row; the run gives 5.0549 m)
    _published(rows["sigma"][0.1], "1.32", None, "0.274", "21.3")
    _published(rows["loss_hold"][8.0], "0.652", "5.03", "0.161", "121.4")
    assert rows["loss_odometry"][8.0].diverged_at is None


def test_the_pifc_starts_from_rest_with_its_outputs_at_zero():
    # docs/cosimulation.md: e_{-1} = 0, u_{-1} = 0; the outputs before the first sample are 0,
    # as the first row of a run records them.
    from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop
    from wmr_cosim.core.pifc import PIFCParameters, PIFuzzyController

    c = PIFuzzyController(PIFCParameters())
    assert (c.r_f, c.e, c.u) == (0.0, 0.0, 0.0)
    _, signals = simulate_closed_loop(paper_case_setup(), stop_time=0.1, step=0.1)
    assert [signals[f"{e}.{v}"][0] for e in ("pifc_v", "pifc_theta") for v in ("u", "r_f", "e")] == [0.0] * 6


def test_sampled_filter_names_its_sampling_period_when_it_refuses_it():
    assert _message(lambda: discrete_reference_filter(1, 4.0, 1.0, 0.0)) == "h = 0 is not allowed: it must be > 0"
    assert _message(lambda: discrete_reference_filter(0, 4.0, 1.0, -0.1)) == "h = -0.1 is not allowed: it must be > 0"


def test_a_filter_of_three_lags_advances_each_lag_with_its_own_pole():
    # D + sum c_i / (1 + tau_i s), zero-order hold: x_i <- a_i x_i + (1 - a_i) r, a_i = exp(-h / tau_i),
    # output D r + sum c_i x_i (reference_filter.py), worked out here for a unit step from rest.
    from wmr_cosim.core.reference_filter import DiscreteReferenceFilter

    sections = ((0.5, 1.0), (0.3, 2.0), (0.2, 4.0))
    f = DiscreteReferenceFilter(0.25, sections, 0.5)
    f.reset(0.0)
    out = [f(1.0) for _ in range(4)]
    expected = []
    for k in range(4):
        expected.append(0.25 + sum(c * (1.0 - math.exp(-0.5 * k / tau)) for c, tau in sections))
    assert out == pytest.approx(expected, rel=1e-14)
    # the memory holds one state per lag, in the order of the sections: x_i = 1 - a_i^4 now
    assert f.get_state() == pytest.approx([1.0 - math.exp(-0.5 * 4 / tau) for _, tau in sections], rel=1e-14)


def test_filter_15_names_beta_and_t_sigma_and_no_filter_is_unity():
    from wmr_cosim.core.reference_filter import reference_filter_15, reference_filter_tf

    assert _message(lambda: reference_filter_15(0.5, 1.0)) == "beta = 0.5 is not allowed: it must be > 1"
    assert _message(lambda: reference_filter_15(4.0, -1.0)) == "T_sigma = -1 is not allowed: it must be > 0"
    assert reference_filter_tf(0, 4.0, 1.0) == ((1.0,), (1.0,))  # H_RF = 1
    assert reference_filter_tf(1, 4.0, 0.5) == ((1.0,), (2.0, 1.0))  # (15): 1 / (1 + beta T_sigma s)


def test_the_outer_loop_computes_the_reference_only_as_far_as_it_is_asked():
    # Start on the axis of the goal (0, 0) and an obstacle (1, 0) twice as strong: the field (9) at
    # (2, 0) is -1/2 + 2/1 > 0 along x, so the reference runs away from the goal and never stops.
    # The loop must take only the samples a step asks for (an endless reference is no error).
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    params = PlannerParameters(x_start=2.0, y_start=0.0, x_goal=0.0, y_goal=0.0, obstacles=((1.0, 0.0, 2.0),))
    loop = OuterLoop(params)
    loop.initialize(2.0, 0.0, 0.0)
    x_r, y_r, *_ = loop.step(0.0, 2.0, 0.0, 0.0)
    assert (x_r, y_r) == (2.0, 0.0)
    x_r, y_r, *_ = loop.step(0.1, 2.0, 0.0, 0.0)
    assert x_r == pytest.approx(2.0 + params.speed * params.h, rel=1e-12) and y_r == 0.0


def test_require_greater_names_the_value_and_the_bound_as_given():
    from wmr_cosim.core.errors import require_greater

    assert _message(lambda: eso_tuning(NAN, 1.0, 1.0)) == f"beta = nan {FINITE}"
    assert _message(lambda: require_greater("b", 0.5, 0.5)) == "b = 0.5 is not allowed: it must be > 0.5"
    assert _message(lambda: require_greater("b", 1.0, 2.0, "2 T_c")) == "b = 1 is not allowed: it must be > 2 T_c"
    assert require_greater("b", 3, 2.0) == 3.0


def test_the_fuzzy_block_keeps_its_parameters():
    from wmr_cosim.core.fuzzy import FuzzyBlock, FuzzyBlockParameters

    params = FuzzyBlockParameters(B_e=0.3, B_de=0.01, B_du=0.004)
    assert FuzzyBlock(params).params is params


def test_the_outer_loop_before_its_first_sample():
    # OuterLoop's attributes before the first sample: the start point, v_r = 0, theta_r along the
    # field, and e = 0 until initialize() gives it from the robot's pose.
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    params = PlannerParameters()
    loop = OuterLoop(params)
    assert (loop.x_r, loop.y_r, loop.v_r, loop.e_x, loop.e_y) == (10.0, 1.0, 0.0, 0.0, 0.0)
    loop.initialize(9.0, 3.0, 0.0)
    assert (loop.e_x, loop.e_y) == (1.0, -2.0)


def test_a_tracking_error_equal_to_its_bound_is_still_allowed():
    from wmr_cosim.core.errors import TrackingError
    from wmr_cosim.core.planner import OuterLoop, PlannerParameters

    # The first reference sample is the start (10, 1); a robot at (7, -3) is 3-4-5 away: exactly 5 m.
    loop = OuterLoop(PlannerParameters(max_tracking_error=5.0))
    loop.initialize(7.0, -3.0, 0.0)
    assert loop.step(0.0, 7.0, -3.0, 0.0)[4:] == (3.0, 4.0)
    loop = OuterLoop(PlannerParameters(max_tracking_error=5.0))
    with pytest.raises(TrackingError):
        loop.step(0.0, 7.0, -3.000001, 0.0)  # 5.0000008 m


@pytest.mark.parametrize("start, goal", [
    ((10.0, 1.0), (5.0, 1.0)),   # same y, 5 m apart
    ((10.0, 1.0), (10.0, 6.0)),  # same x
    ((0.0, 0.0), (1e-6, 0.0)),   # exactly the least distance allowed
])
def test_a_goal_apart_from_the_start_is_allowed_on_either_axis(start, goal):
    from wmr_cosim.core.planner import PlannerParameters

    p = PlannerParameters(x_start=start[0], y_start=start[1], x_goal=goal[0], y_goal=goal[1], obstacles=())
    assert (p.x_goal, p.y_goal) == goal


@pytest.mark.parametrize("start", [(1.0, 0.0), (-4.0, 5.0)])  # on the goal's x, on its y
def test_the_reference_reaches_the_goal_only_when_near_it_in_the_plane(start):
    from wmr_cosim.core.potential_field import ReferenceTrajectory, Source

    goal = (1.0, 5.0)
    ref = ReferenceTrajectory([Source(*goal, -1.0)], start, goal, speed=1.0, h=0.1)
    assert not ref.at_goal
    x, y = ref.advance()  # 0.1 m straight towards the goal, the only source
    distance = math.hypot(goal[0] - start[0], goal[1] - start[1])
    assert math.hypot(goal[0] - x, goal[1] - y) == pytest.approx(distance - 0.1, rel=1e-12)
    assert not ref.at_goal


def test_a_reference_that_starts_on_the_goal_is_there_from_the_start():
    from wmr_cosim.core.potential_field import ReferenceTrajectory, Source, reference_trajectory

    goal = Source(1.0, 5.0, -1.0)
    assert ReferenceTrajectory([goal], (1.0, 5.0), (1.0, 5.0), speed=1.0, h=0.1).at_goal
    assert reference_trajectory([goal], (1.0, 5.0), (1.0, 5.0), speed=1.0, h=0.1) == ([1.0], [5.0], True)
