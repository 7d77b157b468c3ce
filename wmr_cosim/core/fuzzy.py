"""The fuzzy block FC of the PI-fuzzy controller: Fig. 6, Table I, MAX-MIN, centre of gravity.

* Inputs e and de (the increment of e): five linguistic terms NB, NS, ZE, PS, PB with
  triangular membership functions peaking at -B, -B/2, 0, B/2, B (B = B_e or B_de),
  overlap 1 (neighbours sum to 1), saturated beyond +-B.
* Output du: seven singletons NB, NM, NS, ZE, PS, PM, PB at
  -p, -n, -m, 0, m, n, p times B_du, with 0 < m < n < p < 2 (docs/cosimulation.md).
* Rule base: Table I, kept as the data the paper prints (:data:`TABLE_I`).
* Inference: Mamdani MAX-MIN; defuzzification: centre of gravity, which for
  singletons is ``sum(mu_k s_k) / sum(mu_k)``.

The rule table is a definition; :class:`FuzzyBlock` is its evaluator.  Standard
library only: this module travels inside the PI-FC FMU.
"""

import math
from dataclasses import dataclass

from .errors import ParameterError, require_positive

__all__ = [
    "INPUT_TERMS",
    "OUTPUT_TERMS",
    "TABLE_I",
    "decision_table",
    "input_memberships",
    "FuzzyBlockParameters",
    "FuzzyBlock",
]

INPUT_TERMS = ("NB", "NS", "ZE", "PS", "PB")
OUTPUT_TERMS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

# Table I as printed: one row per term of de (PB first), columns e = NB, NS, ZE, PS, PB.
TABLE_I = (
    ("PB", ("ZE", "PS", "PM", "PB", "PB")),
    ("PS", ("NS", "ZE", "PS", "PM", "PB")),
    ("ZE", ("NM", "NS", "ZE", "PS", "PM")),
    ("NS", ("NB", "NM", "NS", "ZE", "PS")),
    ("NB", ("NB", "NB", "NM", "NS", "ZE")),
)


def decision_table(table=TABLE_I):
    """The rule base as indices: ``rules[i_e][i_de]`` is the output term index.

    Input term indices run 0..4 (NB..PB) and output indices 0..6 (NB..PB).
    """
    rules = [[None] * len(INPUT_TERMS) for _ in INPUT_TERMS]
    for de_term, row in table:
        j = INPUT_TERMS.index(de_term)
        for i, out_term in enumerate(row):
            rules[i][j] = OUTPUT_TERMS.index(out_term)
    return tuple(tuple(r) for r in rules)


def _active_terms(value, half_width):
    """The (at most two) input terms with non-zero membership: ``(i, mu_i, i + 1, mu_i+1)``.

    Indices 0..4 are NB..PB; the memberships sum to 1 (overlap 1), and beyond
    +-B the outer term has membership 1 (saturation).
    """
    s = value / half_width + 2.0  # 0 at -B, 4 at +B
    if s <= 0.0:
        return 0, 1.0, 1, 0.0
    if s >= 4.0:
        return 3, 0.0, 4, 1.0
    i = int(s)  # 0..3, since 0 < s < 4
    frac = s - i
    return i, 1.0 - frac, i + 1, frac


def input_memberships(value, B):
    """Membership degrees of ``value`` in NB, NS, ZE, PS, PB (Fig. 6) for the scale ``B``."""
    mu = [0.0] * len(INPUT_TERMS)
    i, mi, j, mj = _active_terms(value, B / 2.0)
    mu[i] += mi
    mu[j] += mj
    return tuple(mu)


@dataclass(frozen=True)
class FuzzyBlockParameters:
    """Scale factors B_e, B_de, B_du and singleton positions 0 < m < n < p < 2."""

    B_e: float
    B_de: float
    B_du: float
    m: float = 0.5
    n: float = 1.0
    p: float = 1.5

    def __post_init__(self):
        for name in ("B_e", "B_de", "B_du"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        m, n, p = (float(getattr(self, k)) for k in "mnp")
        if not (all(math.isfinite(v) for v in (m, n, p)) and 0.0 < m < n < p < 2.0):
            raise ParameterError(
                f"m, n, p = {m:g}, {n:g}, {p:g} are not allowed: they must satisfy 0 < m < n < p < 2"
            )
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "p", p)

    def singletons(self):
        """Output singleton positions NB..PB: -p, -n, -m, 0, m, n, p times B_du."""
        b = self.B_du
        return (-self.p * b, -self.n * b, -self.m * b, 0.0, self.m * b, self.n * b, self.p * b)


class FuzzyBlock:
    """The fuzzy block FC without dynamics: ``du = FC(e, de)``.

    Parameters
    ----------
    params : FuzzyBlockParameters
    table : rule table in the printed form of :data:`TABLE_I`.
    """

    def __init__(self, params, table=TABLE_I):
        self.params = params
        self.rules = decision_table(table)
        self.singletons = params.singletons()
        self._half_e = params.B_e / 2.0
        self._half_de = params.B_de / 2.0
        self._strength = [0.0] * len(OUTPUT_TERMS)

    def __call__(self, e, de):
        """Mamdani MAX-MIN inference and centre-of-gravity defuzzification."""
        i, a0, _, a1 = _active_terms(e, self._half_e)  # terms i, i + 1 of e
        j, b0, _, b1 = _active_terms(de, self._half_de)  # terms j, j + 1 of de
        row0 = self.rules[i]
        row1 = self.rules[i + 1]
        k00, k01, k10, k11 = row0[j], row0[j + 1], row1[j], row1[j + 1]
        w00 = a0 if a0 < b0 else b0  # MIN: firing strength of each rule
        w01 = a0 if a0 < b1 else b1
        w10 = a1 if a1 < b0 else b0
        w11 = a1 if a1 < b1 else b1
        strength = self._strength  # all zero between calls
        if w00 > strength[k00]:  # MAX: aggregation per output term
            strength[k00] = w00
        if w01 > strength[k01]:
            strength[k01] = w01
        if w10 > strength[k10]:
            strength[k10] = w10
        if w11 > strength[k11]:
            strength[k11] = w11
        singletons = self.singletons
        num = 0.0
        den = 0.0
        for k in (k00, k01, k10, k11):
            w = strength[k]
            if w:  # each term once: it is cleared when counted
                num += w * singletons[k]
                den += w
                strength[k] = 0.0
        return num / den
