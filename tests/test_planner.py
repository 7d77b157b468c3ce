"""Outer loop (3)-(6) of the planner."""

import math

import pytest

from wmr_cosim.core.errors import ParameterError, TrackingError
from wmr_cosim.core.planner import INCREMENT_BACKWARD, INCREMENT_FORWARD, OuterLoop, PlannerParameters, nearest_branch
from wmr_cosim.core.potential_field import ReferenceTrajectory

P = PlannerParameters()


def reference_points(n, params=P):
    ref = ReferenceTrajectory(params.sources, (params.x_start, params.y_start), (params.x_goal, params.y_goal),
                              params.speed, params.h)
    pts = [(ref.x, ref.y)]
    for _ in range(n):
        pts.append(ref.advance())
    return pts


def test_feedforward_branch_uses_the_reference_increment():
    """|e| <= eps: x^ = dx_r / h, so v_r = V and theta_r is the direction of the path (3)-(6)."""
    loop = OuterLoop(P)
    pts = reference_points(3)
    for k in range(3):
        x_r, y_r = pts[k]
        _, _, v_r, theta_r, _, _ = loop.step(k * 0.1, x_r - 0.01, y_r + 0.02, 0.4)
        assert (loop.x_r, loop.y_r) == (x_r, y_r)
        assert (loop.e_x, loop.e_y) == pytest.approx((0.01, -0.02))
        if k == 0:
            assert v_r == 0.0  # backward increment: nothing moved before k = 0
            assert theta_r == pytest.approx(P.initial_heading())
        else:
            dx, dy = pts[k][0] - pts[k - 1][0], pts[k][1] - pts[k - 1][1]
            assert v_r == pytest.approx(math.hypot(dx, dy) / 0.1, rel=1e-12)
            assert v_r == pytest.approx(P.speed, rel=1e-6)  # chord of the arc V h
            assert theta_r == pytest.approx(math.atan2(dy, dx), rel=1e-12)


def test_forward_increment_looks_one_sample_ahead():
    loop = OuterLoop(PlannerParameters(increment=INCREMENT_FORWARD))
    pts = reference_points(1)
    _, _, v_r, theta_r, _, _ = loop.step(0.0, *pts[0], 0.4)
    dx, dy = pts[1][0] - pts[0][0], pts[1][1] - pts[0][1]
    assert v_r == pytest.approx(math.hypot(dx, dy) / 0.1)
    assert theta_r == pytest.approx(math.atan2(dy, dx))


def test_correction_branch_uses_the_error_over_h():
    """|e_x| > eps_x: x^ = e_x / h (3); y stays on the feed-forward branch (4)."""
    loop = OuterLoop(P)
    x_r, y_r = reference_points(0)[0]
    _, _, v_r, theta_r, e_x, _ = loop.step(0.0, x_r - 0.5, y_r, 0.4)
    assert e_x == pytest.approx(0.5)
    assert v_r == pytest.approx(0.5 / 0.1)
    assert theta_r == pytest.approx(0.0)


def test_theta_r_is_unwrapped_near_the_robot_heading():
    assert nearest_branch(0.1, 2 * math.pi) == pytest.approx(0.1 + 2 * math.pi)
    assert nearest_branch(-3.1, 3.1) == pytest.approx(-3.1 + 2 * math.pi)
    loop = OuterLoop(P)
    x_r, y_r = reference_points(0)[0]
    theta_r = loop.step(0.0, x_r + 1.0, y_r, 4 * math.pi)[3]  # e_x = -1 m: atan2 gives pi
    assert theta_r == pytest.approx(5 * math.pi)


def test_theta_r_holds_when_v_r_is_zero():
    loop = OuterLoop(P)
    loop.theta_r = 1.234
    x_r, y_r = reference_points(0)[0]
    _, _, v_r, theta_r, _, _ = loop.step(0.0, x_r, y_r, 0.0)
    assert v_r == 0.0 and theta_r == 1.234


def test_divergence_is_reported_with_time_and_error():
    loop = OuterLoop(PlannerParameters(max_tracking_error=1.0))
    with pytest.raises(TrackingError, match=r"tracking error 1\.5 m at t = 12\.3 s exceeds max_tracking_error = 1 m"):
        loop.step(12.3, 10.0 - 1.5, 1.0, 0.0)
    with pytest.raises(TrackingError, match="nan"):
        OuterLoop(P).step(0.0, math.nan, 1.0, 0.0)


@pytest.mark.parametrize("kwargs, name", [
    (dict(speed=0.0), "speed"), (dict(eps_x=-1.0), "eps_x"), (dict(h=0.0), "h"),
    (dict(max_tracking_error=0.0), "max_tracking_error"), (dict(q_goal=0.5), "q_goal"),
    (dict(x_start=7.0, y_start=2.0), "obs1_x, obs1_y"), (dict(increment=2), "increment"),
    (dict(obstacles=((1.0, 2.0, -0.1),)), "obs1_q"),
])
def test_bad_parameters_are_refused_by_name(kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name} = .* not allowed"):
        PlannerParameters(**kwargs)


@pytest.mark.parametrize("increment", [INCREMENT_BACKWARD, INCREMENT_FORWARD])
def test_off_line_and_on_line_references_give_the_same_samples(increment):
    """docs/cosimulation.md: precomputing the reference at initialization changes nothing."""
    params = PlannerParameters(increment=increment)
    on_line, off_line = OuterLoop(params), OuterLoop(params)
    off_line.precompute()
    assert len(off_line._xs) > 9000  # the whole path, to the goal
    for k in range(10000):  # past the goal at about k = 9620
        x_r, y_r = reference_points(0)[0] if k == 0 else (on_line.x_r, on_line.y_r)
        a = on_line.step(0.1 * k, x_r, y_r, 0.4)
        b = off_line.step(0.1 * k, x_r, y_r, 0.4)
        assert a == b and (on_line.x_r, on_line.y_r) == (off_line.x_r, off_line.y_r)
    assert (off_line.x_r, off_line.y_r) == (P.x_goal, P.y_goal)


# Exactly representable errors around eps = 0.25 m from the start (10, 1): 10 - 9.75 is 0.25 exactly,
# and 2^-40 (2^-42 near y = 1) is a whole number of ulps of the pose, so e lands just above eps.
EPS = 0.25
ABOVE = {"x": 2.0**-40, "y": 2.0**-42}


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_eps_boundary_of_3_and_4_on_both_sides(axis, sign):
    """|e| <= eps takes the increment (3), (4) (at eps exactly too); |e| > eps the correction e / h."""
    params = PlannerParameters(eps_x=EPS, eps_y=EPS, increment=INCREMENT_FORWARD)
    (x0, y0), (x1, y1) = reference_points(1, params)
    increment = {"x": (x1 - x0) / 0.1, "y": (y1 - y0) / 0.1}
    for excess, branch in ((0.0, "increment"), (ABOVE[axis], "correction")):
        pose = {"x": x0, "y": y0}
        pose[axis] = pose[axis] - sign * EPS - sign * excess
        loop = OuterLoop(params)
        _, _, v_r, theta_r, e_x, e_y = loop.step(0.0, pose["x"], pose["y"], 0.4)
        e = {"x": e_x, "y": e_y}
        assert e[axis] == sign * (EPS + excess)  # exact: the boundary is really met or passed
        hat = dict(increment)
        if branch == "correction":
            hat[axis] = e[axis] / 0.1
        assert v_r == pytest.approx(math.hypot(hat["x"], hat["y"]), rel=1e-12), branch
        assert theta_r == pytest.approx(math.atan2(hat["y"], hat["x"]), rel=1e-12), branch
