"""The paper's loop transfer functions as python-control objects: (2), (11), (13)-(16).

* (2) plant ``H_p(s) = k_p / (s (1 + T_sigma s))``
* (11) PI controller ``H_C(s) = k_c (1 + T_c s) / s``, tuned by (12) in
  :func:`wmr_cosim.core.eso_tuning.eso_tuning`
* (13) closed loop and (14) open loop after ESO tuning, as printed::

      H(s)  = (1 + beta T s) / (sqrt(beta^3) T^3 s^3 + sqrt(beta^3) T^2 s^2 + beta T s + 1)
      H0(s) = (1 + beta T s) / (sqrt(beta^3) T^2 s^2 (1 + T s))

  (T = T_sigma; k_p cancels out of both.)
* (15), (16) reference filters, from :func:`wmr_cosim.core.reference_filter.reference_filter_tf`.

The coefficients of (13) and of the filtered loops, as numpy arrays, are what the Fig. 5
indices are computed from (:func:`closed_loop_13_coefficients`,
:func:`filtered_closed_loop_coefficients`); python-control is imported only by the
functions that return its objects, since its import alone takes about a second.

The phase margin of (14) has the closed form ``atan(sqrt(beta)) - atan(1/sqrt(beta))``:
the crossover is at ``omega_c = 1 / (sqrt(beta) T_sigma)``, the geometric mean of the
corner frequencies ``1/(beta T_sigma)`` and ``1/T_sigma``.
"""

import math

import numpy as np

from ..core.errors import ParameterError, require_greater, require_positive
from ..core.eso_tuning import eso_tuning
from ..core.reference_filter import REF_FILTER_NAMES, reference_filter_tf
from .guard import DesignParameterError, number, require_number

__all__ = [
    "BETA_DIAGRAM_MAX",
    "require_design_beta",
    "filter_kind",
    "plant_2",
    "pi_controller_11",
    "eso_closed_loop",
    "closed_loop_13_coefficients",
    "closed_loop_13",
    "open_loop_14",
    "reference_filter",
    "filtered_closed_loop_coefficients",
    "filtered_closed_loop",
    "phase_margin_closed_form",
]

BETA_DIAGRAM_MAX = 20.0  # Fig. 5 covers 1 < beta < 20


def require_design_beta(beta, allow_max=False, name="beta"):
    """Return ``float(beta)``; raise :class:`ParameterError` unless ``1 < beta < 20``.

    The ESO tuning (12) needs beta > 1 (beta = 1 puts poles of (13) on the imaginary
    axis) and the Fig. 5 diagrams, the basis of step 2, stop at 20.  ``allow_max``
    admits beta = 20 itself, the end point of the diagrams; ``name`` is the
    parameter named in the message.
    """
    beta = require_number(name, beta)
    upper_ok = beta <= BETA_DIAGRAM_MAX if allow_max else beta < BETA_DIAGRAM_MAX
    if beta > 1.0 and upper_ok:
        return beta
    interval = f"1 < {name} <= 20" if allow_max else f"1 < {name} < 20"
    reason = (
        "the ESO tuning (12) needs beta > 1"
        if beta <= 1.0
        else "the Fig. 5 diagrams stop at beta = 20"
    )
    raise DesignParameterError(f"{name} = {number(beta)} is not allowed: it must satisfy {interval} ({reason})",
                               [name])


def filter_kind(name):
    """The core's filter code 0, 1, 2 of a filter given as ``"none"``, ``"15"``, ``"16"`` or 0, 1, 2."""
    for kind, text in REF_FILTER_NAMES.items():
        if name == text or (isinstance(name, int) and not isinstance(name, bool) and name == kind):
            return kind
    raise ParameterError(f"reference filter {name!r} is not allowed: it must be 'none', '15' or '16'")


def _control():
    """python-control, imported when a function returns one of its objects."""
    import control

    return control


def plant_2(T_sigma, k_p):
    """Plant (2): ``k_p / (s (1 + T_sigma s))`` as a :class:`control.TransferFunction`."""
    T_sigma = require_positive("T_sigma", T_sigma)
    k_p = require_positive("k_p", k_p)
    return _control().tf([k_p], [T_sigma, 1.0, 0.0])


def pi_controller_11(k_c, T_c):
    """PI controller (11): ``k_c (1 + T_c s) / s``."""
    return _control().tf([k_c * T_c, k_c], [1.0, 0.0])


def eso_closed_loop(beta, T_sigma, k_p):
    """The loop built from (2), (11) and (12) by unity feedback, without using (13).

    Returns ``(H0, H)``: open loop ``H_C H_p`` and closed loop ``H0 / (1 + H0)``.
    """
    k_c, T_c = eso_tuning(beta, T_sigma, k_p)
    H0 = pi_controller_11(k_c, T_c) * plant_2(T_sigma, k_p)
    return H0, _control().feedback(H0, 1)


def closed_loop_13_coefficients(beta, T_sigma):
    """``(num, den)`` of (13) as printed, descending powers of s, as numpy arrays."""
    beta = require_greater("beta", beta, 1.0)
    T = require_positive("T_sigma", T_sigma)
    b32 = beta**1.5
    return np.array([beta * T, 1.0]), np.array([b32 * T**3, b32 * T**2, beta * T, 1.0])


def closed_loop_13(beta, T_sigma):
    """Closed loop (13) with respect to the (filtered) reference, as printed."""
    return _control().tf(*closed_loop_13_coefficients(beta, T_sigma))


def open_loop_14(beta, T_sigma):
    """Open loop (14), as printed: ``(1 + beta T s) / (sqrt(beta^3) T^2 s^2 (1 + T s))``."""
    beta = require_greater("beta", beta, 1.0)
    T = require_positive("T_sigma", T_sigma)
    b32 = beta**1.5
    return _control().tf([beta * T, 1.0], [b32 * T**3, b32 * T**2, 0.0, 0.0])


def reference_filter(kind, beta, T_sigma):
    """Reference filter ``kind`` ("none", "15", "16" or 0, 1, 2) as a transfer function.

    (16) exists only for beta > 2.618 (the core refuses smaller beta).
    """
    num, den = reference_filter_tf(filter_kind(kind), beta, T_sigma)
    return _control().tf(list(num), list(den))


def filtered_closed_loop_coefficients(kind, beta, T_sigma):
    """``(num, den)`` of ``H_RF(s) H(s)`` (see :func:`filtered_closed_loop`), as numpy arrays.

    The products of the filter's and (13)'s polynomials, filter first, as python-control
    multiplies them; (13) itself without a filter.
    """
    num, den = closed_loop_13_coefficients(beta, T_sigma)
    kind = filter_kind(kind)
    if kind == 0:
        return num, den
    num_rf, den_rf = reference_filter_tf(kind, beta, T_sigma)
    return np.polymul(np.array(num_rf, dtype=float), num), np.polymul(np.array(den_rf, dtype=float), den)


def filtered_closed_loop(kind, beta, T_sigma):
    """``H_RF(s) H(s)``: the loop from the unfiltered reference to the output.

    The product is returned as it is, common factors not cancelled: its responses
    are exact, while cancelling numerically is not (at beta = 9 (13) has a triple
    pole and (16) a double zero at ``-1/(3 T_sigma)``, whose computed roots
    scatter by ~1e-5).  ``control.minreal`` of it gives, with (15),
    ``1 / (sqrt(beta^3) T^3 s^3 + sqrt(beta^3) T^2 s^2 + beta T s + 1)`` and, with
    (16), ``1 / ((1 + sqrt(beta) T s)(1 + (beta - sqrt(beta) - 1) T s))``:
    no zero and only the two real poles left.
    """
    return _control().tf(*filtered_closed_loop_coefficients(kind, beta, T_sigma))


def phase_margin_closed_form(beta):
    """Phase margin of (14) in degrees: ``atan(sqrt(beta)) - atan(1/sqrt(beta))``."""
    root = math.sqrt(require_greater("beta", beta, 1.0))
    return math.degrees(math.atan(root) - math.atan(1.0 / root))
