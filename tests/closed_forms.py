"""Closed forms the FMUs are checked against, written out independently of the core."""

import math


def lag_integrator_step(t, k, u, T):
    """Output of k/(s (1 + T s)) from rest for an input step u: k u (t - T (1 - e^{-t/T}))."""
    return k * u * (t - T * (1.0 - math.exp(-t / T)))


def eq20(delta, t):
    """The disturbance (20): delta [s(t-110) - s(t-220) - s(t-440) + s(t-550) + s(t-770) - s(t-880)]."""
    s = lambda t0: 1.0 if t >= t0 else 0.0  # noqa: E731
    return delta * (s(110) - s(220) - s(440) + s(550) + s(770) - s(880))
