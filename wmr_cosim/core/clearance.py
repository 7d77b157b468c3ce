"""Clearance: how close the robot came to the obstacles and the people over a run.

The clearance at time t is the smallest distance from the robot's true position to any fixed
obstacle or person's true position (SPEC section 8).  Over a run it is taken on the recorded
samples with the relative position interpolated linearly between them (exact for a robot and a
person each moving in a straight line over the step), so a person walking past between two
samples is not missed.

Standard library only.
"""

import math
from collections import namedtuple

__all__ = ["Clearance", "Target", "obstacle_targets", "min_clearance", "clearance_series"]

Clearance = namedtuple("Clearance", "distance what time")
Clearance.__doc__ = "The smallest distance (m) over a run, to which obstacle or person (``what``), and when (s)."

Target = namedtuple("Target", "name x y")
Target.__doc__ = "Something the robot must keep clear of: positions x, y, each a number (fixed) or one per sample."


def obstacle_targets(obstacles):
    """Fixed obstacles (anything with x, y) as targets ``obstacle 1``, ``obstacle 2``, ..."""
    return [Target(f"obstacle {j}", float(ob[0]), float(ob[1])) for j, ob in enumerate(obstacles, start=1)]


def _column(values, n):
    if isinstance(values, (int, float)):
        return [float(values)] * n
    values = list(values)
    if len(values) != n:
        raise ValueError(f"a target has {len(values)} positions for {n} samples")
    return values


def _relative(times, robot_x, robot_y, target):
    n = len(times)
    tx = _column(target.x, n)
    ty = _column(target.y, n)
    return [a - b for a, b in zip(tx, robot_x)], [a - b for a, b in zip(ty, robot_y)]


def min_clearance(times, robot_x, robot_y, targets):
    """The smallest distance over the run from the robot to the targets: a :class:`Clearance`.

    ``times``, ``robot_x``, ``robot_y`` are the recorded samples; each target's positions are
    at the same times.  Between samples the relative position moves on the straight chord.
    """
    n = len(times)
    if n == 0 or len(robot_x) != n or len(robot_y) != n:
        raise ValueError("times and robot positions must be non-empty and of one length")
    best = Clearance(math.inf, None, None)
    for target in targets:
        dx, dy = _relative(times, robot_x, robot_y, target)
        for i in range(n):
            d = math.hypot(dx[i], dy[i])
            if d < best.distance:
                best = Clearance(d, target.name, times[i])
            if i + 1 < n:
                ex = dx[i + 1] - dx[i]
                ey = dy[i + 1] - dy[i]
                norm2 = ex * ex + ey * ey
                if norm2 > 0.0:
                    s = -(dx[i] * ex + dy[i] * ey) / norm2
                    if 0.0 < s < 1.0:
                        d = math.hypot(dx[i] + s * ex, dy[i] + s * ey)
                        if d < best.distance:
                            best = Clearance(d, target.name, times[i] + s * (times[i + 1] - times[i]))
    return best


def clearance_series(times, robot_x, robot_y, targets):
    """The clearance at every sample: ``(distances, names)``, one value each per sample."""
    n = len(times)
    distances = [math.inf] * n
    names = [None] * n
    for target in targets:
        dx, dy = _relative(times, robot_x, robot_y, target)
        for i in range(n):
            d = math.hypot(dx[i], dy[i])
            if d < distances[i]:
                distances[i] = d
                names[i] = target.name
    return distances, names
