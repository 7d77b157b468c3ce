"""The PI-FC component: one PI-fuzzy controller with its reference filter (Fig. 4)."""

from ...core import paper_case
from ...core.pifc import PIFCParameters, PIFuzzyController
from ..interface import Block, Component, calculated_parameter, integer_parameter, parameter, real_input, real_output

__all__ = ["COMPONENT", "PIFCBlock"]

# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: 50 s of the response to a unit
# reference with y = 0 (no plant): filter and integral action.  A whole multiple of 500 h: the FMU Compliance
# Checker with no option steps by stopTime / 500, whatever the DefaultExperiment's stepSize.
_STOP_TIME = 50.0
_DESCRIPTION = (
    "PI-fuzzy controller with integration of the control signal and reference filter (Fig. 4), "
    "tuned by the Extended Symmetrical Optimum method (12), (18), (19). Samples its inputs at the "
    "start of each communication step; the output u read after doStep(t_k, h) is u_k, held over "
    "the step. A step of N h (N = 1, 2, ...) takes N samples with the inputs held; other steps are "
    "refused. One FMU type serves both loops, so what "
    "is in a loop's units declares no unit: r, y, r_f, e, B_e and B_de are in the unit of the "
    "loop's output (C-1: m/s; C-2: rad), u and B_du in that of the plant input u drives."
)

# What is in the loop's units declares no unit (None): one FMU type serves C-1 (m/s) and C-2 (rad).
_VARIABLES = (
    real_input("r", 1.0, None, "reference input r, unfiltered (v_r for C-1, theta_r for C-2)"),
    real_input("y", 0.0, None, "controlled output y (v for C-1, theta for C-2)"),
    real_output("u", None, "control signal u_k = u_{k-1} + du_k", "discrete"),
    real_output("r_f", None, "filtered reference r~_k", "discrete"),
    real_output("e", None, "control error e_k = r~_k - y_k", "discrete"),
    parameter("beta", paper_case.BETA, "1", "ESO design parameter beta > 1 (Fig. 5 covers 1 < beta < 20)"),
    parameter("T_sigma", paper_case.T_SIGMA, "s", "time constant of the nominal plant H_p (2), > 0"),
    parameter("k_p", paper_case.K_P, None, "gain of the nominal plant H_p (2), > 0 (unit of y per unit of u, per s)"),
    parameter("h", paper_case.H, "s", "sampling period, 0 < h < 2 T_c; the communication step must be a whole multiple of it"),
    parameter("B_e", paper_case.B_E1, None, "scale factor of the error e, > 0 (C-1: 0.3, C-2: 0.45)"),
    parameter("m", paper_case.M, "1", "output singleton PS/NS at +-m B_du; 0 < m < n < p < 2"),
    parameter("n", paper_case.N, "1", "output singleton PM/NM at +-n B_du"),
    parameter("p", paper_case.P, "1", "output singleton PB/NB at +-p B_du"),
    integer_parameter("mode", 0, 0, 1, "0: PI-fuzzy controller; 1: linear PI (17)"),
    integer_parameter("ref_filter", paper_case.REF_FILTER, 0, 2, "reference filter: 0 none, 1 eq. (15), 2 eq. (16)"),
    calculated_parameter("K_P", None, "proportional gain of the digital PI (18), unit of u per unit of e"),
    calculated_parameter("K_I", None, "integral gain of the digital PI (18), unit of u per unit of e"),
    calculated_parameter("lambda", "1", "lambda = K_I / K_P (18)"),
    calculated_parameter("B_de", None, "scale factor of the error increment, lambda B_e (19)"),
    calculated_parameter("B_du", None, "scale factor of the control increment, K_I B_e (19)"),
)



class PIFCBlock(Block):
    """:class:`~wmr_cosim.core.pifc.PIFuzzyController`: samples r, y at the start of each step, outputs u, r_f, e."""

    @staticmethod
    def core(values):
        """:class:`PIFCParameters` from parameter values (validates them)."""
        return PIFCParameters(
            beta=values["beta"], T_sigma=values["T_sigma"], k_p=values["k_p"], h=values["h"], B_e=values["B_e"],
            m=values["m"], n=values["n"], p=values["p"], mode=int(values["mode"]),
            ref_filter=int(values["ref_filter"]),
        )

    @staticmethod
    def calculated(values):
        t = PIFCBlock.core(values).tuning  # (18), (19)
        return {"K_P": t.K_P, "K_I": t.K_I, "lambda": t.lam, "B_de": t.B_de, "B_du": t.B_du}

    def __init__(self, values, start_time):
        params = self.core(values)
        self.controller = PIFuzzyController(params)  # at rest: u_{-1} = 0, e_{-1} = 0
        self.sampling_period = params.h

    def outputs(self):
        c = self.controller
        return c.u, c.r_f, c.e

    def sample(self, t, inputs):
        c = self.controller
        u = c.step(*inputs)
        return u, c.r_f, c.e

    def get_state(self):
        return self.controller.get_state()

    def set_state(self, state):
        self.controller.set_state(state)


COMPONENT = Component("pifc", _DESCRIPTION, _VARIABLES, PIFCBlock, _STOP_TIME, sampled=True)
