"""Reference case of the pedestrians FMU: the default people over 1200 s."""

from ...core.pedestrians import MAX_PEOPLE, Pedestrians
from ..reference import ReferenceCase, default_core, sample_time

_OUTPUTS = tuple(f"p{i}_{q}" for i in range(1, MAX_PEOPLE + 1) for q in ("x", "y", "vx", "vy"))


def reference_case():
    """The people of the default parameters every 5 s; after doStep(t_k, h) their state at t_k+1."""
    people = Pedestrians(default_core("pedestrians"))
    h, n = 5.0, 240
    idle = (0.0,) * (4 * (MAX_PEOPLE - len(people)))

    def row(k):
        t = sample_time(k, h)
        return (t,) + tuple(v for state in people.states(t) for v in state) + idle

    return ReferenceCase("wmr_pedestrians", 0.0, sample_time(n, h), h, None, (_OUTPUTS, [row(k) for k in range(n + 1)]))
