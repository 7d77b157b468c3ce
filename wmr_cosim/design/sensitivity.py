"""Sensitivity models of section V: the closed loop (24) and its sensitivity functions (25).

The inner loop with the continuous PI controller in parallel form (22), tuned by (12)
on the *nominal* plant parameters k_p0, T_sigma0 (23), around the plant (21) with
parameters k_p, T_sigma, is (24)::

    x1' = x2
    x2' = -g x1 - (1/T_sigma) x2 + g x3 + g r + (k_p/T_sigma) d,
          g = k_p / (sqrt(beta) k_p0 T_sigma0 T_sigma)
    x3' = -(1/(beta T_sigma0)) x1 + (1/(beta T_sigma0)) r
    y   = x1

i.e. ``x' = A(alpha) x + B(alpha) u`` with u = (r, d).  Only the second row depends
on alpha in {k_p, T_sigma}, and it is linear in the three quantities g, 1/T_sigma
and k_p/T_sigma.  Differentiating (24) at the nominal point alpha0 gives the
sensitivity model of the functions (25) ``lambda_j = dx_j/dalpha``, ``sigma = dy/dalpha``::

    lambda' = A0 lambda + A_alpha x0 + B_alpha u,     sigma = lambda_1,

where ``A_alpha = dA/dalpha`` and ``B_alpha = dB/dalpha`` at alpha0, x0 the nominal
trajectory.  With the derivatives of g, 1/T_sigma, k_p/T_sigma at the nominal point:

=========  =================  =================  ==================
alpha      dg/dalpha           d(1/T)/dalpha      d(k_p/T)/dalpha
=========  =================  =================  ==================
k_p        g0 / k_p0           0                  1 / T_sigma0
T_sigma    -g0 / T_sigma0      -1 / T_sigma0^2    -k_p0 / T_sigma0^2
=========  =================  =================  ==================

with ``g0 = 1 / (sqrt(beta) T_sigma0^2)``.  For alpha = k_p and a reference step
(d = 0) this is the paper's (26).  The four sets (k_p or T_sigma, reference or
disturbance step) are written out in ``docs/sensitivity.md``.

All responses are the exact step responses of the state-space models on the time grid,
``z_k = exp(M t_k) z_0`` of the augmented state (:mod:`.lti`): what
:func:`control.forced_response` computes for a step, without importing python-control
(the tests compare the two).  The functions that return python-control objects
(:func:`closed_loop_24`, :func:`sensitivity_system`, :attr:`SensitivityResponse.response`)
import it when called.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..core import paper_case
from ..core.errors import require_positive
from .guard import (GAIN_RANGE, TIME_RANGE, DesignParameterError, number, require_count, require_finite_results,
                    require_number, require_range)
from .loops import _control, require_design_beta
from .lti import augmented, step_samples
from .output import write_results

__all__ = [
    "SENSITIVITY_PARAMETERS",
    "SENSITIVITY_INPUTS",
    "NominalLoop",
    "SensitivityModel",
    "SensitivityResponse",
    "closed_loop_24_matrices",
    "closed_loop_24",
    "sensitivity_model",
    "sensitivity_system",
    "sensitivity_response",
    "write_sensitivity",
]

SENSITIVITY_PARAMETERS = ("k_p", "T_sigma")
SENSITIVITY_INPUTS = ("reference", "disturbance")
_INPUT_COLUMN = {"reference": 0, "disturbance": 1}  # columns of B in (24): u = (r, d)
_STATES = ("x1", "x2", "x3")
_LAMBDAS = ("lambda_1", "lambda_2", "lambda_3")


@dataclass(frozen=True)
class NominalLoop:
    """One inner loop at its nominal point: beta, T_sigma0 (s), k_p0; the PI is tuned on these by (12).

    Parameters
    ----------
    beta : float
        ESO design parameter, 1 < beta < 20.
    T_sigma0 : float
        Nominal plant time constant (s), 1e-9 to 1e9 (:data:`~.guard.TIME_RANGE`).
    k_p0 : float
        Nominal plant gain, 1e-12 to 1e12 (:data:`~.guard.GAIN_RANGE`).
    """

    beta: float = paper_case.BETA
    T_sigma0: float = paper_case.T_SIGMA
    k_p0: float = paper_case.K_P

    def __post_init__(self):
        object.__setattr__(self, "beta", require_design_beta(self.beta))
        object.__setattr__(self, "T_sigma0", require_range("T_sigma", self.T_sigma0, *TIME_RANGE, " s"))
        object.__setattr__(self, "k_p0", require_range("k_p", self.k_p0, *GAIN_RANGE))

    def nominal(self, param):
        """The nominal value alpha0 of ``param`` ("k_p" or "T_sigma")."""
        return {"k_p": self.k_p0, "T_sigma": self.T_sigma0}[_require_param(param)]


def _require_param(param):
    if param not in SENSITIVITY_PARAMETERS:
        raise DesignParameterError(f"param = {param!r} is not allowed: it must be 'k_p' or 'T_sigma'", ["param"])
    return param


def _require_input(name):
    if name not in SENSITIVITY_INPUTS:
        raise DesignParameterError(f"input = {name!r} is not allowed: it must be 'reference' or 'disturbance'",
                                   ["input"])
    return name


def _second_row(g, inv_T, kp_over_T):
    """Row 2 of A and of B in (24), which is linear in g, 1/T_sigma and k_p/T_sigma."""
    return np.array([0.0 - g, 0.0 - inv_T, g]), np.array([g, kp_over_T])  # 0.0 - x: no -0.0


def closed_loop_24_matrices(loop, k_p=None, T_sigma=None):
    """``(A, B)`` of (24) for the plant (k_p, T_sigma), the PI tuned on ``loop``.

    Parameters
    ----------
    loop : NominalLoop
    k_p, T_sigma : float, optional
        The actual plant parameters; the nominal ones when omitted.

    Returns
    -------
    A : ndarray, shape (3, 3)
    B : ndarray, shape (3, 2)
        Columns: reference r, disturbance d.
    """
    k_p = loop.k_p0 if k_p is None else require_positive("k_p", k_p)
    T = loop.T_sigma0 if T_sigma is None else require_positive("T_sigma", T_sigma)
    g = k_p / (math.sqrt(loop.beta) * loop.k_p0 * loop.T_sigma0 * T)
    inv_Ti = 1.0 / (loop.beta * loop.T_sigma0)  # 1 / T_c of (23)
    a2, b2 = _second_row(g, 1.0 / T, k_p / T)
    A = np.array([[0.0, 1.0, 0.0], a2, [-inv_Ti, 0.0, 0.0]])
    B = np.array([[0.0, 0.0], b2, [inv_Ti, 0.0]])
    return A, B


def closed_loop_24(loop, k_p=None, T_sigma=None):
    """The closed loop (24) as a :class:`control.StateSpace`: inputs r, d; output y; states x1, x2, x3."""
    A, B = closed_loop_24_matrices(loop, k_p, T_sigma)
    return _control().ss(A, B, [[1.0, 0.0, 0.0]], [[0.0, 0.0]],
                      inputs=["r", "d"], outputs=["y"], states=list(_STATES))


@dataclass(frozen=True)
class SensitivityModel:
    """A sensitivity model: ``lambda' = A lambda + A_alpha x0 + B_alpha u``, ``sigma = lambda_1``.

    Attributes
    ----------
    param : str
        "k_p" or "T_sigma".
    A, B : ndarray
        Nominal (24): ``x0' = A x0 + B u``, u = (r, d).
    A_alpha, B_alpha : ndarray
        dA/dalpha and dB/dalpha of (24) at the nominal point.
    """

    param: str
    A: np.ndarray
    B: np.ndarray
    A_alpha: np.ndarray
    B_alpha: np.ndarray


def sensitivity_model(loop, param):
    """The sensitivity model of (24) with respect to ``param`` ("k_p" or "T_sigma").

    Examples
    --------
    The second row of the paper's (26) (beta = 4, k_p0 = T_sigma0 = 1):

    >>> m = sensitivity_model(NominalLoop(4.0, 1.0, 1.0), "k_p")
    >>> m.A[1].tolist(), m.A_alpha[1].tolist(), m.B_alpha[1].tolist()
    ([-0.5, -1.0, 0.5], [-0.5, 0.0, 0.5], [0.5, 1.0])
    """
    _require_param(param)
    A, B = closed_loop_24_matrices(loop)
    T0, k0 = loop.T_sigma0, loop.k_p0
    g0 = 1.0 / (math.sqrt(loop.beta) * T0**2)
    if param == "k_p":
        a2, b2 = _second_row(g0 / k0, 0.0, 1.0 / T0)
    else:
        a2, b2 = _second_row(-g0 / T0, -1.0 / T0**2, -k0 / T0**2)
    A_alpha = np.zeros((3, 3))
    B_alpha = np.zeros((3, 2))
    A_alpha[1], B_alpha[1] = a2, b2
    return SensitivityModel(param, A, B, A_alpha, B_alpha)


def _sensitivity_matrices(loop, param, input):
    """``(A, B, C, D)`` of :func:`sensitivity_system` as numpy arrays."""
    m = sensitivity_model(loop, param)
    col = _INPUT_COLUMN[_require_input(input)]
    A = np.block([[m.A, np.zeros((3, 3))], [m.A_alpha, m.A]])
    B = np.concatenate([m.B[:, col], m.B_alpha[:, col]])[:, None]
    C = np.zeros((2, 6))
    C[0, 0] = C[1, 3] = 1.0
    return A, B, C, np.zeros((2, 1))


def sensitivity_system(loop, param, input="reference"):
    """Nominal loop (24) and sensitivity model as one :class:`control.StateSpace`.

    States x1, x2, x3, lambda_1, lambda_2, lambda_3; one input (r for
    ``input="reference"``, d for ``"disturbance"``); outputs y = x1 and
    sigma = lambda_1.  Its step response gives y0 and the sensitivity functions.
    """
    A, B, C, D = _sensitivity_matrices(loop, param, input)
    return _control().ss(A, B, C, D, inputs=["r" if _INPUT_COLUMN[input] == 0 else "d"],
                         outputs=["y", "sigma"], states=list(_STATES + _LAMBDAS))


def _step_states(A, b, time):
    """The states after a unit step of the input with column ``b`` from x = 0, on the uniform grid ``time``."""
    M, z0, _ = augmented(A, b, np.zeros(len(b)), 0.0)
    h = (time[-1] - time[0]) / (len(time) - 1)
    return step_samples(M, z0, h, len(time))[:, :-1].T


@dataclass(frozen=True)
class SensitivityResponse:
    """Unit step response of (24) and of a sensitivity model.

    Attributes
    ----------
    loop : NominalLoop
    param, input : str
        The parameter alpha and the input stepped ("reference" or "disturbance").
    time : ndarray, shape (N,)
    y : ndarray, shape (N,)
        Nominal output y0 = x1.
    sigma : ndarray, shape (N,)
        Output sensitivity function dy/dalpha (25) (unit of y per unit of alpha).
    lambdas : ndarray, shape (3, N)
        Sensitivity functions lambda_1..3 (25); ``lambdas[0]`` is sigma.
    states : ndarray, shape (3, N)
        Nominal states x1, x2, x3.
    delta : float or None
        Relative parameter change of the prediction, alpha = alpha0 (1 + delta).
    y_predicted, y_perturbed : ndarray or None
        First-order prediction ``y0 + sigma delta alpha0`` and the true output of (24)
        with alpha0 (1 + delta), when ``delta`` is given.
    perturbed_stable : bool or None
        Whether (24) with alpha0 (1 + delta) is stable; when it is not, the
        prediction has nothing to predict.
    """

    loop: NominalLoop
    param: str
    input: str
    time: np.ndarray
    y: np.ndarray
    sigma: np.ndarray
    lambdas: np.ndarray
    states: np.ndarray
    delta: float = None
    y_predicted: np.ndarray = None
    y_perturbed: np.ndarray = None
    perturbed_stable: bool = None

    @property
    def response(self):
        """The python-control response of :func:`sensitivity_system` on :attr:`time` (:func:`control.forced_response`):
        outputs y, sigma; states x1, x2, x3, lambda_1, lambda_2, lambda_3.  Computed, with python-control, when asked."""
        system = sensitivity_system(self.loop, self.param, self.input)
        return _control().forced_response(system, T=self.time, U=np.ones_like(self.time))

    def prediction_error(self):
        """``max |y_predicted - y_perturbed|``, or None without ``delta``."""
        if self.delta is None:
            return None
        return float(np.max(np.abs(self.y_predicted - self.y_perturbed)))

    def perturbation(self):
        """``max |y_perturbed - y|``, the size of the change to predict, or None without ``delta``."""
        if self.delta is None:
            return None
        return float(np.max(np.abs(self.y_perturbed - self.y)))

    def columns(self):
        """Columns of ``sensitivity.csv``: time, y, sigma, lambda_1..3 [, y_predicted, y_perturbed]."""
        cols = {"time": self.time, "y": self.y, "sigma": self.sigma}
        cols.update(zip(_LAMBDAS, self.lambdas))
        if self.delta is not None:
            cols["y_predicted"] = self.y_predicted
            cols["y_perturbed"] = self.y_perturbed
        return cols


_PARAMETER_RANGE = {"k_p": (GAIN_RANGE, ""), "T_sigma": (TIME_RANGE, " s")}
# The response spans 1e-6 to 1e6 times T_c = beta T_sigma0: shorter shows nothing of the loop,
# longer only its final value.
STOP_TIME_RANGE = (1e-6, 1e6)


def _require_delta(delta, loop, param):
    """delta > -1, with the perturbed parameter alpha0 (1 + delta) in the range of alpha."""
    if delta is None:
        return None
    delta = require_number("delta", delta)
    alpha0 = loop.nominal(param)
    (low, high), unit = _PARAMETER_RANGE[param]
    lowest, highest = low / alpha0 - 1.0, high / alpha0 - 1.0  # the bounds said are the bounds checked
    if not (delta > -1.0 and lowest <= delta <= highest):
        raise DesignParameterError(
            f"delta = {number(delta)} is not allowed: it must be from {number(lowest)} to {number(highest)}, so "
            f"that {param}0 (1 + delta) stays from {low:g} to {high:g}{unit}", ["delta"])
    return delta


def _require_stop_time(stop_time, loop):
    stop_time = require_number("stop_time", stop_time)
    T_c = loop.beta * loop.T_sigma0
    low, high = (k * T_c for k in STOP_TIME_RANGE)
    if not (stop_time > 0.0 and low <= stop_time <= high):
        raise DesignParameterError(
            f"stop_time = {number(stop_time)} is not allowed: it must be > 0, from {number(low)} to {number(high)} s "
            f"({STOP_TIME_RANGE[0]:g} to {STOP_TIME_RANGE[1]:g} times T_c = beta T_sigma0)", ["stop_time"])
    return stop_time


def _require_finite_response(loop, param, stop_time, delta, perturbed_stable, **columns):
    """Raise naming the inputs to blame unless every column of the response is finite."""
    bad = [name for name, values in columns.items() if values is not None and not np.all(np.isfinite(values))]
    if not bad:
        return
    if bad == ["y_perturbed"] and not perturbed_stable:
        raise DesignParameterError(
            f"delta = {number(delta)}, stop_time = {number(stop_time)}: the loop with {param} = "
            f"{number(loop.nominal(param) * (1.0 + delta))} is unstable and its output overflows before the stop "
            "time; choose a smaller delta or a shorter stop time", ["delta", "stop_time"])
    inputs = {"beta": loop.beta, "T_sigma": loop.T_sigma0, "k_p": loop.k_p0, "stop_time": stop_time}
    if delta is not None:
        inputs["delta"] = delta
    require_finite_results(inputs, **{name: math.nan for name in bad})


def sensitivity_response(loop, param, input="reference", stop_time=None, points=2001, delta=None):
    """Step response of (24) with the sensitivity functions (25), and optionally a prediction.

    Parameters
    ----------
    loop : NominalLoop
        Nominal plant and tuning.
    param : {"k_p", "T_sigma"}
        The parameter alpha.
    input : {"reference", "disturbance"}
        Unit step of r with d = 0, or of d with r = 0.
    stop_time : float, optional
        End of the response (s); default ``10 beta T_sigma0`` (40 s for the paper case).
    points : int
        Number of time points, 2..1000000, evenly spaced from 0.
    delta : float, optional
        Relative change of alpha (0.2 for +20 %, > -1).  Adds the first-order
        prediction ``y0 + sigma delta alpha0`` and the true response of (24) with
        ``alpha0 (1 + delta)``, the controller still tuned on the nominal point.

    Returns
    -------
    SensitivityResponse

    Examples
    --------
    >>> r = sensitivity_response(NominalLoop(beta=4.0), "k_p", "reference", delta=0.2)
    >>> r.columns().keys()  # doctest: +NORMALIZE_WHITESPACE
    dict_keys(['time', 'y', 'sigma', 'lambda_1', 'lambda_2', 'lambda_3', 'y_predicted', 'y_perturbed'])
    """
    param = _require_param(param)
    input = _require_input(input)
    if stop_time is None:
        stop_time = 10.0 * loop.beta * loop.T_sigma0
    stop_time = _require_stop_time(stop_time, loop)
    points = require_count("points", points, 2, 1_000_000)
    delta = _require_delta(delta, loop, param)
    T = np.linspace(0.0, stop_time, points)
    col = _INPUT_COLUMN[input]
    with np.errstate(all="ignore"):  # an overflow is reported below, naming what caused it
        A, B, _, _ = _sensitivity_matrices(loop, param, input)
        states = _step_states(A, B[:, 0], T)
        y, sigma = states[0], states[3]
        extra = {}
        if delta is not None:
            alpha0 = loop.nominal(param)
            A_p, B_p = closed_loop_24_matrices(loop, **{param: alpha0 * (1.0 + delta)})
            extra = dict(
                delta=delta,
                y_predicted=y + sigma * delta * alpha0,
                y_perturbed=_step_states(A_p, B_p[:, col], T)[0],
                perturbed_stable=bool(np.all(np.linalg.eigvals(A_p).real < 0.0)),
            )
    _require_finite_response(loop, param, stop_time, delta, extra.get("perturbed_stable"), states=states,
                             y_predicted=extra.get("y_predicted"), y_perturbed=extra.get("y_perturbed"))
    return SensitivityResponse(loop, param, input, T, y, sigma, states[3:], states[:3], **extra)


def write_sensitivity(out_dir, response):
    """Write ``sensitivity.csv`` and ``sensitivity.png`` into ``out_dir``: return their paths."""
    from ..figures.design import plot_sensitivity  # matplotlib, only when a figure is drawn

    return write_results(out_dir, "sensitivity", response.columns(), plot_sensitivity(response))
