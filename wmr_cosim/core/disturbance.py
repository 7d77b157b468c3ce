"""Piecewise-constant disturbance inputs d1, d2, eq. (20).

The paper's disturbances are sums of shifted unit steps::

    d_i(t) = delta_i [s(t-110) - s(t-220) - s(t-440) + s(t-550) + s(t-770) - s(t-880)]   (20)

Here a profile is ``d(t) = delta * sum_j w_j s(t - t_j)`` with switching times t_j
and step weights w_j; eq. (20) is ``w = (1, -1, -1, 1, 1, -1)``.  A switching time
counts as reached when ``t >= t_j - tol`` with a tolerance of about 1e-9 of the time
scale, so that a host which accumulates its communication points (0.1 + 0.1 + ...)
switches at the same sample as one that multiplies them.

Standard library only: this module travels inside the disturbance FMU.
"""

from bisect import bisect_right
from dataclasses import dataclass

from .errors import ParameterError, require_finite
from . import paper_case

__all__ = ["DisturbanceProfile", "unit_step", "TIME_TOLERANCE"]

TIME_TOLERANCE = 1e-9  # relative to max(1 s, |t_j|)


def unit_step(t, t_switch):
    """The unit step s(t - t_switch), 1 from the switching time on."""
    return 1.0 if t >= t_switch - TIME_TOLERANCE * max(1.0, abs(t_switch)) else 0.0


@dataclass(frozen=True)
class DisturbanceProfile:
    """``d(t) = delta * sum_j weights[j] s(t - times[j])``; default: eq. (20) for d1."""

    delta: float = paper_case.DELTA1
    times: tuple = paper_case.SWITCHING_TIMES
    weights: tuple = paper_case.STEP_WEIGHTS

    def __post_init__(self):
        object.__setattr__(self, "delta", require_finite("delta", self.delta))
        times = tuple(require_finite(f"t_{j}", t) for j, t in enumerate(self.times, start=1))
        weights = tuple(require_finite(f"w_{j}", w) for j, w in enumerate(self.weights, start=1))
        if len(times) != len(weights):
            raise ParameterError(f"{len(times)} switching times but {len(weights)} step weights: they must pair up")
        if any(b < a for a, b in zip(times, times[1:])):
            raise ParameterError(f"switching times {times} are not allowed: they must not decrease")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "weights", weights)
        # The profile is a staircase: level j holds once j steps are reached.
        thresholds = tuple(t_j - TIME_TOLERANCE * max(1.0, abs(t_j)) for t_j in times)
        levels = [0.0]
        total = 0.0
        for w in weights:
            total += w
            levels.append(self.delta * total)
        object.__setattr__(self, "_thresholds", thresholds)
        object.__setattr__(self, "_levels", tuple(levels))

    def __call__(self, t):
        """Value at time ``t``."""
        return self._levels[bisect_right(self._thresholds, t)]
