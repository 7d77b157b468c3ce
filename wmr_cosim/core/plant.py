"""Simplified dynamic model of the wheeled mobile robot, eqs. (1), (2) and (21).

States x, y, theta, v, a_v, omega::

    x' = v cos(theta),  y' = v sin(theta),  v' = a_v,  theta' = omega,        (1)
    T_sigma1 a_v' + a_v = k_p1 (u1 + d1),   T_sigma2 omega' + omega = k_p2 (u2 + d2)

so that u1 -> v and u2 -> theta are H_pi(s) = k_pi / (s (1 + T_sigma_i s))  (2).

The inputs are held constant over a step (zero-order hold).  The two linear
sub-systems are then integrated exactly; x and y are the integrals of
v(t) cos(theta(t)) and v(t) sin(theta(t)) with v(t) and theta(t) known in closed
form, computed by composite Gauss-Legendre quadrature (three or five points) on
sub-intervals short against the time constants and the turning rate.  A step of any length is
therefore as accurate as many short ones.

Standard library only: this module travels inside the plant FMU.
"""

import math
from collections import namedtuple
from dataclasses import dataclass

from .errors import require_finite, require_positive

__all__ = [
    "PlantParameters",
    "PlantState",
    "WheeledMobileRobot",
    "plant_derivatives",
    "lag_integrator_response",
]

PlantState = namedtuple("PlantState", "x y theta v a_v omega")
PlantState.__doc__ = "State of model (1): position (m), heading (rad), speed (m/s), acceleration (m/s2), turn rate (rad/s)."

# Gauss-Legendre rules on [-1, 1] as (node, weight), mapped to [0, 1] below.
_GL5 = (
    (-0.9061798459386640, 0.2369268850561891),
    (-0.5384693101056831, 0.4786286704993665),
    (0.0, 0.5688888888888889),
    (0.5384693101056831, 0.4786286704993665),
    (0.9061798459386640, 0.2369268850561891),
)
_GL3 = ((-0.7745966692414834, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.7745966692414834, 5.0 / 9.0))
GAUSS_LEGENDRE_5 = tuple(((1.0 + xi) / 2.0, w / 2.0) for xi, w in _GL5)
GAUSS_LEGENDRE_3 = tuple(((1.0 + xi) / 2.0, w / 2.0) for xi, w in _GL3)

# Sub-intervals are at most this long against the fastest time scale of the integrand,
# and short ones (below _SHORT) take the three-point rule: its error, of order
# (L rate)^6 / 6!, stays below 1e-12 relative there, as the five-point rule's does on
# the longer ones.
_SUBINTERVAL_SCALE = 0.25
_SHORT = 0.1
# Work per step is bounded: past this many sub-intervals (a turn rate or 1/T_sigma of
# thousands per step) the quadrature resolves the motion no finer.
MAX_SUBINTERVALS = 10_000


@dataclass(frozen=True)
class PlantParameters:
    """Parameters of model (1): gains k_p1 (m/s2), k_p2 (rad/s), time constants T_sigma1, T_sigma2 (s)."""

    k_p1: float = 1.0
    k_p2: float = 1.0
    T_sigma1: float = 1.0
    T_sigma2: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "k_p1", require_finite("k_p1", self.k_p1))
        object.__setattr__(self, "k_p2", require_finite("k_p2", self.k_p2))
        object.__setattr__(self, "T_sigma1", require_positive("T_sigma1", self.T_sigma1))
        object.__setattr__(self, "T_sigma2", require_positive("T_sigma2", self.T_sigma2))


def plant_derivatives(state, u1, u2, d1, d2, params):
    """Right-hand side of (1) as a :class:`PlantState` of time derivatives."""
    x, y, theta, v, a_v, omega = state
    return PlantState(
        v * math.cos(theta),
        v * math.sin(theta),
        omega,
        a_v,
        (params.k_p1 * (u1 + d1) - a_v) / params.T_sigma1,
        (params.k_p2 * (u2 + d2) - omega) / params.T_sigma2,
    )


def lag_integrator_response(y0, rate0, forcing, T, t):
    """Exact solution of ``T r' + r = forcing``, ``y' = r`` after time ``t``.

    Returns ``(y(t), r(t))``; this is H_p(s) = k_p / (s (1 + T s)) of (2) with
    ``forcing = k_p (u + d)`` held constant.
    """
    decay = math.expm1(-t / T)  # e^{-t/T} - 1
    return (
        y0 + forcing * t - (rate0 - forcing) * T * decay,
        forcing + (rate0 - forcing) * (1.0 + decay),
    )


class WheeledMobileRobot:
    """Model (1) with its state; :meth:`advance` integrates over one held-input step.

    Parameters
    ----------
    params : PlantParameters
    state : PlantState
        Initial state.
    """

    def __init__(self, params, state):
        self.params = params
        self.state = PlantState(*(float(v) for v in state))

    def advance(self, u1, u2, d1, d2, dt):
        """Integrate (1) over ``dt`` seconds with the inputs held; return the new state."""
        p = self.params
        x, y, theta0, v0, a0, w0 = self.state
        T1 = p.T_sigma1
        T2 = p.T_sigma2
        U1 = p.k_p1 * (u1 + d1)
        U2 = p.k_p2 * (u2 + d2)
        b1 = (a0 - U1) * T1
        b2 = (w0 - U2) * T2
        # v(s) = v0 + U1 s - b1 (e^{-s/T1} - 1), theta(s) likewise: exact for held inputs.
        rate = max(1.0 / T1, 1.0 / T2, abs(w0), abs(U2))
        n_sub = min(MAX_SUBINTERVALS, max(1, math.ceil(dt * rate / _SUBINTERVAL_SCALE)))
        length = dt / n_sub
        rule = GAUSS_LEGENDRE_3 if length * rate <= _SHORT else GAUSS_LEGENDRE_5
        expm1 = math.expm1
        cos = math.cos
        sin = math.sin
        sx = 0.0
        sy = 0.0
        for i in range(n_sub):
            s0 = i * length
            for c, w in rule:
                s = s0 + c * length
                v = v0 + U1 * s - b1 * expm1(-s / T1)
                th = theta0 + U2 * s - b2 * expm1(-s / T2)
                wv = w * v
                sx += wv * cos(th)
                sy += wv * sin(th)
        v, a_v = lag_integrator_response(v0, a0, U1, T1, dt)
        theta, omega = lag_integrator_response(theta0, w0, U2, T2, dt)
        self.state = PlantState(x + sx * length, y + sy * length, theta, v, a_v, omega)
        return self.state

    def get_state(self):
        """The state (1) as a plain tuple (x, y, theta, v, a_v, omega)."""
        return tuple(self.state)

    def set_state(self, state):
        """Restore what :meth:`get_state` returned."""
        values = tuple(float(v) for v in state)
        if len(values) != len(PlantState._fields):
            raise ValueError(f"the plant state has {len(PlantState._fields)} values "
                             f"({', '.join(PlantState._fields)}), the state gives {len(values)}")
        self.state = PlantState(*values)
