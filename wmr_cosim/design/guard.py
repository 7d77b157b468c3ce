"""Design computations at extreme parameter values: a float overflow, a division by zero or a NaN
becomes a :class:`~wmr_cosim.core.errors.ParameterError` naming the parameters that caused it."""

import contextlib
import math

from ..core.errors import ParameterError

__all__ = ["extreme_values", "require_finite_results"]


def _culprits(inputs):
    """The inputs farthest from 1 in orders of magnitude (those a double cannot carry through)."""
    magnitude = {name: abs(math.log10(abs(v))) if v and math.isfinite(v) else math.inf
                 for name, v in inputs.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if not magnitude:
        return list(inputs)
    top = max(magnitude.values())
    return [name for name, m in magnitude.items() if m >= 0.5 * top] or list(inputs)


def _message(inputs, what):
    named = ", ".join(f"{name} = {inputs[name]:g}" for name in _culprits(inputs))
    return (f"{named}: {what} at these values in double precision; choose values within a few orders of "
            "magnitude of the paper's")


@contextlib.contextmanager
def extreme_values(**inputs):
    """Turn a numerical breakdown inside the block into a ParameterError naming ``inputs``' culprits."""
    try:
        yield
    except ParameterError:
        raise
    except (ZeroDivisionError, OverflowError, FloatingPointError) as e:
        kind = "a division by zero" if isinstance(e, ZeroDivisionError) else "a float overflow"
        raise ParameterError(_message(inputs, f"the computation meets {kind}")) from None
    except ValueError as e:  # scipy's solvers on a NaN or an infinite function value
        if "nan" not in str(e).lower() and "inf" not in str(e).lower():
            raise
        raise ParameterError(_message(inputs, "the computation produces NaN")) from None


def require_finite_results(inputs, **results):
    """Raise a ParameterError naming ``inputs``' culprits unless every value of ``results`` is finite."""
    bad = [name for name, value in results.items() if not math.isfinite(value)]
    if bad:
        raise ParameterError(_message(inputs, f"{', '.join(bad)} {'is' if len(bad) == 1 else 'are'} not finite"))
