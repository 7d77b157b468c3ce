"""People walking piecewise-linear paths: exact positions and velocities, and the refusals."""

import math

import pytest

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.pedestrians import MAX_PEOPLE, Pedestrians, PersonPath


def test_one_segment_in_closed_form():
    walker = PersonPath(waypoints=((0.0, 0.0), (3.0, 4.0)), speeds=1.0, start_time=2.0)  # 5 m in 5 s
    assert walker.state(0.0) == (0.0, 0.0, 0.0, 0.0)  # waiting at the start
    assert walker.state(4.5) == pytest.approx((1.5, 2.0, 0.6, 0.8), abs=1e-15)
    assert walker.state(7.0) == (3.0, 4.0, 0.0, 0.0)  # arrived: stops
    assert walker.state(1e6) == (3.0, 4.0, 0.0, 0.0)
    assert walker.end_time == 7.0


def test_pauses_and_speeds_per_segment():
    walker = PersonPath(waypoints=((0.0, 0.0), (2.0, 0.0), (2.0, -3.0)), speeds=(0.5, 1.5), start_time=10.0,
                        pauses=(1.0, 4.0))
    # leaves at 11, reaches (2, 0) at 15, stands to 19, reaches (2, -3) at 21
    expected = {10.5: (0.0, 0.0, 0.0, 0.0), 13.0: (1.0, 0.0, 0.5, 0.0), 15.0: (2.0, 0.0, 0.0, 0.0),
                18.9: (2.0, 0.0, 0.0, 0.0), 19.0: (2.0, 0.0, 0.0, -1.5), 20.0: (2.0, -1.5, 0.0, -1.5),
                21.0: (2.0, -3.0, 0.0, 0.0)}
    for t, state in expected.items():
        assert walker.state(t) == pytest.approx(state, abs=1e-12), t
    assert walker.end_time == 21.0


def test_the_velocity_is_the_derivative_of_the_position():
    walker = PersonPath(waypoints=((1.0, 1.0), (4.0, 2.0), (0.0, 5.0), (-1.0, -1.0)), speeds=(1.2, 0.7, 1.0),
                        start_time=3.0, pauses=(0.0, 2.0, 1.0))
    dt = 1e-6
    for i in range(1, 400):
        t = 0.05 * i
        x0, y0 = walker.position(t - dt)
        x1, y1 = walker.position(t + dt)
        vx, vy = walker.velocity(t)
        if math.hypot(x1 - x0 - 2 * dt * vx, y1 - y0 - 2 * dt * vy) > 1e-9:  # a kink within dt of t
            assert any(abs(t - b) < 2 * dt for b in walker._departures + walker._arrivals)
        else:
            assert math.hypot(vx, vy) in (pytest.approx(0.0), pytest.approx(1.2), pytest.approx(0.7),
                                          pytest.approx(1.0))


def test_a_single_waypoint_is_a_person_standing():
    assert PersonPath(waypoints=((2.0, 3.0),)).state(5.0) == (2.0, 3.0, 0.0, 0.0)


def test_the_group_reports_every_person():
    people = Pedestrians([PersonPath(((0.0, 0.0), (1.0, 0.0))), PersonPath(((5.0, 5.0),), name="b")])
    assert len(people) == 2
    assert people.positions(0.5) == [(0.5, 0.0), (5.0, 5.0)]
    assert people.velocities(0.5) == [(1.0, 0.0), (0.0, 0.0)]
    assert people.states(0.5) == [(0.5, 0.0, 1.0, 0.0), (5.0, 5.0, 0.0, 0.0)]
    assert people.get_state() == {}
    people.set_state({})


@pytest.mark.parametrize("kwargs, message", [
    (dict(waypoints=()), r"person has no waypoints"),
    (dict(waypoints=((0, 0), (0, 0))), r"waypoints 1 and 2 are both at \(0.0, 0.0\): consecutive waypoints must differ"),
    (dict(waypoints=((0, 0), (1, 0)), speeds=0.0), r"person speed 1 = 0 is not allowed: it must be > 0"),
    (dict(waypoints=((0, 0), (1, 0)), speeds=(1.0, 2.0)), r"1 segments but 2 speeds"),
    (dict(waypoints=((0, 0), (1, 0)), pauses=(-1.0,)), r"person pause 1 = -1 s is not allowed: it must be >= 0"),
    (dict(waypoints=((0, 0), (1, 0)), pauses=(1.0, 2.0)), r"2 pauses for 2 waypoints"),
    (dict(waypoints=((0, math.inf),)), r"person waypoint 1 y = inf is not allowed"),
    (dict(waypoints=((0, 0, 1),)), r"person waypoint 1 = \(0, 0, 1\) is not allowed: it must be \(x, y\)"),
])
def test_bad_paths_are_refused_by_name(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        PersonPath(**kwargs)


def test_at_most_eight_people():
    one = PersonPath(((0.0, 0.0),))
    Pedestrians([one] * MAX_PEOPLE)
    with pytest.raises(ParameterError, match="9 people are not allowed: at most 8"):
        Pedestrians([one] * (MAX_PEOPLE + 1))
