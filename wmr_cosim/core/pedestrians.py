"""People walking in the Intelligent Space: piecewise-linear paths at constant speeds.

Person i starts at its first waypoint at ``start_time`` and walks each segment w_m -> w_m+1 at
that segment's speed, standing ``pauses[m]`` seconds at waypoint w_m first (pause 0 at the first
waypoint means it leaves at ``start_time``).  Before it starts and after its last waypoint it
stands still.  Position and velocity are exact closed forms of t (docs/intelligent_space.md)::

    p(t) = w_m + (t - t_m) s_m (w_m+1 - w_m) / |w_m+1 - w_m|   for t_m <= t < t_m + |w_m+1 - w_m| / s_m

The velocity is that of the segment being walked (right-continuous at the waypoints), zero
while standing.  The model has no state: its outputs are functions of t alone.

Standard library only: this module travels inside the pedestrians FMU.
"""

import math
from bisect import bisect_right
from dataclasses import dataclass

from .disturbance import TIME_TOLERANCE
from .errors import ParameterError, require_finite, require_positive

__all__ = ["MAX_PEOPLE", "MAX_WAYPOINTS", "PersonPath", "Pedestrians"]

MAX_PEOPLE = 8
MAX_WAYPOINTS = 8  # per person, as an FMU declares them (the core takes any number)


@dataclass(frozen=True)
class PersonPath:
    """One person's walk.

    Attributes
    ----------
    waypoints : tuple of (x, y)
        At least one (a person standing there); consecutive waypoints must differ.
    speeds : float or tuple of float
        Walking speed (m/s), one for all segments or one per segment.
    start_time : float
        When the person leaves the first waypoint (s); standing there before.
    pauses : tuple of float
        Seconds standing at each waypoint before walking on (one per waypoint but the last,
        or empty: no pauses).
    name : str
        How results and the clearance name the person.
    """

    waypoints: tuple
    speeds: object = 1.0
    start_time: float = 0.0
    pauses: tuple = ()
    name: str = "person"

    def __post_init__(self):
        name = self.name
        points = []
        for m, w in enumerate(self.waypoints, start=1):
            try:
                wx, wy = w
            except (TypeError, ValueError):
                raise ParameterError(f"{name} waypoint {m} = {w!r} is not allowed: it must be (x, y)")
            points.append((require_finite(f"{name} waypoint {m} x", wx), require_finite(f"{name} waypoint {m} y", wy)))
        if not points:
            raise ParameterError(f"{name} has no waypoints: give at least one (x, y)")
        n_seg = len(points) - 1
        for m in range(n_seg):
            if points[m] == points[m + 1]:
                raise ParameterError(
                    f"{name} waypoints {m + 1} and {m + 2} are both at {points[m]}: consecutive waypoints must "
                    f"differ (stand there with a pause instead)"
                )
        if isinstance(self.speeds, (int, float)):
            speeds = (self.speeds,) * n_seg
        else:
            speeds = tuple(self.speeds)
            if len(speeds) != n_seg:
                raise ParameterError(f"{name} has {n_seg} segments but {len(speeds)} speeds: give one speed or one per segment")
        speeds = tuple(require_positive(f"{name} speed {m}", s) for m, s in enumerate(speeds, start=1))
        pauses = tuple(self.pauses)
        if pauses and len(pauses) != n_seg:
            raise ParameterError(
                f"{name} has {len(pauses)} pauses for {n_seg + 1} waypoints: give one per waypoint but the last, or none"
            )
        pauses = tuple(require_finite(f"{name} pause {m}", d) for m, d in enumerate(pauses, start=1)) or (0.0,) * n_seg
        for m, d in enumerate(pauses, start=1):
            if d < 0.0:
                raise ParameterError(f"{name} pause {m} = {d:g} s is not allowed: it must be >= 0")
        object.__setattr__(self, "waypoints", tuple(points))
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "pauses", pauses)
        object.__setattr__(self, "start_time", require_finite(f"{name} start_time", self.start_time))
        # Segment m is walked over [departures[m], arrivals[m]].
        departures = []
        arrivals = []
        t = self.start_time
        for m in range(n_seg):
            t += pauses[m]
            departures.append(t)
            (ax, ay), (bx, by) = points[m], points[m + 1]
            t += math.hypot(bx - ax, by - ay) / speeds[m]
            arrivals.append(t)
        object.__setattr__(self, "_departures", tuple(departures))
        object.__setattr__(self, "_arrivals", tuple(arrivals))
        # A departure or arrival counts as reached within TIME_TOLERANCE of its time, as a disturbance's
        # switching time does (20): a host that accumulates its time (0.1 + 0.1 + ...) sees it at the
        # same communication point as one that multiplies.
        early = [t - TIME_TOLERANCE * max(1.0, abs(t)) for t in (*departures, *arrivals)]
        object.__setattr__(self, "_reached_departures", tuple(early[:len(departures)]))
        object.__setattr__(self, "_reached_arrivals", tuple(early[len(departures):]))

    @property
    def end_time(self):
        """When the person reaches the last waypoint (and stands from then on)."""
        return self._arrivals[-1] if self._arrivals else self.start_time

    def state(self, t):
        """``(x, y, vx, vy)`` at time t."""
        points = self.waypoints
        m = bisect_right(self._reached_departures, t) - 1  # last segment begun by t
        if m < 0:
            return points[0][0], points[0][1], 0.0, 0.0
        (ax, ay), (bx, by) = points[m], points[m + 1]
        if t >= self._reached_arrivals[m]:
            return bx, by, 0.0, 0.0  # arrived: standing (pausing, or at the end)
        length = math.hypot(bx - ax, by - ay)
        ux = (bx - ax) / length
        uy = (by - ay) / length
        s = self.speeds[m]
        walked = (t - self._departures[m]) * s
        return ax + walked * ux, ay + walked * uy, s * ux, s * uy

    def position(self, t):
        """``(x, y)`` at time t."""
        return self.state(t)[:2]

    def velocity(self, t):
        """``(vx, vy)`` at time t."""
        return self.state(t)[2:]


class Pedestrians:
    """Up to :data:`MAX_PEOPLE` people; their positions and velocities at time t.

    Parameters
    ----------
    people : sequence of PersonPath
    """

    def __init__(self, people):
        people = tuple(people)
        if len(people) > MAX_PEOPLE:
            raise ParameterError(f"{len(people)} people are not allowed: at most {MAX_PEOPLE}")
        for p in people:
            if not isinstance(p, PersonPath):
                raise ParameterError(f"{p!r} is not a PersonPath")
        self.people = people

    def __len__(self):
        return len(self.people)

    def states(self, t):
        """One ``(x, y, vx, vy)`` per person at time t."""
        return [p.state(t) for p in self.people]

    def positions(self, t):
        """One ``(x, y)`` per person at time t."""
        return [p.position(t) for p in self.people]

    def velocities(self, t):
        """One ``(vx, vy)`` per person at time t."""
        return [p.velocity(t) for p in self.people]

    def get_state(self):
        """Nothing: the outputs are functions of t alone."""
        return {}

    def set_state(self, state):
        """Accept what :meth:`get_state` returned."""
        if state:
            raise ValueError(f"the pedestrians have no state, got {state!r}")
