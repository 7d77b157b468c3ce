"""Artificial potential field and the reference trajectory, eqs. (7)-(10).

A singular point of strength q at c has the harmonic potential (8)
``Psi = -(q/2) ln |p - c|^2`` and the field (9) ``rho = -grad Psi = q (p - c) / |p - c|^2``.
Obstacles have q > 0 (repulsive), the goal q < 0 (attractive); the field of
several sources is the sum.

Reference trajectory (10): the printed equation multiplies the unit field by
cos(theta_r) and sin(theta_r) once more, which read literally is no direction
field.  As docs/cosimulation.md records, the reference point here moves along the unit
field direction at the reference speed V::

    p_r' = V rho(p_r) / |rho(p_r)|

integrated with the classical Runge-Kutta method at the sampling period h.  The
reference stops at the goal: a step that would reach it lands on it exactly, so
it never overshoots.  At a stagnation point (rho = 0) the direction is undefined
and the reference stays where it is.

Standard library only: this module travels inside the planner FMU.
"""

import math
from collections import namedtuple

__all__ = [
    "Source",
    "potential",
    "field",
    "field_direction",
    "ReferenceTrajectory",
    "reference_trajectory",
]

Source = namedtuple("Source", "x y q")
Source.__doc__ = "A singular point of the field (8) at (x, y) with strength q (m2/s): q > 0 obstacle, q < 0 goal."


def potential(sources, x, y):
    """Potential (8) summed over ``sources`` at (x, y)."""
    return sum(-0.5 * s.q * math.log((x - s.x) ** 2 + (y - s.y) ** 2) for s in sources)


def field(sources, x, y):
    """Field (9), ``rho = -grad Psi``, summed over ``sources``: returns (rho_x, rho_y)."""
    rx = 0.0
    ry = 0.0
    for cx, cy, q in sources:
        dx = x - cx
        dy = y - cy
        k = q / (dx * dx + dy * dy)
        rx += k * dx
        ry += k * dy
    return rx, ry


def field_direction(sources, x, y):
    """Unit vector of the field (9) at (x, y), or (0, 0) at a stagnation point."""
    rx, ry = field(sources, x, y)
    norm = math.hypot(rx, ry)
    if norm == 0.0 or not math.isfinite(norm):
        return 0.0, 0.0
    return rx / norm, ry / norm


class ReferenceTrajectory:
    """The reference point of (10), advanced one sampling period at a time.

    Parameters
    ----------
    sources : sequence of Source
        Obstacles and goal.
    start, goal : (float, float)
        Start and goal positions (m).
    speed : float
        Reference speed V (m/s).
    h : float
        Sampling period (s); every :meth:`advance` moves the point V h along the field.
    """

    def __init__(self, sources, start, goal, speed, h):
        self.sources = tuple(Source(*s) for s in sources)
        self.goal = (float(goal[0]), float(goal[1]))
        self.step_length = float(speed) * float(h)
        self.x = float(start[0])
        self.y = float(start[1])
        self.at_goal = self._reach_goal_within(0.0)
        self.stalled = False

    def _reach_goal_within(self, distance):
        if math.hypot(self.goal[0] - self.x, self.goal[1] - self.y) <= distance:
            self.x, self.y = self.goal
            return True
        return False

    def _direction(self, x, y):
        return field_direction(self.sources, x, y)

    def advance(self):
        """Move one sampling period along (10); return the new (x_r, y_r)."""
        if self.at_goal or self.stalled:
            return self.x, self.y
        if self._reach_goal_within(self.step_length):
            self.at_goal = True
            return self.x, self.y
        ds = self.step_length
        x, y = self.x, self.y
        k1x, k1y = self._direction(x, y)
        if k1x == 0.0 and k1y == 0.0:
            self.stalled = True
            return x, y
        k2x, k2y = self._direction(x + 0.5 * ds * k1x, y + 0.5 * ds * k1y)
        k3x, k3y = self._direction(x + 0.5 * ds * k2x, y + 0.5 * ds * k2y)
        k4x, k4y = self._direction(x + ds * k3x, y + ds * k3y)
        self.x = x + ds * (k1x + 2.0 * k2x + 2.0 * k3x + k4x) / 6.0
        self.y = y + ds * (k1y + 2.0 * k2y + 2.0 * k3y + k4y) / 6.0
        return self.x, self.y


def reference_trajectory(sources, start, goal, speed, h, max_steps=1_000_000):
    """The whole reference path of (10), sampled every h, until it reaches the goal.

    Returns ``(xs, ys, reached)``: lists of positions from the start, and whether
    the goal was reached (False at a stagnation point or after ``max_steps``).
    """
    ref = ReferenceTrajectory(sources, start, goal, speed, h)
    xs = [ref.x]
    ys = [ref.y]
    for _ in range(max_steps):
        if ref.at_goal or ref.stalled:
            break
        x, y = ref.advance()
        xs.append(x)
        ys.append(y)
    return xs, ys, ref.at_goal
