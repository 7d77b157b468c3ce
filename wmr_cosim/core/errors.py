"""Exception types of wmr-cosim and the parameter checks that raise them.

User errors (a bad parameter, file or flag) are :class:`UserError`; the command line
catches them once, prints one line and exits with status 2.  A run that fails on its
own (a diverging loop, a component that stops) is a :class:`SimulationError`.

Standard library only: this module travels inside every FMU.
"""

import math

__all__ = [
    "WmrError",
    "UserError",
    "ParameterError",
    "SimulationError",
    "TrackingError",
    "require_finite",
    "require_positive",
    "require_greater",
    "require_integer_range",
]


class WmrError(Exception):
    """Base class of every error wmr-cosim raises on purpose."""


class UserError(WmrError):
    """Something the user gave (file, flag, parameter) is wrong."""


class ParameterError(UserError, ValueError):
    """A parameter is outside its allowed range; the message names both."""


class SimulationError(WmrError):
    """A run stopped: a signal diverged or a component refused to go on."""


class TrackingError(SimulationError):
    """The outer loop diverged: the tracking error passed its bound (docs/cosimulation.md)."""


def require_finite(name, value):
    """Return ``float(value)``; raise :class:`ParameterError` unless it is finite."""
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be a finite number")
    return value


def require_positive(name, value):
    """Return ``float(value)``; raise unless ``0 < value < inf``."""
    value = require_finite(name, value)
    if not value > 0.0:
        raise ParameterError(f"{name} = {value:g} is not allowed: it must be > 0")
    return value


def require_greater(name, value, bound, bound_text=None):
    """Return ``float(value)``; raise unless ``bound < value < inf``."""
    value = require_finite(name, value)
    if not value > bound:
        text = bound_text if bound_text is not None else f"{bound:g}"
        raise ParameterError(f"{name} = {value:g} is not allowed: it must be > {text}")
    return value


def require_integer_range(name, value, low, high):
    """Return ``int(value)``; raise unless it is an integer in ``low..high``."""
    if isinstance(value, float) and not value.is_integer():
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be an integer in {low}..{high}")
    value = int(value)
    if not low <= value <= high:
        raise ParameterError(f"{name} = {value} is not allowed: it must be in {low}..{high}")
    return value
