"""The disturbance component: two piecewise-constant signals, eq. (20) by default."""

from ...core import paper_case
from ...core.disturbance import DisturbanceProfile
from ...core.errors import require_integer_range
from ..interface import Block, Component, integer_parameter, parameter, real_output

__all__ = ["COMPONENT", "DisturbanceBlock", "MAX_STEPS"]

# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: the paper case's 1200 s, with all six switching times of (20).
_STOP_TIME = 1200.0
MAX_STEPS = 8
_DESCRIPTION = (
    "Disturbance source: d_i(t) = delta_i * sum_j w_j sigma(t - t_j), i = 1, 2, with shared switching "
    "times t_j and step weights w_j; the defaults are eq. (20) of the paper. A piecewise-constant "
    "(discrete) source: the value read after doStep(t, h) is d(t), held over [t, t + h)."
)


def _step_slots():
    slots = []
    for j in range(1, MAX_STEPS + 1):
        used = j <= len(paper_case.SWITCHING_TIMES)
        t_j = paper_case.SWITCHING_TIMES[j - 1] if used else 0.0
        w_j = paper_case.STEP_WEIGHTS[j - 1] if used else 0.0
        slots += [
            parameter(f"t_{j}", t_j, "s", f"switching time of step {j} (used when n_steps >= {j})"),
            parameter(f"w_{j}", w_j, "1", f"weight of step {j}: d jumps by w_{j} delta at t_{j}"),
        ]
    return tuple(slots)


_VARIABLES = (
    real_output("d1", "1", "disturbance input d1 of the plant", "discrete"),
    real_output("d2", "1", "disturbance input d2 of the plant", "discrete"),
    parameter("delta1", paper_case.DELTA1, "1", "amplitude delta_1 of d1"),
    parameter("delta2", paper_case.DELTA2, "1", "amplitude delta_2 of d2"),
    integer_parameter("n_steps", len(paper_case.SWITCHING_TIMES), 0, MAX_STEPS, "number of step slots used"),
) + _step_slots()



class DisturbanceBlock(Block):
    """Two :class:`~wmr_cosim.core.disturbance.DisturbanceProfile`: after a step from t, d1(t) and d2(t)."""

    @staticmethod
    def core(values):
        """``(DisturbanceProfile for d1, DisturbanceProfile for d2)`` from parameter values."""
        n = require_integer_range("n_steps", values["n_steps"], 0, MAX_STEPS)
        times = tuple(values[f"t_{j}"] for j in range(1, n + 1))
        weights = tuple(values[f"w_{j}"] for j in range(1, n + 1))
        return (DisturbanceProfile(values["delta1"], times, weights),
                DisturbanceProfile(values["delta2"], times, weights))

    def __init__(self, values, start_time):
        self.d1, self.d2 = self.core(values)
        self.held = (self.d1(start_time), self.d2(start_time))

    def outputs(self):
        return self.held

    def advance(self, t, h, inputs):
        self.held = (self.d1(t), self.d2(t))
        return self.held


COMPONENT = Component("disturbance", _DESCRIPTION, _VARIABLES, DisturbanceBlock, _STOP_TIME, sampled=False)
