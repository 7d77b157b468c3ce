"""Extended Symmetrical Optimum tuning and the PI-FC development steps 3, 6 and 7.

* (12) ESO tuning of the PI controller (11) ``H_C(s) = k_c (1 + T_c s) / s`` for the
  plant (2)::

      k_c = 1 / (sqrt(beta^3) T_sigma^2 k_p),   T_c = beta T_sigma

  The printed (12) puts T_sigma^2 and k_p under the square root as well; that is
  dimensionally wrong, and (23) confirms this reading:
  ``k_c T_c = 1 / (sqrt(beta) k_p T_sigma)``.  With k_p = T_sigma = 1 both agree.
* (18) quasi-continuous digital PI, incremental form (17)::

      K_P = k_c T_c (1 - h / (2 T_c)),  K_I = k_c h,  lambda = K_I / K_P = 2h / (2 T_c - h)

* (19) modal equivalence of the fuzzy block with the linear PI::

      B_de = lambda B_e,   B_du = K_F B_e  with  K_F = K_P lambda = K_I

Standard library only: the PI-FC FMU computes its calculated parameters here.
"""

import math
from collections import namedtuple

from .errors import ParameterError, require_greater, require_positive

__all__ = ["PIFCTuning", "eso_tuning", "quasi_continuous_pi", "modal_equivalence", "pifc_tuning"]

PIFCTuning = namedtuple("PIFCTuning", "k_c T_c K_P K_I lam B_de B_du")
PIFCTuning.__doc__ = (
    "Result of the development steps: continuous PI (k_c, T_c) of (12), digital PI "
    "(K_P, K_I, lam = lambda) of (18), fuzzy-block scale factors (B_de, B_du) of (19)."
)


def eso_tuning(beta, T_sigma, k_p):
    """ESO tuning (12): return ``(k_c, T_c)`` of the PI controller (11).

    Parameters
    ----------
    beta : float
        Design parameter, beta > 1 (Fig. 5 covers 1 < beta < 20).
    T_sigma : float
        Plant time constant (s), > 0.
    k_p : float
        Plant gain, > 0.
    """
    beta = require_greater("beta", beta, 1.0)
    T_sigma = require_positive("T_sigma", T_sigma)
    k_p = require_positive("k_p", k_p)
    return 1.0 / (math.sqrt(beta**3) * T_sigma**2 * k_p), beta * T_sigma


def quasi_continuous_pi(k_c, T_c, h):
    """Discretisation (18): return ``(K_P, K_I, lambda)`` for the sampling period ``h``.

    ``h`` must be below ``2 T_c`` so that K_P and lambda stay positive.
    """
    h = require_positive("h", h)
    if not h < 2.0 * T_c:
        raise ParameterError(
            f"h = {h:g} s is not allowed: it must be < 2 T_c = {2.0 * T_c:g} s "
            "(quasi-continuous digital control, step 5)"
        )
    K_P = k_c * T_c * (1.0 - h / (2.0 * T_c))
    K_I = k_c * h
    return K_P, K_I, 2.0 * h / (2.0 * T_c - h)


def modal_equivalence(K_P, lam, B_e):
    """Modal equivalence (19): return ``(B_de, B_du)`` from K_P, lambda and B_e."""
    B_e = require_positive("B_e", B_e)
    return lam * B_e, K_P * lam * B_e


def pifc_tuning(beta, T_sigma, k_p, h, B_e):
    """Development steps 3, 6 and 7 in one call: return a :class:`PIFCTuning`.

    Examples
    --------
    The paper's case (section IV):

    >>> t = pifc_tuning(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.3)
    >>> round(t.K_P, 4), round(t.K_I, 4), round(t.lam, 4), round(t.B_de, 4)
    (0.4938, 0.0125, 0.0253, 0.0076)
    """
    try:
        k_c, T_c = eso_tuning(beta, T_sigma, k_p)
        K_P, K_I, lam = quasi_continuous_pi(k_c, T_c, h)
        B_de, B_du = modal_equivalence(K_P, lam, B_e)
    except (OverflowError, ZeroDivisionError):  # beta^3 or T_sigma^2 beyond a double
        B_du = math.inf
    tuning = None if not math.isfinite(B_du) else PIFCTuning(k_c, T_c, K_P, K_I, lam, B_de, B_du)
    if tuning is None or not all(math.isfinite(v) and v > 0.0 for v in tuning):
        raise ParameterError(
            f"beta = {beta:g}, T_sigma = {T_sigma:g}, k_p = {k_p:g}, h = {h:g}, B_e = {B_e:g} are not allowed "
            "together: the tuning (12), (18), (19) leaves the range of a double (some gain or scale factor "
            "is 0 or infinite); bring them nearer the paper's beta = 4, T_sigma = 1 s, k_p = 1"
        )
    return tuning
