"""PI-fuzzy controller with integration of the control signal and reference filter (Fig. 4).

Every sample k::

    r~_k = RF(r_k)                        reference filter (15) or (16), or none
    e_k  = r~_k - y_k,   de_k = e_k - e_{k-1}
    du_k = FC(e_k, de_k)                  fuzzy block (Table I), or in linear mode
    du_k = K_P (de_k + lambda e_k)        (17)
    u_k  = u_{k-1} + du_k

The controller starts from rest, e_{-1} = 0 and u_{-1} = 0 (docs/cosimulation.md), so in
linear mode ``u_k = K_P e_k + K_I sum_{j<=k} e_j``.  All tuning comes from
:mod:`.eso_tuning`: (12), (18) and (19).

Standard library only: this module travels inside the PI-FC FMU.
"""

from dataclasses import dataclass

from . import paper_case
from .errors import ParameterError
from .eso_tuning import pifc_tuning
from .fuzzy import FuzzyBlock, FuzzyBlockParameters
from .reference_filter import REF_FILTER_15, REF_FILTER_NAMES, discrete_reference_filter

__all__ = ["MODE_FUZZY", "MODE_LINEAR", "PIFCParameters", "PIFuzzyController"]

MODE_FUZZY = 0
MODE_LINEAR = 1


@dataclass(frozen=True)
class PIFCParameters:
    """Design of one PI-FC: plant (k_p, T_sigma), beta, h, fuzzy block and options.

    ``mode`` is 0 (fuzzy) or 1 (linear PI (17)); ``ref_filter`` is 0 (none),
    1 (eq. 15) or 2 (eq. 16).  Construction validates every value and tunes the
    controller; the result is :attr:`tuning`.
    """

    beta: float = paper_case.BETA
    T_sigma: float = paper_case.T_SIGMA
    k_p: float = paper_case.K_P
    h: float = paper_case.H
    B_e: float = paper_case.B_E1
    m: float = paper_case.M
    n: float = paper_case.N
    p: float = paper_case.P
    mode: int = MODE_FUZZY
    ref_filter: int = REF_FILTER_15

    def __post_init__(self):
        if self.mode not in (MODE_FUZZY, MODE_LINEAR):
            raise ParameterError(f"mode = {self.mode!r} is not allowed: it must be 0 (fuzzy) or 1 (linear PI)")
        if self.ref_filter not in REF_FILTER_NAMES:
            raise ParameterError(
                f"ref_filter = {self.ref_filter!r} is not allowed: it must be 0 (none), 1 (eq. 15) or 2 (eq. 16)"
            )
        tuning = pifc_tuning(self.beta, self.T_sigma, self.k_p, self.h, self.B_e)
        object.__setattr__(self, "tuning", tuning)
        object.__setattr__(
            self, "fuzzy_block", FuzzyBlockParameters(self.B_e, tuning.B_de, tuning.B_du, self.m, self.n, self.p)
        )
        # Validates beta for (16) as well.
        discrete_reference_filter(self.ref_filter, self.beta, self.T_sigma, self.h)


class PIFuzzyController:
    """One PI-FC (C-1 or C-2) with its incremental state.

    Parameters
    ----------
    params : PIFCParameters
    """

    def __init__(self, params):
        self.params = params
        self.tuning = params.tuning
        self.reference_filter = discrete_reference_filter(params.ref_filter, params.beta, params.T_sigma, params.h)
        self.fuzzy_block = FuzzyBlock(params.fuzzy_block)
        self._linear = params.mode == MODE_LINEAR
        self.r_f = 0.0  # filtered reference r~_k
        self.e = 0.0  # control error e_k (e_{-1} = 0)
        self.u = 0.0  # control signal u_k (u_{-1} = 0)

    def step(self, r, y):
        """One sample: return u_k from the reference r_k and the measured output y_k."""
        r_f = self.reference_filter(r)
        e = r_f - y
        de = e - self.e
        if self._linear:
            t = self.tuning
            du = t.K_P * (de + t.lam * e)  # (17)
        else:
            du = self.fuzzy_block(e, de)
        self.r_f = r_f
        self.e = e
        self.u += du
        return self.u

    def get_state(self):
        """Everything the next sample depends on, as plain data: r~, e_{k-1}, u_{k-1} and the filter memory."""
        return (self.r_f, self.e, self.u, self.reference_filter.get_state())

    def set_state(self, state):
        """Restore what :meth:`get_state` returned."""
        r_f, e, u, filter_state = state
        r_f, e, u = float(r_f), float(e), float(u)
        self.reference_filter.set_state(filter_state)
        self.r_f, self.e, self.u = r_f, e, u
