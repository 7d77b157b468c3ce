"""The design diagrams of Fig. 5: performance indices of the ESO loop versus beta.

For each beta, from (13) and (14) (T_sigma = 1, the indices being normalised):

* ``overshoot_pct``, sigma_1 (%): peak of the unit step response above its final value;
* ``settling_time``, t_s / T_sigma: the time after which the response stays inside
  +-band of its final value;
* ``first_settling_time``, t_1 / T_sigma: the first time it enters that band;
* ``phase_margin_deg``, phi_r (deg): phase margin of the open loop (14).

The step response is that of ``H_RF(s) H(s)`` from the *unfiltered* reference, with
the reference filter chosen (none, (15) or (16)); the phase margin is that of (14)
whatever the filter, since the filter is outside the loop.

The response is the exact ``y(t) = C int_0^t exp(A tau) d tau B + D`` of the
realisation python-control gives the transfer function (common factors kept), sampled
(:mod:`.lti`) on a grid fine against the fastest pole and long enough for the slowest one
to decay far inside the band; the band crossings and the peak are then refined between two
samples on the Taylor series of the same exponential, to round-off, so the indices do not
depend on the grid.  The phase margin is the closed form of (14)
(:func:`~.loops.phase_margin_closed_form`).  The tests compare all of it with
python-control's ``step_response`` and ``margin``.
"""

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ..core.errors import ParameterError
from ..core.reference_filter import GOLDEN_RATIO_SQUARED, REF_FILTER_16, REF_FILTER_NAMES
from .guard import DesignParameterError, number, require_count, require_number
from .lti import Interval, augmented, balance, controllable_form, step_samples
from .loops import (BETA_DIAGRAM_MAX, filter_kind, filtered_closed_loop_coefficients, phase_margin_closed_form,
                    require_design_beta)
from .output import write_results

__all__ = [
    "DEFAULT_BAND",
    "BETA_MIN_DEFAULT",
    "BETA_MIN_DEFAULT_16",
    "DESIGN_COLUMNS",
    "StepIndices",
    "PerformanceIndices",
    "Fig5Diagrams",
    "require_band",
    "resolvable",
    "smallest_resolvable_beta",
    "require_resolvable",
    "step_indices",
    "performance_indices",
    "beta_grid",
    "design_diagrams",
    "write_design",
]

DEFAULT_BAND = 0.02
BETA_MIN_DEFAULT = 1.05
BETA_MIN_DEFAULT_16 = 2.65  # first beta of the grid with (16), which needs beta > 2.618
DESIGN_COLUMNS = ("beta", "overshoot_pct", "settling_time", "first_settling_time", "phase_margin_deg")

# Grid of the sampled response: steps per time constant of the fastest pole, e-folds
# of decay of the slowest mode beyond the band, and a bound on the samples.
_STEPS_PER_FASTEST = 20.0
_EXTRA_DECAY = 12.0
_MAX_SAMPLES = 200_000
_ROUND_OFF = 1e-10  # relative excess over the final value below which there is no overshoot

StepIndices = namedtuple("StepIndices", "overshoot_pct settling_time first_settling_time peak_time peak final_value")
StepIndices.__doc__ = (
    "Indices of a unit step response: overshoot (%), settling time t_s, first settling "
    "time t_1, time and value of the peak (times in the unit of the system), final value."
)

PerformanceIndices = namedtuple("PerformanceIndices", DESIGN_COLUMNS)
PerformanceIndices.__doc__ = (
    "The Fig. 5 indices at one beta: sigma_1 (%), t_s / T_sigma, t_1 / T_sigma, phi_r (deg)."
)


MIN_BAND = 1e-6  # a narrower band is lost in the round-off of the step responses: the solvers never settle


def require_band(band):
    """Return ``float(band)``; raise unless ``1e-6 <= band < 1`` (0.02 is 2 %)."""
    band = require_number("band", band)
    if not MIN_BAND <= band < 1.0:
        raise DesignParameterError(f"band = {number(band)} is not allowed: it must satisfy {MIN_BAND:g} <= band < 1 "
                                   "(0.02 is +-2 %)", ["band"])
    return band


def _grid_length(poles, band):
    """The end of the grid and the samples the step response of a system with ``poles`` needs."""
    slowest = float(np.min(-poles.real))
    fastest = float(np.max(np.abs(poles)))
    t_end = (math.log(1.0 / band) + _EXTRA_DECAY) / slowest
    return t_end, t_end * fastest * _STEPS_PER_FASTEST


def _loop(kind, beta):
    """State space ``(A, B, C, D)`` of H_RF H at T_sigma = 1, as python-control realises the transfer function."""
    return controllable_form(*filtered_closed_loop_coefficients(kind, beta, 1.0))


def resolvable(beta, ref_filter="none", band=DEFAULT_BAND):
    """Whether the step response at ``beta`` is resolved by at most 200000 samples (:data:`_MAX_SAMPLES`).

    As beta nears 1 the poles of (13) near the imaginary axis (slow decay of a fast
    oscillation), and with (16) as beta nears 2.618 its second time constant vanishes (a fast
    pole against a slow one); below some beta the grid would need more samples than the bound
    and the indices would come from an aliased response.
    """
    kind = filter_kind(ref_filter)
    if beta <= (GOLDEN_RATIO_SQUARED if kind == REF_FILTER_16 else 1.0):
        return False
    return _resolved(_loop_and_poles(kind, beta)[1], band)


def _loop_and_poles(kind, beta):
    """:func:`_loop` and its poles."""
    system = _loop(kind, beta)
    return system, np.linalg.eigvals(system[0])


def _resolved(poles, band):
    return bool(np.all(poles.real < 0.0)) and _grid_length(poles, band)[1] <= _MAX_SAMPLES


def smallest_resolvable_beta(ref_filter="none", band=DEFAULT_BAND):
    """The smallest beta, rounded up to 4 decimals, at which :func:`resolvable` holds (bisection)."""
    kind = filter_kind(ref_filter)
    low, high = (GOLDEN_RATIO_SQUARED if kind == REF_FILTER_16 else 1.0), BETA_DIAGRAM_MAX
    while high - low > 1e-6:
        middle = 0.5 * (low + high)
        low, high = (low, middle) if resolvable(middle, kind, band) else (middle, high)
    return math.ceil(high * 1e4) / 1e4


def require_resolvable(beta, ref_filter, band, name="beta"):
    """Return ``beta``; raise naming ``name`` (and band) unless :func:`resolvable` holds."""
    if not resolvable(beta, ref_filter, band):
        least = smallest_resolvable_beta(ref_filter, band)
        raise DesignParameterError(
            f"{name} = {number(beta)} is not allowed with band = {number(band)} and reference filter "
            f"{REF_FILTER_NAMES[filter_kind(ref_filter)]}: it must be >= {least:g} (closer to "
            f"{'2.618' if filter_kind(ref_filter) == REF_FILTER_16 else '1'} the step response needs more than "
            f"{_MAX_SAMPLES} samples to be resolved)", [name])
    return beta


def step_indices(sys, band=DEFAULT_BAND):
    """Overshoot, settling time and first settling time of the unit step response.

    Parameters
    ----------
    sys : control.LTI or tuple
        A stable continuous-time SISO system with a non-zero DC gain: a python-control
        system, ``(num, den)`` coefficients in descending powers of s, or ``(A, B, C, D)``.
    band : float
        Half-width of the settling band, relative to the final value (0.02 = +-2 %).

    Returns
    -------
    StepIndices
        ``first_settling_time`` is the first time ``|y - y_final| <= band |y_final|``,
        ``settling_time`` the time after which this holds for good; the overshoot is
        ``100 (y_peak - y_final) / y_final``, 0 for a response that never passes
        its final value (its "peak" is then the last sample of the grid).
    """
    band = require_band(band)
    if isinstance(sys, tuple) and len(sys) == 2:
        A, B, C, D = controllable_form(*sys)
    elif isinstance(sys, tuple):
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in sys)
    else:
        import control  # the caller's python-control system: the module is already loaded

        ss = control.ss(sys)
        A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    return _step_indices(A, B, C, D, band)


def _step_indices(A, B, C, D, band, poles=None):
    """:func:`step_indices` of the state-space system ``(A, B, C, D)`` (``poles``: its poles, when known)."""
    poles = np.linalg.eigvals(A) if poles is None else poles
    if not np.all(poles.real < 0.0):
        raise ParameterError("the system is not stable: its step response does not settle")
    final = float(D[0, 0] - C[0] @ np.linalg.solve(A, B[:, 0]))  # the DC gain
    M, z0, c = augmented(A, B[:, 0], C[0], D[0, 0])
    c = c[0]
    d = balance(M)
    tolerance = band * abs(final)

    t_end, _ = _grid_length(poles, band)
    fastest = float(np.max(np.abs(poles)))
    while True:
        n = max(min(_MAX_SAMPLES, int(math.ceil(t_end * fastest * _STEPS_PER_FASTEST)) + 1), 2001)
        T = np.linspace(0.0, t_end, n)
        h = t_end / (n - 1)
        Z = step_samples(M, z0, h, n, d)
        y = Z @ c
        out = np.abs(y - final) > tolerance
        if not out[-(n // 10):].any():
            break
        t_end *= 2.0  # a slow mode with a large residue: look further
    interval = Interval(M, c, h, d)

    def crossing(i):
        """Where the response, outside the band at sample i, reaches its edge before sample i + 1."""
        level = final + math.copysign(tolerance, y[i] - final)
        return float(T[i] + interval.crossing(Z[i], level))

    i = int(np.flatnonzero(~out)[0])
    t_1 = 0.0 if i == 0 else crossing(i - 1)
    j = np.flatnonzero(out)
    t_s = 0.0 if j.size == 0 else crossing(int(j[-1]))

    k = int(np.argmax(y))
    if 0 < k < n - 1:
        (u0, v0), (u1, v1) = interval.maximum(Z[k - 1]), interval.maximum(Z[k])
        t_peak, peak = (float(T[k - 1] + u0), v0) if v0 >= v1 else (float(T[k] + u1), v1)
    else:
        t_peak, peak = float(T[k]), float(y[k])
    excess = (peak - final) / abs(final)
    overshoot = 100.0 * excess if excess > _ROUND_OFF else 0.0  # a monotone response: no overshoot
    return StepIndices(overshoot, t_s, t_1, t_peak, peak, final)


def performance_indices(beta, ref_filter="none", band=DEFAULT_BAND):
    """The four Fig. 5 indices at one ``beta`` for the reference filter ``ref_filter``.

    Parameters
    ----------
    beta : float
        1 < beta <= 20; with filter (16), beta > 2.618.
    ref_filter : {"none", "15", "16"} or {0, 1, 2}
        The reference filter before the loop (13).
    band : float
        Settling band relative to the final value (0.02 = +-2 %).

    Returns
    -------
    PerformanceIndices
        Times normalised by T_sigma; phase margin of (14) in degrees.

    Examples
    --------
    >>> p = performance_indices(4.0)
    >>> round(p.overshoot_pct, 1), round(p.phase_margin_deg, 2)
    (43.4, 36.87)
    """
    beta = require_design_beta(beta, allow_max=True)
    kind = filter_kind(ref_filter)
    band = require_band(band)
    system, poles = None, None
    if beta > (GOLDEN_RATIO_SQUARED if kind == REF_FILTER_16 else 1.0):
        system, poles = _loop_and_poles(kind, beta)
    if system is None or not _resolved(poles, band):
        require_resolvable(beta, kind, band)  # raises, saying the smallest beta that is
    s = _step_indices(*system, band, poles)
    return PerformanceIndices(beta, s.overshoot_pct, s.settling_time, s.first_settling_time,
                              phase_margin_closed_form(beta))


def beta_grid(beta_min=None, beta_max=BETA_DIAGRAM_MAX, points=200, ref_filter="none", band=DEFAULT_BAND):
    """A geometric grid of beta values for the diagrams.

    Parameters
    ----------
    beta_min : float or None
        First value, > 1.  ``None`` starts at 1.05, or at 2.65 with filter (16),
        which exists only for beta > 2.618; an explicit ``beta_min <= 2.618`` with
        (16) is refused.
    beta_max : float
        Last value, beta_min < beta_max <= 20 (the diagrams stop at 20).
    points : int
        Number of values, 2..10000.
    ref_filter : {"none", "15", "16"} or {0, 1, 2}
    band : float
        The settling band the diagrams will use: near beta = 1 (or 2.618 with (16)) the
        responses get too slow to resolve, the more so for a narrow band, and a ``beta_min``
        below :func:`smallest_resolvable_beta` is refused.

    Returns
    -------
    numpy.ndarray
    """
    kind = filter_kind(ref_filter)
    default_start = beta_min is None
    if default_start:
        beta_min = BETA_MIN_DEFAULT_16 if kind == REF_FILTER_16 else BETA_MIN_DEFAULT
    beta_min = require_design_beta(beta_min, name="beta_min")
    beta_max = require_design_beta(beta_max, allow_max=True, name="beta_max")
    if default_start and not beta_min < beta_max:
        raise DesignParameterError(f"beta_max = {number(beta_max)} is not allowed: it must be > {number(beta_min)}, "
                                   "the default first beta (or give beta_min below it)", ["beta_max"])
    if kind == REF_FILTER_16 and not beta_min > GOLDEN_RATIO_SQUARED:
        raise DesignParameterError(
            f"beta_min = {number(beta_min)} is not allowed with reference filter (16): (16) exists only for "
            f"beta > {GOLDEN_RATIO_SQUARED:.4f} (leave beta_min out to start at {BETA_MIN_DEFAULT_16:g})",
            ["beta_min"])
    if not beta_min < beta_max:
        raise DesignParameterError(f"beta_min = {number(beta_min)} is not allowed: it must be < beta_max = "
                                   f"{number(beta_max)}", ["beta_min", "beta_max"])
    points = require_count("points", points, 2, 10000)
    require_resolvable(beta_min, kind, require_band(band), "beta_min")  # the slowest response of the grid
    # the rounding of geomspace may put inner values a little beyond the ends
    return np.clip(np.geomspace(beta_min, beta_max, points), beta_min, beta_max)


@dataclass(frozen=True)
class Fig5Diagrams:
    """The Fig. 5 indices on a grid of beta: one array per column of ``design.csv``."""

    ref_filter: str
    band: float
    beta: np.ndarray
    overshoot_pct: np.ndarray
    settling_time: np.ndarray
    first_settling_time: np.ndarray
    phase_margin_deg: np.ndarray

    def columns(self):
        """The arrays by column name, in the order of :data:`DESIGN_COLUMNS`."""
        return {name: getattr(self, name) for name in DESIGN_COLUMNS}


def design_diagrams(betas, ref_filter="none", band=DEFAULT_BAND):
    """Compute the Fig. 5 diagrams at the values ``betas``: return a :class:`Fig5Diagrams`.

    See :func:`performance_indices` for the parameters and :func:`beta_grid` for a grid.
    """
    kind = filter_kind(ref_filter)
    band = require_band(band)
    rows = np.array([performance_indices(b, kind, band) for b in np.asarray(betas, dtype=float)])
    return Fig5Diagrams(REF_FILTER_NAMES[kind], band, *rows.T)


def write_design(out_dir, diagrams):
    """Write ``design.csv`` and ``design.png`` into ``out_dir``: return their paths."""
    from ..figures.design import plot_design  # matplotlib, only when a figure is drawn

    return write_results(out_dir, "design", diagrams.columns(), plot_design(diagrams))
