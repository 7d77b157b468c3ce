"""Planner: reference trajectory (10) and the outer position loop, eqs. (3)-(6).

At every sample k, with e_x = x_r - x and e_y = y_r - y::

    x^_r,k = dx_r,k / h  if |e_x,k| <= eps_x,  else  e_x,k / h          (3)
    y^_r,k = dy_r,k / h  if |e_y,k| <= eps_y,  else  e_y,k / h          (4)
    v_r = sqrt(x^_r^2 + y^_r^2),   theta_r = atan2(y^_r, x^_r)          (5), (6)

The increment dx_r,k is, by default, the motion of the reference over the last
sample, ``x_r,k - x_r,k-1`` (zero at k = 0); the measurements in docs/cosimulation.md are
made with it.  ``increment = 1`` takes the motion over the coming sample,
``x_r,k+1 - x_r,k``, which the off-line reference also allows.  theta_r is
unwrapped to the branch nearest the robot's heading (theta is continuous, atan2 is
not); when v_r is zero theta_r keeps its last value.

The reference may be computed off-line (:meth:`OuterLoop.precompute`, as in the
paper) or on-line, sample by sample; both give the same samples.

The correction branch e/h is an outer-loop gain of 1/h and can destabilise the
loop (docs/cosimulation.md).  The planner therefore stops with :class:`TrackingError`,
naming the time and the error, once ``sqrt(e_x^2 + e_y^2)`` passes
``max_tracking_error``.

Standard library only: this module travels inside the planner FMU.
"""

import math
from array import array
from dataclasses import dataclass

from .errors import ParameterError, TrackingError, require_finite, require_positive
from .potential_field import ReferenceTrajectory, Source, field
from . import paper_case

__all__ = [
    "INCREMENT_BACKWARD",
    "INCREMENT_FORWARD",
    "PlannerParameters",
    "OuterLoop",
    "nearest_branch",
]

INCREMENT_BACKWARD = 0  # dx_r,k = x_r,k - x_r,k-1
INCREMENT_FORWARD = 1  # dx_r,k = x_r,k+1 - x_r,k

# Most reference samples computed ahead at initialization (the rest follow on-line).
MAX_PRECOMPUTED = 200_000  # 20 000 s at h = 0.1 s; about a second of initialization

# A start or goal closer than this to a singular point of the field is refused (m).
SINGULARITY_DISTANCE = 1e-6

_TWO_PI = 2.0 * math.pi

# Off-line references kept in a process (:meth:`OuterLoop.precompute`), the most recent ones; the
# paper case's is 9 620 samples, 150 kB.
PRECOMPUTED_CACHE = 4
_PRECOMPUTED = {}


def nearest_branch(angle, near):
    """``angle`` shifted by a multiple of 2 pi to lie within pi of ``near``."""
    return angle + _TWO_PI * round((near - angle) / _TWO_PI)


@dataclass(frozen=True)
class PlannerParameters:
    """Start, goal, obstacles, reference speed and the outer-loop settings (docs/cosimulation.md).

    Defaults are the paper case (docs/cosimulation.md).
    """

    x_start: float = paper_case.START[0]
    y_start: float = paper_case.START[1]
    x_goal: float = paper_case.GOAL.x
    y_goal: float = paper_case.GOAL.y
    q_goal: float = paper_case.GOAL.q
    speed: float = paper_case.SPEED
    eps_x: float = paper_case.EPS
    eps_y: float = paper_case.EPS
    h: float = paper_case.H
    max_tracking_error: float = paper_case.MAX_TRACKING_ERROR
    obstacles: tuple = paper_case.OBSTACLES
    increment: int = INCREMENT_BACKWARD

    def __post_init__(self):
        for name in ("x_start", "y_start", "x_goal", "y_goal", "q_goal"):
            object.__setattr__(self, name, require_finite(name, getattr(self, name)))
        for name in ("speed", "eps_x", "eps_y", "h", "max_tracking_error"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        if not self.q_goal < 0.0:
            raise ParameterError(f"q_goal = {self.q_goal:g} is not allowed: it must be < 0 (the goal attracts)")
        if self.increment not in (INCREMENT_BACKWARD, INCREMENT_FORWARD):
            raise ParameterError(
                f"increment = {self.increment!r} is not allowed: it must be 0 (x_r,k - x_r,k-1) or 1 (x_r,k+1 - x_r,k)"
            )
        if math.hypot(self.x_goal - self.x_start, self.y_goal - self.y_start) < SINGULARITY_DISTANCE:
            raise ParameterError(
                f"x_goal, y_goal = ({self.x_goal:g}, {self.y_goal:g}) is not allowed: it is on the start "
                f"({self.x_start:g}, {self.y_start:g}), where the field (9) is singular and there is no path "
                f"to plan; keep them more than {SINGULARITY_DISTANCE:g} m apart"
            )
        obstacles = []
        for j, ob in enumerate(self.obstacles, start=1):
            ox = require_finite(f"obs{j}_x", ob[0])
            oy = require_finite(f"obs{j}_y", ob[1])
            oq = require_positive(f"obs{j}_q", ob[2])
            for what, px, py in (("start", self.x_start, self.y_start), ("goal", self.x_goal, self.y_goal)):
                if math.hypot(px - ox, py - oy) < SINGULARITY_DISTANCE:
                    raise ParameterError(
                        f"obs{j}_x, obs{j}_y = ({ox:g}, {oy:g}) is not allowed: it is on the {what} "
                        f"({px:g}, {py:g}), where the field (9) is singular; keep them more than "
                        f"{SINGULARITY_DISTANCE:g} m apart"
                    )
            obstacles.append(Source(ox, oy, oq))
        object.__setattr__(self, "obstacles", tuple(obstacles))

    @property
    def goal(self):
        return Source(self.x_goal, self.y_goal, self.q_goal)

    @property
    def sources(self):
        """Obstacles, then the goal: the singular points of the field (9)."""
        return self.obstacles + (self.goal,)

    def initial_heading(self):
        """Heading of the field (9) at the start point (rad)."""
        rx, ry = field(self.sources, self.x_start, self.y_start)
        return math.atan2(ry, rx)


class OuterLoop:
    """The planner of Fig. 3: reference trajectory, CB-xp, CB-yp and the blocks (5), (6).

    Parameters
    ----------
    params : PlannerParameters

    Attributes
    ----------
    x_r, y_r, v_r, theta_r, e_x, e_y : float
        Outputs of the last sample (before the first: the start point, v_r = 0,
        theta_r along the field, e from :meth:`initialize`).
    """

    def __init__(self, params):
        self.params = params
        self.reference = ReferenceTrajectory(
            params.sources, (params.x_start, params.y_start), (params.x_goal, params.y_goal), params.speed, params.h
        )
        self._xs = array("d", [params.x_start])  # reference samples x_r,0, x_r,1, ...
        self._ys = array("d", [params.y_start])
        self._k = 0
        self._forward = params.increment == INCREMENT_FORWARD
        self._inv_h = 1.0 / params.h
        self.x_r = params.x_start
        self.y_r = params.y_start
        self.v_r = 0.0
        self.theta_r = params.initial_heading()
        self.e_x = 0.0
        self.e_y = 0.0

    def initialize(self, x, y, theta):
        """Outputs before the first sample, from the robot's initial pose."""
        self.e_x = self.x_r - x
        self.e_y = self.y_r - y
        self.theta_r = nearest_branch(self.theta_r, theta)

    def precompute(self, n_samples=MAX_PRECOMPUTED):
        """Compute the reference off-line, as the paper does: up to ``n_samples`` samples or the goal.

        The samples depend on the field, the start, the goal, the speed and h alone: a loop made
        with the same ones (a parameter sweep over anything else, in one process) takes a copy of
        the samples computed before, and the reference's end state, instead of computing them
        again: the same numbers to the bit.
        """
        n = min(n_samples, MAX_PRECOMPUTED)
        p = self.params
        # repr tells -0.0 from 0.0, which equality does not
        key = repr((p.sources, p.x_start, p.y_start, p.x_goal, p.y_goal, p.speed, p.h, n))
        ref = self.reference
        if type(ref) is not ReferenceTrajectory:  # another reference (a subclass's) is not the key's alone
            self._extend(n)
            return
        done = _PRECOMPUTED.pop(key, None)
        if done is None:
            self._extend(n)
            done = (array("d", self._xs), array("d", self._ys), ref.x, ref.y, ref.at_goal, ref.stalled)
        else:
            self._xs, self._ys = array("d", done[0]), array("d", done[1])
            ref.x, ref.y, ref.at_goal, ref.stalled = done[2:]
        _PRECOMPUTED[key] = done  # the most recent last
        while len(_PRECOMPUTED) > PRECOMPUTED_CACHE:
            del _PRECOMPUTED[next(iter(_PRECOMPUTED))]

    def _extend(self, k):
        """Make sure sample k exists unless the reference has stopped (goal or stagnation point)."""
        ref = self.reference
        xs, ys = self._xs, self._ys
        while len(xs) <= k and not (ref.at_goal or ref.stalled):
            x, y = ref.advance()
            xs.append(x)
            ys.append(y)

    def reference_point(self, k):
        """The reference sample (x_r,k, y_r,k); it stays at the goal once there."""
        xs = self._xs
        if k >= len(xs):
            self._extend(k)
            if k >= len(xs):
                return xs[-1], self._ys[-1]
        return xs[k], self._ys[k]

    def step(self, t, x, y, theta):
        """One sample at time ``t`` from the robot's pose; returns (x_r, y_r, v_r, theta_r, e_x, e_y)."""
        p = self.params
        k = self._k
        self._k = k + 1
        x_r, y_r = self.reference_point(k)
        if self._forward:
            x_n, y_n = self.reference_point(k + 1)
            dx = x_n - x_r
            dy = y_n - y_r
        elif k:
            x_p, y_p = self.reference_point(k - 1)
            dx = x_r - x_p
            dy = y_r - y_p
        else:
            dx = dy = 0.0
        e_x = x_r - x
        e_y = y_r - y
        error = math.hypot(e_x, e_y)
        if not error <= p.max_tracking_error:  # also catches a non-finite pose
            raise TrackingError(
                f"tracking error {error:.4g} m at t = {t:g} s exceeds max_tracking_error = "
                f"{p.max_tracking_error:g} m: the outer loop (3)-(6) diverged"
            )
        inv_h = self._inv_h
        xh = (dx if abs(e_x) <= p.eps_x else e_x) * inv_h  # (3)
        yh = (dy if abs(e_y) <= p.eps_y else e_y) * inv_h  # (4)
        v_r = math.hypot(xh, yh)  # (5)
        if v_r > 0.0:
            self.theta_r = nearest_branch(math.atan2(yh, xh), theta)  # (6)
        self.x_r = x_r
        self.y_r = y_r
        self.v_r = v_r
        self.e_x = e_x
        self.e_y = e_y
        return x_r, y_r, v_r, self.theta_r, e_x, e_y

    def get_state(self):
        """What the next sample depends on beyond the parameters, as plain data.

        The reference samples are not part of it: they are a function of the parameters
        and of k alone, and the loop recomputes them (:meth:`precompute`, on-line beyond).
        """
        return (self._k, self.x_r, self.y_r, self.v_r, self.theta_r, self.e_x, self.e_y)

    def set_state(self, state):
        """Restore what :meth:`get_state` returned."""
        k, x_r, y_r, v_r, theta_r, e_x, e_y = state
        if not (isinstance(k, int) and k >= 0):
            raise ValueError(f"sample index k = {k!r} is not allowed: it must be a whole number >= 0")
        floats = tuple(float(v) for v in (x_r, y_r, v_r, theta_r, e_x, e_y))
        self._k = k
        self.x_r, self.y_r, self.v_r, self.theta_r, self.e_x, self.e_y = floats
