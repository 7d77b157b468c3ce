"""Tests written against mutants of the Intelligent Space core (wmr_cosim/core: positioning, pedestrians,
online_planner, clearance, intelligent_space) that a seeded sample left alive (docs/mutation.md).

Independent values: the field (9) written out here, closed-form distances, the bounds and messages the
modules document.
"""

import math

import pytest

from wmr_cosim.core.clearance import Target, min_clearance
from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.intelligent_space import signal_names
from wmr_cosim.core.online_planner import OnlineParameters, OnlineReference
from wmr_cosim.core.pedestrians import PersonPath
from wmr_cosim.core.positioning import PositioningParameters


def test_a_horizon_that_is_no_number_is_refused_by_name():
    with pytest.raises(ParameterError, match=r"^horizon = nan"):
        OnlineParameters(horizon=math.nan)


def test_a_waypoint_that_is_no_number_is_refused_naming_the_person_and_the_waypoint():
    with pytest.raises(ParameterError, match=r"^p1 waypoint 2 x = inf"):
        PersonPath(waypoints=((0.0, 0.0), (math.inf, 1.0)), speeds=1.0, name="p1")


def test_whole_numbers_given_for_times_and_counts_are_kept_as_their_types():
    """A start time given as 3 is the Real 3.0; a latency or a flag given as 2.0 is the Integer 2."""
    path = PersonPath(waypoints=((0.0, 0.0), (1.0, 0.0)), speeds=1.0, start_time=3, name="p1")
    assert type(path.start_time) is float and path.start_time == 3.0
    p = PositioningParameters(latency=2.0, odometry_fallback=1.0)
    assert type(p.latency) is int and p.latency == 2
    assert type(p.odometry_fallback) is int and p.odometry_fallback == 1


def test_before_any_people_the_online_reference_follows_the_fixed_field():
    """(9) with the goal and one obstacle, normalised, written out here."""
    sources = ((0.0, 0.0, -1.0), (3.0, 1.0, 0.5))
    reference = OnlineReference(sources, (5.0, 5.0), (0.0, 0.0), 0.02, 0.1)
    x, y = 4.0, 2.0
    rx = ry = 0.0
    for cx, cy, q in sources:
        d2 = (x - cx) ** 2 + (y - cy) ** 2
        rx += q * (x - cx) / (2.0 * math.pi * d2)
        ry += q * (y - cy) / (2.0 * math.pi * d2)
    norm = math.hypot(rx, ry)
    assert reference._direction(x, y) == pytest.approx((rx / norm, ry / norm), rel=1e-12)


def test_at_a_stagnation_point_of_the_online_field_there_is_no_direction():
    """Two equal sources: their fields cancel half way between them."""
    reference = OnlineReference(((0.0, 0.0, 1.0), (2.0, 0.0, 1.0)), (5.0, 5.0), (0.0, 0.0), 0.02, 0.1)
    assert reference._direction(1.0, 0.0) == (0.0, 0.0)


def test_a_target_with_another_number_of_positions_is_refused_saying_both():
    with pytest.raises(ValueError, match=r"^a target has 2 positions for 3 samples$"):
        min_clearance([0.0, 1.0, 2.0], [0.0] * 3, [0.0] * 3, [Target("p", [1.0, 2.0], [0.0, 0.0])])


def test_empty_or_unequal_robot_samples_are_refused():
    with pytest.raises(ValueError, match=r"^times and robot positions must be non-empty and of one length$"):
        min_clearance([], [], [], [])


def test_of_two_equally_close_moments_the_first_is_the_closest_approach():
    """The robot passes a point target at distance 1 at t = 0 and again at t = 2 (on the samples, at rest
    between them on the far side): the first moment is reported."""
    times, xs, ys = [0.0, 1.0, 2.0], [0.0, 0.0, 0.0], [1.0, 3.0, 1.0]
    c = min_clearance(times, xs, ys, [Target("post", 0.0, 0.0)])
    assert c.distance == 1.0 and c.time == 0.0 and c.what == "post"


def test_every_person_has_four_signals_after_the_positioning():
    names = signal_names(2)
    assert names[-13:] == ("is_positioning.x_m", "is_positioning.y_m", "is_positioning.theta_m",
                           "is_positioning.valid", "is_positioning.source",
                           "pedestrians.p1_x", "pedestrians.p1_y", "pedestrians.p1_vx", "pedestrians.p1_vy",
                           "pedestrians.p2_x", "pedestrians.p2_y", "pedestrians.p2_vx", "pedestrians.p2_vy")
