"""The on-line planner: the off-line samples without people, the circle theorem around a person,
prediction, state and refusals."""

import json
import math
from dataclasses import replace

import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.online_planner import (PERSON_CIRCLE, PERSON_SOURCE, OnlineOuterLoop, OnlineParameters,
                                           OnlineReference, person_terms)
from wmr_cosim.core.planner import OuterLoop, PlannerParameters
from wmr_cosim.core.potential_field import Source

# A goal a million metres away: near the origin its field is uniform, (1, 0) to 1e-5.
FAR_GOAL = Source(1e6, 0.0, -1e6)


def test_without_people_the_online_loop_gives_the_offline_samples_exactly():
    params = PlannerParameters()
    off = OuterLoop(params)
    off.precompute(3000)
    on = OnlineOuterLoop(params)
    for loop in (off, on):
        loop.initialize(params.x_start, params.y_start, params.initial_heading())
    for k in range(3000):
        # a pose that lags the reference, so both branches of (3), (4) are taken
        x, y = off.reference_point(max(0, k - 15 - (k // 500) * 20))
        assert on.step(0.1 * k, x, y, 0.5, ()) == off.step(0.1 * k, x, y, 0.5), k


def test_on_the_circle_the_field_has_no_radial_component():
    """Circle theorem: in a uniform field a person of radius a makes |z - c| = a a field line."""
    a = 0.8
    ref = OnlineReference((FAR_GOAL,), (-10.0, 0.0), (FAR_GOAL.x, FAR_GOAL.y), 0.05, 0.1)
    c = (0.3, -0.2)
    ref.set_people(*person_terms(ref.fixed, [(c[0], c[1], 0.0, 0.0)], OnlineParameters(person_radius=a)))
    for i in range(36):
        phi = 2 * math.pi * (i + 0.5) / 36
        ux, uy = ref._direction(c[0] + a * 1.000001 * math.cos(phi), c[1] + a * 1.000001 * math.sin(phi))
        assert abs(ux * math.cos(phi) + uy * math.sin(phi)) < 1e-4
    # far away the person is a small doublet, a^2 / r^2 of the field
    ux, uy = ref._direction(c[0], c[1] + 10 * a)
    assert math.atan2(uy, ux) == pytest.approx(0.0, abs=0.02)


@pytest.mark.parametrize("offset, n", [(0.3, 0), (0.6, 1), (1.5, 3)])
def test_the_reference_passes_a_standing_person_on_the_streamline_of_flow_past_a_cylinder(offset, n):
    """Stream function psi = U (r - a^2/r) sin(phi), constant along the path: closest at phi = 90 deg,
    where r - a^2/r = psi/U."""
    a = 1.0
    psi = offset * (1.0 - a * a / (12.0 ** 2 + offset ** 2))  # at the start, (-12, offset)
    loop = OnlineOuterLoop(PlannerParameters(x_start=-12.0, y_start=offset, x_goal=FAR_GOAL.x, y_goal=FAR_GOAL.y,
                                             q_goal=FAR_GOAL.q, obstacles=(), speed=0.05),
                           OnlineParameters(person_radius=a, prediction_points=n))
    loop.initialize(-12.0, offset, 0.0)
    closest = math.inf
    for k in range(5000):
        loop.step(0.1 * k, loop.x_r, loop.y_r, 0.0, [(0.0, 0.0, 0.0, 0.0)])
        closest = min(closest, math.hypot(loop.x_r, loop.y_r))
    assert loop.x_r > 10.0  # passed
    assert closest == pytest.approx((psi + math.sqrt(psi ** 2 + 4 * a * a)) / 2, abs=1e-4)


def test_people_are_predicted_at_constant_velocity_over_the_horizon():
    fixed = (FAR_GOAL,)
    person = (1.0, 2.0, 0.5, -0.25)
    sources, doublets, circles = person_terms(fixed, [person], OnlineParameters(horizon=4.0, prediction_points=2))
    assert sources == ()
    assert [d[:2] for d in doublets] == [(1.0, 2.0), (2.0, 1.5), (3.0, 1.0)]
    assert [d[4] for d in doublets] == pytest.approx([1.0 / 3.0] * 3)
    assert circles == ((1.0, 2.0, 1.0),)
    model = OnlineParameters(person_model=PERSON_SOURCE, person_q=0.3, horizon=4.0, prediction_points=1)
    sources, doublets, circles = person_terms(fixed, [person], model)
    assert sources == (Source(1.0, 2.0, 0.15), Source(3.0, 1.0, 0.15))
    assert doublets == () and circles == ()


def test_a_reference_inside_a_circle_leaves_it_straight_out():
    ref = OnlineReference((FAR_GOAL,), (0.0, 0.0), (FAR_GOAL.x, FAR_GOAL.y), 0.05, 0.1)
    ref.set_people(*person_terms(ref.fixed, [(0.3, 0.4, 0.0, 0.0)], OnlineParameters(person_model=PERSON_CIRCLE)))
    assert ref._direction(0.0, 0.0) == pytest.approx((-0.6, -0.8))


def test_the_state_restores_exactly_after_a_json_round_trip():
    params = PlannerParameters(max_tracking_error=1e3)
    people = lambda k: [(11.0 - 0.01 * k, 3.0, -0.1, 0.0), (9.0, 9.0 + 0.005 * k, 0.0, 0.05)]  # noqa: E731
    first = OnlineOuterLoop(params)
    first.initialize(params.x_start, params.y_start, 0.0)
    for k in range(400):
        first.step(0.1 * k, first.x_r, first.y_r, 0.2, people(k))
    saved = json.loads(json.dumps(first.get_state()))
    rest = [first.step(0.1 * k, 10.0, 1.0 + 0.01 * k, 0.2, people(k)) for k in range(400, 600)]
    second = OnlineOuterLoop(params)
    second.set_state(saved)
    assert [second.step(0.1 * k, 10.0, 1.0 + 0.01 * k, 0.2, people(k)) for k in range(400, 600)] == rest


def test_samples_come_in_order():
    loop = OnlineOuterLoop(PlannerParameters())
    with pytest.raises(ValueError, match="reference sample 5 asked at sample 0"):
        loop.reference_point(5)


@pytest.mark.parametrize("change, message", [
    (dict(person_radius=0.0), r"person_radius = 0 is not allowed: it must be > 0 \(person_model 1, circle\)"),
    (dict(person_model=PERSON_SOURCE, person_q=-1.0), r"person_q = -1 is not allowed: it must be > 0"),
    (dict(person_model=2), r"person_model = 2 is not allowed: it must be in 0..1"),
    (dict(horizon=-1.0), r"horizon = -1 s is not allowed: it must be >= 0"),
    (dict(prediction_points=21), r"prediction_points = 21 is not allowed: it must be in 0..20"),
])
def test_bad_online_parameters_are_refused_by_name(change, message):
    with pytest.raises(ParameterError, match=message):
        replace(OnlineParameters(), **change)


def test_the_forward_increment_is_refused_online():
    with pytest.raises(ParameterError, match="increment = 1 is not allowed on-line"):
        OnlineOuterLoop(PlannerParameters(increment=1))
