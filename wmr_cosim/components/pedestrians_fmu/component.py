"""The pedestrians component of the Intelligent Space: up to eight people walking piecewise-linear paths.

Person i walks from waypoint 1 at ``p<i>_start_time`` through its first ``p<i>_n_waypoints``
waypoints at ``p<i>_speed``, standing ``p<i>_pause<m>`` seconds at waypoint m before walking on,
and stands at the last one (:mod:`wmr_cosim.core.pedestrians`, positions in closed form).  A
continuous source, like the plant: the outputs read after ``doStep(t, h)`` are the people's
positions and velocities at t + h.  Its defaults are the two people of the scenario
(:data:`wmr_cosim.core.intelligent_space.PEOPLE`).
"""

from ...core.errors import require_integer_range
from ...core.intelligent_space import PEOPLE
from ...core.pedestrians import MAX_PEOPLE, Pedestrians, PersonPath
from ..interface import Block, Component, integer_parameter, parameter, real_output

__all__ = ["COMPONENT", "PedestriansBlock", "MAX_WAYPOINTS", "parameter_values"]

MAX_WAYPOINTS = 4  # per person in the FMU (the core takes any number)
# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: the scenario's 1200 s, both walks whole.
_STOP_TIME = 1200.0
_DESCRIPTION = (
    f"Up to {MAX_PEOPLE} people walking piecewise-linear paths of up to {MAX_WAYPOINTS} waypoints at given "
    "speeds, with pauses at the waypoints, standing at the last one. Outputs each person's position and "
    "velocity; a continuous source: the values read after doStep(t, h) are those at t + h. People beyond "
    "n_people stand at (0, 0)."
)


def parameter_values(people):
    """The FMU's parameter values for a sequence of :class:`PersonPath` (one speed each)."""
    if len(people) > MAX_PEOPLE:
        raise ValueError(f"{len(people)} people: the FMU has {MAX_PEOPLE} slots")
    values = {"n_people": len(people)}
    for i in range(1, MAX_PEOPLE + 1):
        person = people[i - 1] if i <= len(people) else None
        points = person.waypoints if person else ((0.0, 0.0),)
        if len(points) > MAX_WAYPOINTS or (person and len(set(person.speeds)) > 1):
            raise ValueError(f"person {i}: the FMU takes {MAX_WAYPOINTS} waypoints and one speed")
        pauses = person.pauses if person else ()
        values.update({f"p{i}_n_waypoints": len(points), f"p{i}_speed": person.speeds[0] if person and person.speeds
                       else 1.0, f"p{i}_start_time": person.start_time if person else 0.0})
        for m in range(1, MAX_WAYPOINTS + 1):
            x, y = points[m - 1] if m <= len(points) else (0.0, 0.0)
            values.update({f"p{i}_x{m}": x, f"p{i}_y{m}": y})
            if m < MAX_WAYPOINTS:
                values[f"p{i}_pause{m}"] = pauses[m - 1] if m <= len(pauses) else 0.0
    return values


def _person_slots(defaults):
    slots = []
    for i in range(1, MAX_PEOPLE + 1):
        slots += [
            integer_parameter(f"p{i}_n_waypoints", defaults[f"p{i}_n_waypoints"], 1, MAX_WAYPOINTS,
                              f"waypoints of person {i} used (person {i} walks when n_people >= {i})"),
            parameter(f"p{i}_speed", defaults[f"p{i}_speed"], "m/s", f"walking speed of person {i}, > 0"),
            parameter(f"p{i}_start_time", defaults[f"p{i}_start_time"], "s",
                      f"when person {i} leaves waypoint 1 (standing there before)"),
        ]
        for m in range(1, MAX_WAYPOINTS + 1):
            slots += [
                parameter(f"p{i}_x{m}", defaults[f"p{i}_x{m}"], "m", f"waypoint {m} of person {i}, x"),
                parameter(f"p{i}_y{m}", defaults[f"p{i}_y{m}"], "m", f"waypoint {m} of person {i}, y"),
            ]
            if m < MAX_WAYPOINTS:
                slots.append(parameter(f"p{i}_pause{m}", defaults[f"p{i}_pause{m}"], "s",
                                       f"seconds person {i} stands at waypoint {m} before walking on, >= 0"))
    return tuple(slots)


def _outputs():
    outputs = []
    for i in range(1, MAX_PEOPLE + 1):
        outputs += [
            real_output(f"p{i}_x", "m", f"position x of person {i}", "continuous"),
            real_output(f"p{i}_y", "m", f"position y of person {i}", "continuous"),
            real_output(f"p{i}_vx", "m/s", f"velocity x of person {i}", "continuous"),
            real_output(f"p{i}_vy", "m/s", f"velocity y of person {i}", "continuous"),
        ]
    return tuple(outputs)


_DEFAULTS = parameter_values(PEOPLE)
_VARIABLES = _outputs() + (
    integer_parameter("n_people", _DEFAULTS["n_people"], 0, MAX_PEOPLE, "number of people walking"),
) + _person_slots(_DEFAULTS)


class PedestriansBlock(Block):
    """:class:`~wmr_cosim.core.pedestrians.Pedestrians`: after a step from t over h, the people at t + h."""

    @staticmethod
    def core(values):
        """The :class:`PersonPath` of each person walking, from parameter values (validates them)."""
        n = require_integer_range("n_people", values["n_people"], 0, MAX_PEOPLE)
        people = []
        for i in range(1, n + 1):
            k = require_integer_range(f"p{i}_n_waypoints", values[f"p{i}_n_waypoints"], 1, MAX_WAYPOINTS)
            people.append(PersonPath(
                waypoints=tuple((values[f"p{i}_x{m}"], values[f"p{i}_y{m}"]) for m in range(1, k + 1)),
                speeds=values[f"p{i}_speed"], start_time=values[f"p{i}_start_time"],
                pauses=tuple(values[f"p{i}_pause{m}"] for m in range(1, k)), name=f"person {i}"))
        return tuple(people)

    def __init__(self, values, start_time):
        self.people = Pedestrians(self.core(values))
        self._idle = (0.0,) * (4 * (MAX_PEOPLE - len(self.people)))
        self.held = self._at(start_time)

    def _at(self, t):
        return tuple(v for state in self.people.states(t) for v in state) + self._idle

    def outputs(self):
        return self.held

    def advance(self, t, h, inputs):
        self.held = self._at(t + h)
        return self.held


COMPONENT = Component("pedestrians", _DESCRIPTION, _VARIABLES, PedestriansBlock, _STOP_TIME, sampled=False)
