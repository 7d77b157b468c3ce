"""Checks of the design tools' inputs, each error naming the inputs it is about.

Every input of the design tools has a range within which every step of the computation
stays in double precision (no overflow, no underflow to 0, no NaN); a value outside is
refused before anything is computed, with a :class:`DesignParameterError` that carries
the names of the inputs to blame (``names``), so that the command line can name the flags
the user gave.  What a range cannot foresee, a float overflow, a division by zero or a
NaN inside the computation, is still turned into such an error by :func:`extreme_values`.
"""

import contextlib
import math

from ..core.errors import ParameterError

__all__ = ["DesignParameterError", "TIME_RANGE", "GAIN_RANGE", "number", "require_number", "require_range",
           "require_count", "extreme_values", "require_finite_results"]

# Times (T_sigma, h) in s and gains (k_p, B_e): wide enough for any unit system, narrow enough
# that k_c, K_P, K_I, lambda, B_de and B_du of (12), (18), (19) stay within 1e-60..1e40 for
# every combination (e.g. B_du = h B_e / (beta^1.5 T_sigma^2 k_p) >= 1e-53).
TIME_RANGE = (1e-9, 1e9)
GAIN_RANGE = (1e-12, 1e12)


class DesignParameterError(ParameterError):
    """A ParameterError that says which inputs, by parameter name, are to blame: ``names``."""

    def __init__(self, message, names):
        super().__init__(message)
        self.names = tuple(names)


def number(value):
    """``value`` as short as it reads back exactly: 0.1, 20, 1e+300, 5e-324, 20.000000000000004."""
    value = float(value)
    text = f"{value:g}"
    if not math.isfinite(value):
        return text
    return min((t for t in (text, repr(value)) if float(t) == value), key=len)


def require_number(name, value):
    """Return ``float(value)``; raise unless it is a finite number (what float() cannot read, by name too)."""
    try:
        finite = math.isfinite(value := float(value))
    except (TypeError, ValueError):
        finite = False  # ``value`` as given, in the message
    if not finite:
        raise DesignParameterError(f"{name} = {value!r} is not allowed: it must be a finite number", [name])
    return value


def require_range(name, value, low, high, unit=""):
    """Return ``float(value)``; raise unless ``0 < low <= value <= high``, saying both bounds."""
    value = require_number(name, value)
    if not low <= value <= high:
        raise DesignParameterError(f"{name} = {number(value)} is not allowed: it must be > 0, from "
                                   f"{low:g} to {high:g}{unit}", [name])
    return value


def require_count(name, value, low, high):
    """Return ``int(value)``; raise unless it is an integer in ``low..high``."""
    if isinstance(value, bool) or not isinstance(value, int) and not (isinstance(value, float) and value.is_integer()):
        raise DesignParameterError(f"{name} = {value!r} is not allowed: it must be an integer in {low}..{high}", [name])
    if not low <= value <= high:
        raise DesignParameterError(f"{name} = {int(value)} is not allowed: it must be in {low}..{high}", [name])
    return int(value)


def _culprits(inputs):
    """The inputs farthest from 1 in orders of magnitude (those a double cannot carry through)."""
    magnitude = {name: abs(math.log10(abs(v))) if v and math.isfinite(v) else math.inf
                 for name, v in inputs.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if not magnitude:
        return list(inputs)
    top = max(magnitude.values())
    return [name for name, m in magnitude.items() if m >= 0.5 * top] or list(inputs)


def _error(inputs, what):
    names = _culprits(inputs)
    named = ", ".join(f"{name} = {number(inputs[name])}" for name in names)
    return DesignParameterError(f"{named}: {what} at these values in double precision; choose values within a "
                                "few orders of magnitude of the paper's", names)


@contextlib.contextmanager
def extreme_values(**inputs):
    """Turn a numerical breakdown inside the block into a DesignParameterError naming ``inputs``' culprits."""
    try:
        yield
    except ParameterError:
        raise
    except (ZeroDivisionError, OverflowError, FloatingPointError) as e:
        kind = "a division by zero" if isinstance(e, ZeroDivisionError) else "a float overflow"
        raise _error(inputs, f"the computation meets {kind}") from None
    except ValueError as e:  # scipy's solvers on a NaN or an infinite function value
        if "nan" not in str(e).lower() and "inf" not in str(e).lower():
            raise
        raise _error(inputs, "the computation produces NaN") from None


def require_finite_results(inputs, **results):
    """Raise a DesignParameterError naming ``inputs``' culprits unless every value of ``results`` is finite."""
    bad = [name for name, value in results.items() if not math.isfinite(value)]
    if bad:
        raise _error(inputs, f"{', '.join(bad)} {'is' if len(bad) == 1 else 'are'} not finite")
