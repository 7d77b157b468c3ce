"""The seven development steps of section III as a calculator.

Steps 1, 2, 4 and 5 are choices of the engineer (plant parameters k_p, T_sigma;
beta from the Fig. 5 diagrams; the reference filter; the sampling period h).
Steps 3, 6 and 7 are computed by the core: (12) gives k_c, T_c; (18) gives K_P,
K_I, lambda; (19) gives B_de, B_du from B_e; the output singletons are placed at
-p, -n, -m, 0, m, n, p times B_du (docs/cosimulation.md).
"""

from dataclasses import dataclass

from ..core import paper_case
from ..core.eso_tuning import PIFCTuning, pifc_tuning
from ..core.fuzzy import OUTPUT_TERMS, FuzzyBlockParameters
from .guard import (GAIN_RANGE, TIME_RANGE, DesignParameterError, extreme_values, number, require_finite_results,
                    require_number, require_range)
from .loops import require_design_beta

__all__ = ["SINGLETON_MIN", "DevelopmentSteps", "require_sampling_period", "require_singleton_positions",
           "development_steps"]

# (key of as_dict and label, attribute of PIFCTuning, unit) in the order of the steps.
_ROWS = (
    ("k_c", "k_c", "1/(k_p s^2)"),
    ("T_c", "T_c", "s"),
    ("K_P", "K_P", "1/(k_p s)"),
    ("K_I", "K_I", "1/(k_p s)"),
    ("lambda", "lam", "-"),
    ("B_de", "B_de", "unit of e"),
    ("B_du", "B_du", "unit of u"),
)

_SINGLETON_PLACES = tuple(f"{c} B_du" for c in ("-p", "-n", "-m", "0", "m", "n", "p"))


@dataclass(frozen=True)
class DevelopmentSteps:
    """Result of the development steps 3, 6 and 7 for one PI-FC.

    Attributes
    ----------
    beta, T_sigma, k_p, h, B_e : float
        The choices of steps 1, 2 and 5 and the B_e of step 7.
    fuzzy : FuzzyBlockParameters
        B_e, B_de, B_du and m, n, p of the fuzzy block.
    tuning : PIFCTuning
        k_c, T_c (12); K_P, K_I, lam (18); B_de, B_du (19).
    """

    beta: float
    T_sigma: float
    k_p: float
    h: float
    B_e: float
    fuzzy: FuzzyBlockParameters
    tuning: PIFCTuning

    def singletons(self):
        """Output singleton positions as a dict ``{"NB": -p B_du, ..., "PB": p B_du}``."""
        return dict(zip(OUTPUT_TERMS, self.fuzzy.singletons()))

    def as_dict(self):
        """The computed values under the keys k_c, T_c, K_P, K_I, lambda, B_de, B_du, singletons."""
        out = {key: getattr(self.tuning, attr) for key, attr, _ in _ROWS}
        out["singletons"] = self.singletons()
        return out

    def table(self):
        """A readable table of the inputs and results, with units, as one string."""
        f = self.fuzzy
        lines = [
            f"beta = {self.beta:g}, T_sigma = {self.T_sigma:g} s, k_p = {self.k_p:g}, "
            f"h = {self.h:g} s, B_e = {self.B_e:g}, m, n, p = {f.m:g}, {f.n:g}, {f.p:g}",
            "",
            f"{'step':<8}{'quantity':<10}{'value':>14}  unit",
        ]
        steps = {"k_c": "3 (12)", "K_P": "6 (18)", "B_de": "7 (19)"}
        for key, attr, unit in _ROWS:
            lines.append(f"{steps.get(key, ''):<8}{key:<10}{getattr(self.tuning, attr):>14.6g}  {unit}")
        lines.append("")
        lines.append("output singletons of du (unit of u):")
        for (term, value), where in zip(self.singletons().items(), _SINGLETON_PLACES):
            lines.append(f"        {term:<10}{value:>14.6g}  {where}")
        return "\n".join(lines)


def require_sampling_period(h, beta, T_sigma):
    """Return ``float(h)``; raise unless ``1e-9 s <= h < 2 T_c = 2 beta T_sigma`` (step 5)."""
    h = require_number("h", h)
    two_T_c = 2.0 * beta * T_sigma
    if h < TIME_RANGE[0]:
        raise DesignParameterError(f"h = {number(h)} is not allowed: it must be > 0, from {TIME_RANGE[0]:g} s "
                                   f"to below 2 T_c = 2 beta T_sigma = {number(two_T_c)} s", ["h"])
    if not h < two_T_c:
        raise DesignParameterError(f"h = {number(h)} s is not allowed: it must be < 2 T_c = {number(two_T_c)} s "
                                   "(quasi-continuous digital control, step 5)", ["h"])
    return h


SINGLETON_MIN = 1e-6  # m below this puts PS and NS on ZE: no design means that


def require_singleton_positions(m, n, p):
    """Return ``(m, n, p)`` as floats; raise unless ``1e-6 <= m < n < p < 2``, naming the ones out of order."""
    values = {"m": require_number("m", m), "n": require_number("n", n), "p": require_number("p", p)}
    m, n, p = values.values()
    for names, ok in ((["m"], m >= SINGLETON_MIN), (["m", "n"], m < n), (["n", "p"], n < p), (["p"], p < 2.0)):
        if not ok:
            raise DesignParameterError(f"m, n, p = {number(m)}, {number(n)}, {number(p)} are not allowed: they must "
                                       f"satisfy {SINGLETON_MIN:g} <= m < n < p < 2", names)
    return m, n, p


def development_steps(beta, T_sigma, k_p, h, B_e, m=paper_case.M, n=paper_case.N, p=paper_case.P):
    """Run steps 3, 6 and 7 for one PI-FC: return a :class:`DevelopmentSteps`.

    Parameters
    ----------
    beta : float
        ESO design parameter, 1 < beta < 20 (the range of the Fig. 5 diagrams).
    T_sigma : float
        Plant time constant (s), 1e-9 to 1e9 (:data:`~.guard.TIME_RANGE`).
    k_p : float
        Plant gain, 1e-12 to 1e12 (:data:`~.guard.GAIN_RANGE`).
    h : float
        Sampling period (s), 1e-9 <= h < 2 T_c.
    B_e : float
        Scale of the input e of the fuzzy block, 1e-12 to 1e12 (unit of e).
    m, n, p : float
        Singleton positions, 1e-6 <= m < n < p < 2; default those of section IV
        (:data:`wmr_cosim.core.paper_case.M`, ``N``, ``P``).

    Within these ranges every result is a finite, non-zero double.

    Raises
    ------
    DesignParameterError
        With one message naming the parameter and its allowed range; ``names`` lists the
        parameters to blame.

    Examples
    --------
    >>> s = development_steps(beta=4, T_sigma=1, k_p=1, h=0.1, B_e=0.3)
    >>> round(s.tuning.K_P, 4), round(s.tuning.lam, 4), round(s.tuning.B_du, 5)
    (0.4938, 0.0253, 0.00375)
    """
    beta = require_design_beta(beta)
    T_sigma = require_range("T_sigma", T_sigma, *TIME_RANGE, " s")
    k_p = require_range("k_p", k_p, *GAIN_RANGE)
    h = require_sampling_period(h, beta, T_sigma)
    B_e = require_range("B_e", B_e, *GAIN_RANGE)
    m, n, p = require_singleton_positions(m, n, p)
    inputs = {"beta": beta, "T_sigma": T_sigma, "k_p": k_p, "h": h, "B_e": B_e}
    with extreme_values(**inputs):  # cannot happen within the ranges; kept as the last line of defence
        tuning = pifc_tuning(beta, T_sigma, k_p, h, B_e)
        fuzzy = FuzzyBlockParameters(B_e=B_e, B_de=tuning.B_de, B_du=tuning.B_du, m=m, n=n, p=p)
    require_finite_results(inputs, **{key: getattr(tuning, attr) for key, attr, _ in _ROWS},
                           **{"p B_du": fuzzy.singletons()[-1]})
    return DevelopmentSteps(beta, T_sigma, k_p, h, B_e, fuzzy, tuning)
