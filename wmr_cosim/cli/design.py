"""Subcommands of ``wmr-cosim``: tune, design, sensitivity (the controller design tools).

This module only parses and prints; the work is in :mod:`wmr_cosim.design`.
"""

import argparse
import contextlib
import json
import math
import re
import textwrap

from . import add_command
from ..core import paper_case
from ..core.errors import UserError
from ..numerals import finite_number, parse_integer

__all__ = ["add_commands"]

# The flag of each parameter the design tools name in their errors (DesignParameterError.names).
_FLAGS = {"beta": "--beta", "T_sigma": "--t-sigma", "k_p": "--k-p", "h": "--h", "B_e": "--b-e", "m": "--m",
          "n": "--n", "p": "--p", "beta_min": "--beta-min", "beta_max": "--beta-max", "points": "--points",
          "band": "--band", "stop_time": "--stop-time", "delta": "--delta", "param": "--param", "input": "--input"}

# The ranges of the design tools (wmr_cosim.design.guard, .tuning), for the help and for a value
# that is no number; the tools check them and say them again.
_TIME = "from 1e-09 to 1e+09 s"
_GAIN = "from 1e-12 to 1e+12"
_MNP = "1e-06 <= m < n < p < 2"

# argparse takes "-1e300", "-inf" and "-nan" for options (only "-1" and "-.5" look like numbers to it), so
# "--beta -1e300" would say "expected one argument"; with this they reach the flag's check and its message.
_NEGATIVE_NUMBER = re.compile(r"^-(?:[0-9]|\.[0-9]|inf|nan)", re.IGNORECASE)


class _Given(argparse.Action):
    """Store the value and note the flag in ``namespace.given``: errors name the flags the user gave."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        namespace.given = getattr(namespace, "given", frozenset()) | {option_string}


def _real(allowed):
    """An argparse ``type``: a finite decimal numeral; the message of anything else says ``allowed``."""
    def real(text):
        try:
            return finite_number(text)
        except argparse.ArgumentTypeError as e:
            raise argparse.ArgumentTypeError(f"{e}: it must be {allowed}") from None

    return real


def _integer(allowed):
    """An argparse ``type``: a decimal integer; its range is checked by the design tools, which name it."""
    def integer(text):
        try:
            return parse_integer(text, -math.inf, math.inf)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a decimal integer: it must be in {allowed}") from None

    return integer


def _option(p, flag, kind, allowed, **kwargs):
    """A number option of a design tool: checked by ``kind`` (:func:`_real` or :func:`_integer`), noted as given."""
    p.add_argument(flag, type=kind(allowed), action="given", **kwargs)


def _parser(subparsers, name, func, help, description, epilog):
    p = add_command(subparsers, name, func, help, description=textwrap.fill(description, 79))
    p.epilog = epilog
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.register("action", "given", _Given)
    if isinstance(getattr(p, "_negative_number_matcher", None), re.Pattern):
        p._negative_number_matcher = _NEGATIVE_NUMBER
    return p


@contextlib.contextmanager
def _naming_flags(args):
    """A DesignParameterError becomes a UserError that starts with the flags it is about, those the user gave
    first: ``--b-e: B_e = 1e+308 is not allowed: it must be > 0, from 1e-12 to 1e+12``."""
    from ..design.guard import DesignParameterError

    try:
        yield
    except DesignParameterError as e:
        flags = [_FLAGS[name] for name in e.names if name in _FLAGS]
        given = [flag for flag in flags if flag in getattr(args, "given", ())]
        prefix = ", ".join(given or flags)
        raise UserError(f"{prefix}: {e}" if prefix else str(e)) from None


def add_commands(subparsers):
    """Register tune, design and sensitivity on the ``wmr-cosim`` subparsers."""
    _add_tune(subparsers)
    _add_design(subparsers)
    _add_sensitivity(subparsers)


# --- tune ---------------------------------------------------------------------------------


def _add_tune(subparsers):
    p = _parser(
        subparsers, "tune", _tune,
        "the development steps of section III: ESO tuning (12), digital PI (18), fuzzy scales (19)",
        "Compute the PI-fuzzy controller of one loop from the plant (2) and the design choices: "
        "k_c, T_c by the ESO method (12) (step 3); K_P, K_I, lambda of the quasi-continuous digital "
        "PI (18) (step 6); B_de, B_du by modal equivalence (19) and the output singleton positions "
        "(step 7).",
        "example (the paper's velocity loop, section IV):\n"
        "  wmr-cosim tune --beta 4 --t-sigma 1 --k-p 1 --h 0.1 --b-e 0.3\n"
        "  -> K_P 0.49375, K_I 0.0125, lambda 0.0253165, B_de 0.00759494, B_du 0.00375\n"
        "     (the paper prints 0.4938, 0.0125, 0.0253, 0.0076, 0.0037)",
    )
    _option(p, "--beta", _real, "1 < beta < 20", required=True, metavar="B",
            help="ESO design parameter, 1 < B < 20 (the range of the Fig. 5 diagrams; step 2)")
    _option(p, "--t-sigma", _real, _TIME, required=True, metavar="T",
            help=f"plant time constant T_sigma of (2), {_TIME}")
    _option(p, "--k-p", _real, _GAIN, required=True, metavar="K", help=f"plant gain k_p of (2), {_GAIN}")
    _option(p, "--h", _real, "from 1e-09 s to below 2 T_c = 2 beta T_sigma", required=True, metavar="H",
            help="sampling period, in s, 1e-9 <= H < 2 T_c = 2 B T (step 5)")
    _option(p, "--b-e", _real, _GAIN, required=True, metavar="BE",
            help=f"scale B_e of the input e of the fuzzy block, {_GAIN}, in the unit of e (step 7)")
    _option(p, "--m", _real, _MNP, default=paper_case.M, metavar="M",
            help=f"singleton position m, 1e-6 <= m < n < p < 2 (default {paper_case.M:g}, as in section IV)")
    _option(p, "--n", _real, _MNP, default=paper_case.N, metavar="N",
            help=f"singleton position n (default {paper_case.N:g})")
    _option(p, "--p", _real, _MNP, default=paper_case.P, metavar="P",
            help=f"singleton position p (default {paper_case.P:g})")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (keys k_c, T_c, K_P, K_I, lambda, B_de, B_du, singletons) "
                        "instead of the table")


def _tune(args):
    from ..design.tuning import development_steps

    with _naming_flags(args):
        steps = development_steps(args.beta, args.t_sigma, args.k_p, args.h, args.b_e, args.m, args.n, args.p)
    if args.json:
        print(json.dumps(steps.as_dict()))
    else:
        print("PI-fuzzy controller, development steps 3, 6 and 7 of section III")
        print(steps.table())


# --- design -------------------------------------------------------------------------------


def _add_design(subparsers):
    p = _parser(
        subparsers, "design", _design,
        "the Fig. 5 design diagrams: overshoot, settling times, phase margin versus beta",
        "Compute the performance indices of Fig. 5 from (13) and (14) on a geometric grid of beta "
        "and write DIR/design.csv (columns beta, overshoot_pct, settling_time, first_settling_time, "
        "phase_margin_deg) and DIR/design.png (the four curves). The step response indices are those "
        "of H_RF(s) H(s), from the unfiltered reference through the chosen reference filter; times are "
        "normalised by T_sigma (t_s / T_sigma, t_1 / T_sigma). The phase margin is that of the open loop "
        "(14) whatever the filter, which is outside the loop.",
        "examples:\n"
        "  wmr-cosim design --out out/design                 # no filter, beta from 1.05 to 20\n"
        "  wmr-cosim design --out out/d15 --filter 15 --band 0.05\n"
        "  wmr-cosim design --out out/d16 --filter 16        # starts at beta = 2.65: (16) needs beta > 2.618",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    _option(p, "--beta-min", _real, "1 < beta_min < 20", default=None, metavar="B",
            help="first beta, > 1 (default 1.05; with --filter 16 default 2.65, and a value <= 2.618 "
                 "is refused since (16) exists only for beta > 2.618); closer to 1 (or to 2.618 with (16)) "
                 "than about 1.0064 (2.6301) the responses are too slow to resolve, and it is refused")
    _option(p, "--beta-max", _real, "1 < beta_max <= 20", default=20.0, metavar="B",
            help="last beta, <= 20 where the diagrams stop (default 20)")
    _option(p, "--points", _integer, "2..10000", default=200, metavar="N",
            help="number of beta values, geometric spacing, 2..10000 (default 200)")
    p.add_argument("--filter", choices=("none", "15", "16"), default="none", action="given",
                   help="reference filter before the loop: none, (15) 1/(1 + beta T s), or (16) (default none)")
    _option(p, "--band", _real, "1e-06 <= band < 1", default=0.02, metavar="F",
            help="settling band, relative to the final value, 1e-6 <= F < 1 (default 0.02, i.e. +-2 %%)")


def _design(args):
    from ..design.guard import extreme_values
    from ..design.fig5 import BETA_MIN_DEFAULT_16, beta_grid, design_diagrams, write_design

    with _naming_flags(args):
        betas = beta_grid(args.beta_min, args.beta_max, args.points, args.filter, args.band)
    if args.filter == "16" and args.beta_min is None:
        print(f"note: with reference filter (16) the grid starts at beta = {BETA_MIN_DEFAULT_16:g} "
              "((16) exists only for beta > 2.618)")
    with _naming_flags(args), extreme_values(beta_min=betas[0], beta_max=betas[-1], band=args.band):
        diagrams = design_diagrams(betas, args.filter, args.band)
    csv_path, png_path = write_design(args.out, diagrams)
    print(f"beta from {betas[0]:g} to {betas[-1]:g}, {len(betas)} points, reference filter {args.filter}, "
          f"band +-{100 * args.band:g} %")
    if betas[0] <= paper_case.BETA <= betas[-1]:  # the paper's beta
        from ..design.fig5 import performance_indices

        q = performance_indices(paper_case.BETA, args.filter, args.band)
        print(f"at beta = {paper_case.BETA:g}: overshoot {q.overshoot_pct:.2f} %, t_s/T_sigma {q.settling_time:.3f}, "
              f"t_1/T_sigma {q.first_settling_time:.3f}, phase margin {q.phase_margin_deg:.2f} deg")
    print(f"wrote {csv_path}")
    print(f"wrote {png_path}")


# --- sensitivity --------------------------------------------------------------------------


def _add_sensitivity(subparsers):
    p = _parser(
        subparsers, "sensitivity", _sensitivity,
        "the sensitivity models of section V: output sensitivity to k_p or T_sigma after a step",
        "Simulate the closed loop (24) (continuous PI tuned by (12) on the nominal plant) after a unit "
        "step of the reference (d = 0) or of the disturbance (r = 0), with the sensitivity model "
        "lambda' = A lambda + A_alpha x0 + B_alpha u with respect to alpha = k_p or T_sigma ((25), (26) "
        "and the three other sets of docs/sensitivity.md). Writes DIR/sensitivity.csv (columns time in s, "
        "y the nominal output, sigma = dy/dalpha, lambda_1..lambda_3 = dx_j/dalpha; with --delta also "
        "y_predicted = y + sigma delta alpha0 and y_perturbed, the true output with alpha0 (1 + delta)) "
        "and DIR/sensitivity.png.",
        "examples:\n"
        "  wmr-cosim sensitivity --param k_p --input reference --out out/s1          # the paper's (26)\n"
        "  wmr-cosim sensitivity --param T_sigma --input disturbance --delta 0.2 --out out/s4",
    )
    p.add_argument("--param", choices=("k_p", "T_sigma"), required=True, action="given",
                   help="the plant parameter alpha of the sensitivity functions")
    p.add_argument("--input", choices=("reference", "disturbance"), required=True, action="given",
                   help="unit step of the reference r (d = 0) or of the disturbance d (r = 0)")
    _option(p, "--beta", _real, "1 < beta < 20", default=paper_case.BETA, metavar="B",
            help=f"ESO design parameter, 1 < B < 20 (default {paper_case.BETA:g}, the paper's)")
    _option(p, "--t-sigma", _real, _TIME, default=paper_case.T_SIGMA, metavar="T",
            help=f"nominal plant time constant T_sigma0, {_TIME} (default {paper_case.T_SIGMA:g})")
    _option(p, "--k-p", _real, _GAIN, default=paper_case.K_P, metavar="K",
            help=f"nominal plant gain k_p0, {_GAIN} (default {paper_case.K_P:g})")
    _option(p, "--stop-time", _real, "from 1e-06 to 1e+06 times T_c = beta T_sigma", default=None, metavar="S",
            help="end of the response, in s, from 1e-6 to 1e6 times B T (default 10 B T, i.e. "
                 f"{10 * paper_case.BETA * paper_case.T_SIGMA:g} s for the defaults)")
    _option(p, "--points", _integer, "2..1000000", default=2001, metavar="N",
            help="number of time points from 0 to the stop time, 2..1000000 (default 2001)")
    _option(p, "--delta", _real, "> -1", default=None, metavar="D",
            help="relative change of alpha for the first-order prediction, > -1, with alpha0 (1 + D) in the "
                 "range of alpha (0.2 is +20 %%); adds y_predicted and y_perturbed and prints the largest "
                 "prediction error")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")


def _sensitivity(args):
    import numpy as np

    from ..design.guard import extreme_values
    from ..design.sensitivity import NominalLoop, sensitivity_response, write_sensitivity

    with _naming_flags(args), extreme_values(beta=args.beta, T_sigma=args.t_sigma, k_p=args.k_p,
                                             stop_time=args.stop_time, delta=args.delta):
        loop = NominalLoop(args.beta, args.t_sigma, args.k_p)
        r = sensitivity_response(loop, args.param, args.input, args.stop_time, args.points, args.delta)
    csv_path, png_path = write_sensitivity(args.out, r)
    i = int(np.argmax(np.abs(r.sigma)))
    print(f"{args.input} step, alpha = {args.param} (nominal {loop.nominal(args.param):g}), "
          f"beta = {loop.beta:g}, T_sigma0 = {loop.T_sigma0:g} s, k_p0 = {loop.k_p0:g}")
    print(f"largest |sigma| = {abs(r.sigma[i]):.6g} at t = {r.time[i]:.4g} s")
    if r.delta is not None:
        error, change = r.prediction_error(), r.perturbation()
        share = f" ({100 * error / change:.1f} % of it)" if change > 0 else ""
        print(f"delta = {r.delta:+g}: largest change of y, max |y_perturbed - y| = {change:.6g}; "
              f"largest first-order prediction error, max |y_predicted - y_perturbed| = {error:.6g}{share}")
        if not r.perturbed_stable:
            print(f"note: the loop with {args.param} = {loop.nominal(args.param) * (1 + r.delta):g} is unstable")
    print(f"wrote {csv_path}")
    print(f"wrote {png_path}")
