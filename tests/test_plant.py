"""Plant model (1), (2): closed forms, an independent ODE solver, and step-size independence."""

import math

import numpy as np
import pytest
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file

# python-control (0.9 s to import) is imported by the tests that use it, not at collection.

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.plant import PlantParameters, PlantState, WheeledMobileRobot, plant_derivatives


def run(params, state, inputs, dt, n):
    robot = WheeledMobileRobot(params, state)
    for _ in range(n):
        robot.advance(*inputs, dt)
    return robot.state


@pytest.mark.parametrize("k_p, T_sigma, u", [(1.0, 1.0, 0.3), (2.5, 0.4, -0.7), (0.3, 3.0, 1.1)])
def test_speed_and_heading_follow_the_transfer_function_of_eq_2(k_p, T_sigma, u):
    """v(t) for a held u1 and theta(t) for a held u2 are the step responses of k_p / (s (1 + T s))."""
    import control
    params = PlantParameters(k_p, k_p, T_sigma, T_sigma)
    t = np.linspace(0.0, 8.0, 81)
    H = control.tf([k_p], [T_sigma, 1.0, 0.0])
    expected = u * control.step_response(H, T=t).outputs
    robot = WheeledMobileRobot(params, PlantState(0, 0, 0, 0, 0, 0))
    v, theta = [0.0], [0.0]
    for _ in t[1:]:
        s = robot.advance(u, u, 0.0, 0.0, 0.1)
        v.append(s.v)
        theta.append(s.theta)
    np.testing.assert_allclose(v, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(theta, expected, rtol=1e-9, atol=1e-12)


def test_disturbance_adds_to_the_control_signal():
    params = PlantParameters(1.3, 0.7, 0.5, 2.0)
    a = run(params, PlantState(1, 2, 0.3, 0.1, 0, 0), (0.2, -0.1, 0.05, 0.02), 0.1, 30)
    b = run(params, PlantState(1, 2, 0.3, 0.1, 0, 0), (0.25, -0.08, 0.0, 0.0), 0.1, 30)
    assert a == pytest.approx(b, abs=1e-14)


def test_straight_line_matches_the_closed_form():
    """With theta constant, x and y are cos/sin theta times the integral of v(t)."""
    T, k, u, v0, a0, theta = 0.8, 1.5, 0.4, 0.2, -0.1, 0.7
    t = 5.0
    U = k * u
    distance = v0 * t + U * t**2 / 2 + (a0 - U) * T * (t - T * (1 - math.exp(-t / T)))
    s = run(PlantParameters(k, 1.0, T, 1.0), PlantState(3, 4, theta, v0, a0, 0), (u, 0, 0, 0), 0.5, 10)
    assert s.x == pytest.approx(3 + distance * math.cos(theta), abs=1e-12)
    assert s.y == pytest.approx(4 + distance * math.sin(theta), abs=1e-12)


def test_steady_turn_is_a_circle():
    """v and omega in steady state: the robot drives a circle of radius v / omega."""
    v, omega, theta0 = 0.5, 0.4, 0.2
    params = PlantParameters(1.0, 2.0, 1.0, 1.0)
    u2 = omega / params.k_p2
    s = run(params, PlantState(0, 0, theta0, v, 0, omega), (0.0, u2, 0, 0), 0.25, 40)
    t = 10.0
    assert s.theta == pytest.approx(theta0 + omega * t, abs=1e-12)
    assert s.x == pytest.approx(v / omega * (math.sin(theta0 + omega * t) - math.sin(theta0)), abs=1e-11)
    assert s.y == pytest.approx(-v / omega * (math.cos(theta0 + omega * t) - math.cos(theta0)), abs=1e-11)


def test_agrees_with_an_independent_ode_solver():
    params = PlantParameters(1.2, 0.8, 0.6, 1.7)
    state = PlantState(10, 1, 0.36, 0.05, 0.02, -0.3)
    inputs = (0.3, 0.9, -0.05, 0.1)
    sol = scipy.integrate.solve_ivp(lambda t, z: plant_derivatives(z, *inputs, params), (0, 7.0), state,
                                    method="DOP853", rtol=1e-12, atol=1e-13)
    s = run(params, state, inputs, 0.7, 10)
    np.testing.assert_allclose(s, sol.y[:, -1], rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("inputs, omega0", [((0.02, 0.05, 0, 0), 0.0), ((0.3, 1.0, 0.1, -0.2), 0.5),
                                            ((1.0, 3.0, 0.0, 0.0), -2.0), ((-0.5, -4.0, 0.2, 0.0), 1.0)])
def test_one_long_step_equals_many_short_ones(inputs, omega0):
    """A 10 s step and 100 steps of 0.1 s agree to 1e-9 (inputs held)."""
    params = PlantParameters()
    state = PlantState(10, 1, 2.0, 0.01, 0.0, omega0)
    long = run(params, state, inputs, 10.0, 1)
    short = run(params, state, inputs, 0.1, 100)
    assert max(abs(a - b) for a, b in zip(long, short)) < 1e-9


@pytest.mark.parametrize("field, value", [("T_sigma1", 0.0), ("T_sigma2", -1.0), ("k_p1", math.nan)])
def test_bad_parameters_are_refused_by_name(field, value):
    with pytest.raises(ParameterError, match=field):
        PlantParameters(**{field: value})


def test_extreme_rates_cost_bounded_work(monkeypatch):
    """A tiny time constant or a huge turn rate does not make one step take forever:
    the quadrature stops at MAX_SUBINTERVALS sub-intervals (counted by its exp evaluations)."""
    from wmr_cosim.core import plant

    calls = []
    real = math.expm1
    monkeypatch.setattr(plant.math, "expm1", lambda x: calls.append(x) or real(x))
    robot = WheeledMobileRobot(PlantParameters(1.0, 1e12, 1e-12, 1.0), PlantState(0, 0, 0, 1.0, 0, 0))
    s = robot.advance(0.5, 1.0, 0.0, 0.0, 0.1)
    assert 2 * 5 * plant.MAX_SUBINTERVALS <= len(calls) <= 2 * 5 * plant.MAX_SUBINTERVALS + 2
    assert all(math.isfinite(v) for v in s)
