"""Reference filters RF-1, RF-2: eqs. (15) and (16), continuous and sampled.

(15) cancels the zero of the closed loop (13)::

    H_RF(s) = 1 / (1 + beta T_sigma s)

(16) cancels the zero and the complex pole pair of (13)::

    H_RF(s) = (1 + (beta - sqrt(beta)) T_sigma s + beta T_sigma^2 s^2)
              / ((1 + beta T_sigma s) (1 + (beta - sqrt(beta) - 1) T_sigma s))

so that with (16) the loop from the unfiltered reference is
``1 / ((1 + sqrt(beta) T_sigma s) (1 + (beta - sqrt(beta) - 1) T_sigma s))``.
The second time constant of (16) is positive only for
``beta > ((1 + sqrt(5)) / 2)^2 = 2.618...``; below that (16) is unstable and is
refused.

Sampling: the filter input (the planner's reference) is held between samples, so
each filter is discretised exactly by zero-order hold.  Both filters are a
feedthrough D plus first-order lags ``c_i / (1 + tau_i s)`` (partial fractions);
each lag becomes ``x_{k+1} = a_i x_k + (1 - a_i) r_k`` with ``a_i = exp(-h / tau_i)``
and the output is ``r~_k = D r_k + sum_i c_i x_{i,k}``.  The state starts at the first
reference sample (docs/cosimulation.md), so ``r~_0 = r_0``.

Standard library only: this module travels inside the PI-FC FMU.
"""

import math

from .errors import ParameterError, require_greater, require_positive

__all__ = [
    "REF_FILTER_NONE",
    "REF_FILTER_15",
    "REF_FILTER_16",
    "REF_FILTER_NAMES",
    "GOLDEN_RATIO_SQUARED",
    "reference_filter_15",
    "reference_filter_16",
    "reference_filter_tf",
    "DiscreteReferenceFilter",
    "discrete_reference_filter",
]

REF_FILTER_NONE = 0
REF_FILTER_15 = 1
REF_FILTER_16 = 2
REF_FILTER_NAMES = {REF_FILTER_NONE: "none", REF_FILTER_15: "15", REF_FILTER_16: "16"}

GOLDEN_RATIO_SQUARED = ((1.0 + math.sqrt(5.0)) / 2.0) ** 2  # smallest beta for (16)


def reference_filter_15(beta, T_sigma):
    """Filter (15) as ``(num, den)`` coefficients in descending powers of s."""
    beta = require_greater("beta", beta, 1.0)
    T_sigma = require_positive("T_sigma", T_sigma)
    return (1.0,), (beta * T_sigma, 1.0)


def _second_time_constant_16(beta, T_sigma):
    c = beta - math.sqrt(beta) - 1.0
    if not c > 0.0:
        raise ParameterError(
            f"beta = {beta:g} is not allowed with reference filter (16): it needs "
            f"beta > {GOLDEN_RATIO_SQUARED:.4f} so that (beta - sqrt(beta) - 1) T_sigma > 0"
        )
    return c * T_sigma


def reference_filter_16(beta, T_sigma):
    """Filter (16) as ``(num, den)`` coefficients in descending powers of s."""
    beta = require_greater("beta", beta, 1.0)
    T_sigma = require_positive("T_sigma", T_sigma)
    tau1 = beta * T_sigma
    tau2 = _second_time_constant_16(beta, T_sigma)
    num = (beta * T_sigma**2, (beta - math.sqrt(beta)) * T_sigma, 1.0)
    den = (tau1 * tau2, tau1 + tau2, 1.0)
    return num, den


def reference_filter_tf(kind, beta, T_sigma):
    """``(num, den)`` of filter ``kind`` (0 none, 1 eq. 15, 2 eq. 16)."""
    if kind == REF_FILTER_NONE:
        return (1.0,), (1.0,)
    if kind == REF_FILTER_15:
        return reference_filter_15(beta, T_sigma)
    if kind == REF_FILTER_16:
        return reference_filter_16(beta, T_sigma)
    raise ParameterError(f"ref_filter = {kind!r} is not allowed: it must be 0 (none), 1 (eq. 15) or 2 (eq. 16)")


class DiscreteReferenceFilter:
    """Feedthrough plus first-order lags, sampled exactly (zero-order hold).

    Parameters
    ----------
    feedthrough : float
        D, the high-frequency gain.
    sections : sequence of (c_i, tau_i)
        Gains and time constants (s) of the lags ``c_i / (1 + tau_i s)``.
    h : float
        Sampling period (s).
    """

    def __init__(self, feedthrough, sections, h):
        self.feedthrough = float(feedthrough)
        self.gains = tuple(float(c) for c, _ in sections)
        self.poles = tuple(math.exp(-h / tau) for _, tau in sections)
        self._sections = tuple((c, a, 1.0 - a) for c, a in zip(self.gains, self.poles))
        self.states = None

    def reset(self, r0):
        """Start in steady state at the reference ``r0``."""
        self.states = [float(r0)] * len(self.gains)

    def __call__(self, r):
        """Filter one sample: return r~_k from r_k, then advance the state."""
        states = self.states
        if states is None:
            self.reset(r)
            states = self.states
        out = self.feedthrough * r
        i = 0
        for c, a, b in self._sections:
            xi = states[i]
            out += c * xi
            states[i] = a * xi + b * r  # b = 1 - a
            i += 1
        return out

    def get_state(self):
        """The filter memory as plain data: a tuple of lag states, or None before the first sample."""
        return None if self.states is None else tuple(self.states)

    def set_state(self, state):
        """Restore what :meth:`get_state` returned (copied: later samples do not change ``state``)."""
        if state is None:
            self.states = None
            return
        states = [float(x) for x in state]
        if len(states) != len(self.gains):
            raise ValueError(f"the filter has {len(self.gains)} lag states, the state gives {len(states)}")
        self.states = states


def discrete_reference_filter(kind, beta, T_sigma, h):
    """The sampled filter of ``kind`` (0 none, 1 eq. 15, 2 eq. 16) as a :class:`DiscreteReferenceFilter`."""
    h = require_positive("h", h)
    if kind == REF_FILTER_NONE:
        return DiscreteReferenceFilter(1.0, (), h)
    reference_filter_tf(kind, beta, T_sigma)  # validates beta, T_sigma and kind
    tau1 = beta * T_sigma
    if kind == REF_FILTER_15:
        return DiscreteReferenceFilter(0.0, ((1.0, tau1),), h)
    # (16): N(s) / ((1 + tau1 s)(1 + tau2 s)) = D + c1 / (1 + tau1 s) + c2 / (1 + tau2 s)
    tau2 = _second_time_constant_16(beta, T_sigma)
    b1 = (beta - math.sqrt(beta)) * T_sigma
    b2 = beta * T_sigma**2
    D = b2 / (tau1 * tau2)
    c1 = ((1.0 - D) * tau1 - (b1 - D * (tau1 + tau2))) / (tau1 - tau2)
    c2 = 1.0 - D - c1
    return DiscreteReferenceFilter(D, ((c1, tau1), (c2, tau2)), h)
