"""On-line planning in the Intelligent Space: the field (8)-(10) re-formed at every sample.

The paper computes the reference off-line in a fixed field (:class:`~.planner.OuterLoop`,
unchanged).  On-line, at every sample k the field is formed from the fixed obstacles, the goal
(9) and the people the space tracks, each person at its measured position c and at positions
predicted by constant velocity over the horizon tau (SPEC section 8)::

    c_i,j = c_i + v_i tau j/n,   j = 0 .. n   (n = prediction_points, the strength split evenly)

and the reference point takes one sample of (10) in that field (the same Runge-Kutta step as
off-line, :class:`~.potential_field.ReferenceTrajectory`).  The outer loop (3)-(6) then runs as
off-line, on the measured pose the positioning gives.

How a person repels (``person_model``):

* :data:`PERSON_CIRCLE` (default): a circular obstacle of radius a in the potential flow.
  The fixed field near the person is nearly uniform, W = rho_0(c) (complex u + i v); by the
  circle theorem (Milne-Thomson) the doublet ``conj(-a^2 W / (z - c)^2)`` added to it makes the
  circle |z - c| = a a field line, so a reference outside it stays outside, and the field
  outside is again harmonic (no new minima).  The doublet decays as 1/r^2: far from the person
  the paper's path is unchanged, and it comes back to it behind the person.  A reference that
  finds itself inside a circle (a person walking onto it) moves straight out of it.
* :data:`PERSON_SOURCE`: the paper's obstacle (9) with a fixed strength q.  In a locally uniform
  field G its stagnation point lies q/|G| upstream (a Rankine half-body), but its 1/r field
  reaches far: it displaces every field line downstream by up to pi q/|G| on each side and
  keeps the path away from the paper's long after the person.  It is the other reading of
  SPEC section 8, kept for comparison.

Like every potential field, a person standing exactly on the reference's way stops it at a
stagnation point until the person moves (the reference waits there).

Standard library only: this module travels inside the planner FMU.
"""

import math
from dataclasses import dataclass

from .errors import ParameterError, require_finite, require_integer_range
from .planner import INCREMENT_BACKWARD, OuterLoop
from .potential_field import ReferenceTrajectory, Source, field

__all__ = [
    "PERSON_SOURCE",
    "PERSON_CIRCLE",
    "OnlineParameters",
    "OnlineReference",
    "OnlineOuterLoop",
    "person_terms",
]

PERSON_SOURCE = 0  # the paper's point source (9), strength person_q
PERSON_CIRCLE = 1  # a circle of radius person_radius in the flow (circle theorem)
MAX_PREDICTION_POINTS = 20


@dataclass(frozen=True)
class OnlineParameters:
    """How people enter the on-line field (module docstring).

    Attributes
    ----------
    person_model : int
        :data:`PERSON_CIRCLE` (1) or :data:`PERSON_SOURCE` (0).
    person_radius : float
        a (m), the circle a person's field keeps the reference out of (circle model).
    person_q : float
        q (m2/s), a person's strength (source model).
    horizon : float
        tau (s), how far ahead the people's motion is predicted.
    prediction_points : int
        n, predicted positions per person besides the measured one (0: no prediction).
    """

    person_model: int = PERSON_CIRCLE
    person_radius: float = 1.0
    person_q: float = 0.05
    horizon: float = 2.0
    prediction_points: int = 1

    def __post_init__(self):
        object.__setattr__(self, "person_model", require_integer_range("person_model", self.person_model, 0, 1))
        object.__setattr__(self, "person_radius", _require_positive_model(self, "person_radius", PERSON_CIRCLE))
        object.__setattr__(self, "person_q", _require_positive_model(self, "person_q", PERSON_SOURCE))
        horizon = require_finite("horizon", self.horizon)
        if horizon < 0.0:
            raise ParameterError(f"horizon = {horizon:g} s is not allowed: it must be >= 0")
        object.__setattr__(self, "horizon", horizon)
        object.__setattr__(self, "prediction_points",
                           require_integer_range("prediction_points", self.prediction_points, 0, MAX_PREDICTION_POINTS))


def _require_positive_model(params, name, model):
    value = require_finite(name, getattr(params, name))
    if not value > 0.0:
        which = "circle" if model == PERSON_CIRCLE else "source"
        raise ParameterError(f"{name} = {value:g} is not allowed: it must be > 0 (person_model {model}, {which})")
    return value


def person_terms(fixed_sources, people, online):
    """What the people add to the field, from ``(x, y, vx, vy)`` as the space measures them.

    Returns ``(sources, doublets, circles)``: point sources (9) (source model); doublets
    ``(cx, cy, wx, wy, a2)`` with the fixed field (wx, wy) at the person and the share a2 of
    a^2 (circle model); and the circles ``(cx, cy, a)`` at the measured positions.
    """
    n = online.prediction_points
    leads = [online.horizon * j / n for j in range(1, n + 1)]
    sources = []
    doublets = []
    circles = []
    share = 1.0 / (n + 1)
    for x, y, vx, vy in people:
        points = [(x, y)] + [(x + vx * lead, y + vy * lead) for lead in leads]
        if online.person_model == PERSON_SOURCE:
            sources.extend(Source(px, py, online.person_q * share) for px, py in points)
            continue
        a = online.person_radius
        circles.append((x, y, a))
        for px, py in points:
            wx, wy = field(fixed_sources, px, py)
            if math.isfinite(wx) and math.isfinite(wy):
                doublets.append((px, py, wx, wy, a * a * share))
    return tuple(sources), tuple(doublets), tuple(circles)


class OnlineReference(ReferenceTrajectory):
    """The reference point of (10) in the field of the fixed sources and the people (:func:`person_terms`)."""

    def __init__(self, sources, start, goal, speed, h):
        super().__init__(sources, start, goal, speed, h)
        self.fixed = self.sources
        self.doublets = ()
        self.circles = ()

    def set_people(self, sources, doublets, circles):
        """The people's terms for the coming samples."""
        self.sources = self.fixed + tuple(sources)
        self.doublets = doublets
        self.circles = circles
        self.stalled = False  # a stagnation point among people lasts only while they stand

    def _direction(self, x, y):
        for cx, cy, a in self.circles:
            dx = x - cx
            dy = y - cy
            r = math.hypot(dx, dy)
            if 0.0 < r < a:
                return dx / r, dy / r  # inside a person's circle: straight out
        rx, ry = field(self.sources, x, y)
        for cx, cy, wx, wy, a2 in self.doublets:
            # conj(-a^2 W / (z - c)^2), the circle theorem's image of the uniform field W, in reals:
            # (z - c)^2 = A + iB, W / (A + iB) = W (A - iB) / (A^2 + B^2)
            dx = x - cx
            dy = y - cy
            A = dx * dx - dy * dy
            B = 2.0 * dx * dy
            k = a2 / (A * A + B * B)
            rx -= k * (wx * A + wy * B)
            ry += k * (wy * A - wx * B)
        norm = math.hypot(rx, ry)
        if norm == 0.0 or not math.isfinite(norm):
            return 0.0, 0.0
        return rx / norm, ry / norm


class OnlineOuterLoop(OuterLoop):
    """The planner of Fig. 3 with the reference computed on-line among moving people.

    Parameters
    ----------
    params : PlannerParameters
        As off-line; the increment must be the backward one (0), the only one known on-line.
    online : OnlineParameters

    The outputs and :meth:`step`'s return are those of :class:`~.planner.OuterLoop`.
    """

    def __init__(self, params, online=OnlineParameters()):
        if params.increment != INCREMENT_BACKWARD:
            raise ParameterError(
                f"increment = {params.increment!r} is not allowed on-line: the coming motion of the "
                f"reference depends on the people's future; use increment = 0 (x_r,k - x_r,k-1)"
            )
        super().__init__(params)
        self.online = online
        self._fixed = params.sources
        self.reference = OnlineReference(
            params.sources, (params.x_start, params.y_start), (params.x_goal, params.y_goal), params.speed, params.h
        )
        self._people = ()
        self._index = 0  # the reference holds sample _index at (x, y), the one before at _previous
        self._previous = (params.x_start, params.y_start)

    def precompute(self, n_samples=0):
        """Nothing to compute ahead: the field is known one sample at a time."""

    def reference_point(self, k):
        ref = self.reference
        if k == self._index + 1:
            self._previous = (ref.x, ref.y)
            ref.set_people(*person_terms(self._fixed, self._people, self.online))
            ref.advance()
            self._index = k
        elif k == self._index - 1:
            return self._previous
        elif k != self._index:
            raise ValueError(f"reference sample {k} asked at sample {self._index}: on-line, samples come in order")
        return ref.x, ref.y

    def step(self, t, x, y, theta, people=()):
        """One sample at t from the measured pose and the people ``(x, y, vx, vy)``; as OuterLoop.step."""
        self._people = tuple(people)
        return super().step(t, x, y, theta)

    def get_state(self):
        """The outer loop's state and the reference point's: plain (JSON-able) data."""
        ref = self.reference
        return {
            "outer_loop": list(super().get_state()),
            "reference": [self._index, ref.x, ref.y, self._previous[0], self._previous[1], int(ref.at_goal)],
        }

    def set_state(self, state):
        """Restore what :meth:`get_state` returned (also after a JSON round trip)."""
        loop = list(state["outer_loop"])
        index, x, y, px, py, at_goal = state["reference"]
        if not (isinstance(index, int) and index >= 0):
            raise ValueError(f"reference sample index {index!r} is not allowed: it must be a whole number >= 0")
        super().set_state(tuple(loop))
        ref = self.reference
        ref.x, ref.y = float(x), float(y)
        ref.at_goal = bool(at_goal)
        ref.stalled = False
        self._index = index
        self._previous = (float(px), float(py))
