"""Potential field (8), (9) and the reference trajectory (10)."""

import math

import numpy as np
import pytest

from wmr_cosim.core import paper_case
from wmr_cosim.core.potential_field import (ReferenceTrajectory, Source, field, field_direction, potential,
                                            reference_trajectory)

SOURCES = paper_case.sources()


def test_single_source_matches_eq_9():
    """rho = q (x, y) / (x^2 + y^2) for a source of strength q at the origin."""
    q = 0.7
    for x, y in [(1.0, 0.0), (0.3, -2.0), (-4.0, 1.5)]:
        rx, ry = field([Source(0.0, 0.0, q)], x, y)
        r2 = x * x + y * y
        assert (rx, ry) == pytest.approx((q * x / r2, q * y / r2), rel=1e-15)


@pytest.mark.parametrize("x, y", [(10.0, 1.0), (3.0, 5.0), (6.0, 9.0), (2.2, 2.7)])
def test_field_is_minus_the_gradient_of_the_potential(x, y):
    """(9) = -grad (8), checked by central finite differences."""
    d = 1e-6
    gx = (potential(SOURCES, x + d, y) - potential(SOURCES, x - d, y)) / (2 * d)
    gy = (potential(SOURCES, x, y + d) - potential(SOURCES, x, y - d)) / (2 * d)
    assert field(SOURCES, x, y) == pytest.approx((-gx, -gy), rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("x, y", [(10.0, 1.0), (3.0, 5.0), (6.0, 9.0)])
def test_potential_is_harmonic(x, y):
    """Laplace equation (7), by the five-point stencil."""
    d = 1e-3
    lap = (potential(SOURCES, x + d, y) + potential(SOURCES, x - d, y) + potential(SOURCES, x, y + d)
           + potential(SOURCES, x, y - d) - 4 * potential(SOURCES, x, y)) / d**2
    assert abs(lap) < 1e-4


def test_obstacles_repel_and_goal_attracts():
    ux, uy = field_direction([Source(0, 0, 1.0)], 1.0, 0.0)
    assert (ux, uy) == pytest.approx((1.0, 0.0))
    ux, uy = field_direction([Source(0, 0, -1.0)], 1.0, 0.0)
    assert (ux, uy) == pytest.approx((-1.0, 0.0))


def test_paper_reference_reaches_the_goal_at_constant_speed():
    """The paper case: about 19.2 m long, so at V = 0.02 m/s it arrives near t = 960 s (docs/cosimulation.md)."""
    xs, ys, reached = reference_trajectory(SOURCES, paper_case.START, (1.0, 11.0), paper_case.SPEED, paper_case.H)
    assert reached
    assert (xs[-1], ys[-1]) == (1.0, 11.0)
    steps = np.hypot(np.diff(xs), np.diff(ys))
    np.testing.assert_allclose(steps[:-1], paper_case.SPEED * paper_case.H, rtol=1e-6)  # chord of an arc
    assert steps[-1] <= paper_case.SPEED * paper_case.H * (1 + 1e-12)
    assert 19.0 < steps.sum() < 19.5
    assert 940 < (len(xs) - 1) * paper_case.H < 980


def test_reference_follows_the_field_direction():
    """Each RK4 step is tangent to the field to second order: compare with the midpoint direction."""
    ref = ReferenceTrajectory(SOURCES, paper_case.START, (1.0, 11.0), 0.02, 0.1)
    for _ in range(200):
        x0, y0 = ref.x, ref.y
        x1, y1 = ref.advance()
        ux, uy = field_direction(SOURCES, (x0 + x1) / 2, (y0 + y1) / 2)
        step = math.hypot(x1 - x0, y1 - y0)
        assert ((x1 - x0) / step, (y1 - y0) / step) == pytest.approx((ux, uy), abs=1e-7)


def test_reference_never_overshoots_and_stays_at_the_goal():
    ref = ReferenceTrajectory([Source(0, 0, -1.0)], (0.05, 0.0), (0.0, 0.0), 0.02, 1.0)
    assert ref.advance() == pytest.approx((0.03, 0.0))
    assert ref.advance() == pytest.approx((0.01, 0.0))
    assert ref.advance() == (0.0, 0.0) and ref.at_goal
    assert ref.advance() == (0.0, 0.0)


def test_stagnation_point_stops_the_reference():
    """Between two equal obstacles on the way to a goal on their axis the field vanishes."""
    sources = [Source(-1, 0, 1.0), Source(1, 0, 1.0)]
    ref = ReferenceTrajectory(sources, (0.0, 0.0), (5.0, 5.0), 0.1, 0.1)
    assert ref.advance() == (0.0, 0.0) and ref.stalled
