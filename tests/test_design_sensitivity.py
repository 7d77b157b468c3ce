"""Sensitivity models of section V against the printed (24), (26) and central finite differences."""

import csv
import math

import numpy as np
import pytest
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.design.loops import closed_loop_13, eso_closed_loop
from wmr_cosim.design.sensitivity import (NominalLoop, closed_loop_24, closed_loop_24_matrices, sensitivity_model,
                                          sensitivity_response, write_sensitivity)
from wmr_cosim.figures.design import plot_sensitivity

LOOPS = [NominalLoop(4.0, 1.0, 1.0), NominalLoop(6.0, 0.5, 2.0), NominalLoop(2.2, 1.7, 0.3)]
SETS = [(p, i) for p in ("k_p", "T_sigma") for i in ("reference", "disturbance")]


def printed_24(beta, k_p0, T0, k_p, T):
    """(24) exactly as printed: A (3x3) and B (3x2, columns r, d)."""
    g = k_p / (math.sqrt(beta) * k_p0 * T0 * T)
    A = np.array([[0, 1, 0], [-g, -1 / T, g], [-1 / (beta * T0), 0, 0]])
    B = np.array([[0, 0], [g, k_p / T], [1 / (beta * T0), 0]])
    return A, B


def exact_step(A, b, t):
    """x(t_k) after a unit step of the input with column b, by the exact recurrence x+ = Phi x + Gamma."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, b
    E = scipy.linalg.expm(M * (t[1] - t[0]))
    Phi, Gamma = E[:n, :n], E[:n, n]
    x = np.zeros((len(t), n))
    for k in range(1, len(t)):
        x[k] = Phi @ x[k - 1] + Gamma
    return x


def output_of_24(loop, param, input, value, t):
    """y(t) of the printed (24) with ``param`` set to ``value``, the PI tuned on the nominal point."""
    plant = {"k_p": loop.k_p0, "T_sigma": loop.T_sigma0, param: value}
    A, B = printed_24(loop.beta, loop.k_p0, loop.T_sigma0, plant["k_p"], plant["T_sigma"])
    return exact_step(A, B[:, 0 if input == "reference" else 1], t)[:, 0]


@pytest.mark.parametrize("loop", LOOPS)
def test_module_24_is_the_printed_24(loop):
    for k_p, T in ((loop.k_p0, loop.T_sigma0), (1.3 * loop.k_p0, 0.8 * loop.T_sigma0)):
        A, B = closed_loop_24_matrices(loop, k_p, T)
        A_p, B_p = printed_24(loop.beta, loop.k_p0, loop.T_sigma0, k_p, T)
        np.testing.assert_allclose(A, A_p, rtol=1e-14)
        np.testing.assert_allclose(B, B_p, rtol=1e-14)


@pytest.mark.parametrize("loop", LOOPS)
def test_nominal_24_has_the_transfer_functions_of_13_and_of_the_eso_loop(loop):
    """r -> y of (24) is (13); d -> y is H_p / (1 + H_0) of the loop built from (2), (11), (12)."""
    sys = closed_loop_24(loop)
    H0, _ = eso_closed_loop(loop.beta, loop.T_sigma0, loop.k_p0)
    from wmr_cosim.design.loops import plant_2

    Hd = plant_2(loop.T_sigma0, loop.k_p0) / (1 + H0)
    for w in np.geomspace(1e-3, 1e2, 31):
        G = sys(1j * w)
        assert G[0, 0] == pytest.approx(complex(closed_loop_13(loop.beta, loop.T_sigma0)(1j * w)), rel=1e-10)
        assert G[0, 1] == pytest.approx(complex(Hd(1j * w)), rel=1e-9)


def test_k_p_reference_model_is_the_printed_26():
    """(26): the lambda_2 row and lambda_3 row as printed, on a case with k_p0, T_sigma0 != 1."""
    beta, k0, T0 = 6.0, 2.0, 0.5
    m = sensitivity_model(NominalLoop(beta, T0, k0), "k_p")
    a = 1 / (math.sqrt(beta) * T0**2)  # coefficient of lambda_1, lambda_3 in (26)
    c = 1 / (math.sqrt(beta) * k0 * T0**2)  # coefficient of x_10, x_30, r in (26)
    np.testing.assert_allclose(m.A, [[0, 1, 0], [-a, -1 / T0, a], [-1 / (beta * T0), 0, 0]], rtol=1e-14)
    np.testing.assert_allclose(m.A_alpha, [[0, 0, 0], [-c, 0, c], [0, 0, 0]], rtol=1e-14)
    np.testing.assert_allclose(m.B_alpha[:, 0], [0, c, 0], rtol=1e-14)


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("param, input", SETS)
def test_sensitivity_function_equals_central_finite_differences(loop, param, input):
    """sigma against (y(alpha0 (1 + eps)) - y(alpha0 (1 - eps))) / (2 eps alpha0) of (24): rel. error < 1e-3."""
    r = sensitivity_response(loop, param, input, points=1201)
    alpha0 = loop.nominal(param)
    eps = 1e-4
    y_plus = output_of_24(loop, param, input, alpha0 * (1 + eps), r.time)
    y_minus = output_of_24(loop, param, input, alpha0 * (1 - eps), r.time)
    fd = (y_plus - y_minus) / (2 * eps * alpha0)
    error = np.max(np.abs(r.sigma - fd)) / np.max(np.abs(r.sigma))
    assert error < 1e-3
    assert error < 1e-6  # what the exact simulation actually gives: O(eps^2)
    np.testing.assert_array_equal(r.sigma, r.lambdas[0])
    np.testing.assert_allclose(r.y, output_of_24(loop, param, input, alpha0, r.time), atol=1e-12)


@pytest.mark.parametrize("param, input", SETS)
def test_state_sensitivities_equal_finite_differences(param, input):
    """lambda_2 and lambda_3 too, against finite differences of x2 and x3."""
    loop = LOOPS[0]
    r = sensitivity_response(loop, param, input, stop_time=30.0, points=601)
    col = 0 if input == "reference" else 1
    states = []
    for s in (1, -1):
        plant = {"k_p": 1.0, "T_sigma": 1.0, param: 1.0 + s * 1e-4}
        A, B = printed_24(4.0, 1.0, 1.0, plant["k_p"], plant["T_sigma"])
        states.append(exact_step(A, B[:, col], r.time))
    fd = (states[0] - states[1]) / 2e-4
    for j in range(3):
        assert np.max(np.abs(r.lambdas[j] - fd[:, j])) < 1e-6 * np.max(np.abs(r.lambdas[j]))


def test_prediction_error_is_second_order_in_delta():
    """y0 + sigma delta alpha0 misses the true response by O(delta^2): halving delta quarters the error."""
    loop = LOOPS[0]
    for param, input in SETS:
        errors = [sensitivity_response(loop, param, input, delta=d).prediction_error() for d in (0.1, 0.05)]
        assert 3.5 < errors[0] / errors[1] < 4.5


def test_prediction_columns_against_an_independent_perturbed_run(tmp_path):
    loop = LOOPS[0]
    r = sensitivity_response(loop, "k_p", "disturbance", delta=0.2)
    np.testing.assert_allclose(r.y_perturbed, output_of_24(loop, "k_p", "disturbance", 1.2, r.time), atol=1e-12)
    np.testing.assert_allclose(r.y_predicted, r.y + 0.2 * r.sigma, rtol=1e-14)
    assert r.prediction_error() == pytest.approx(np.max(np.abs(r.y_predicted - r.y_perturbed)))
    assert r.prediction_error() < 0.3 * r.perturbation()
    assert r.perturbed_stable
    csv_path, png_path = write_sensitivity(tmp_path, r)
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", "y", "sigma", "lambda_1", "lambda_2", "lambda_3", "y_predicted", "y_perturbed"]
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(data[:, 2], r.sigma, rtol=1e-10, atol=1e-14)
    assert png_path.read_bytes()[:4] == b"\x89PNG"


def test_defaults_and_columns_without_delta():
    r = sensitivity_response(NominalLoop(), "T_sigma", "reference")
    assert r.time[0] == 0.0 and r.time[-1] == pytest.approx(40.0) and len(r.time) == 2001
    assert list(r.columns()) == ["time", "y", "sigma", "lambda_1", "lambda_2", "lambda_3"]
    assert r.prediction_error() is None
    # the integrator of the PI: y -> 1 whatever T_sigma, so sigma -> 0
    long = sensitivity_response(NominalLoop(), "T_sigma", "reference", stop_time=200.0)
    assert abs(long.sigma[-1]) < 1e-6 * np.max(np.abs(long.sigma))


@pytest.mark.parametrize("beta", [2.0, 4.0, 9.0])
def test_a_perturbation_that_destabilises_the_loop_is_flagged(beta):
    """Routh on (24): s^3 + s^2/T + g s + g/(beta T0) is stable iff T_sigma < beta T_sigma0, for any k_p."""
    loop = NominalLoop(beta=beta)
    below = sensitivity_response(loop, "T_sigma", "reference", points=11, delta=0.99 * beta - 1)
    above = sensitivity_response(loop, "T_sigma", "reference", points=11, delta=1.01 * beta - 1)
    assert below.perturbed_stable and not above.perturbed_stable
    assert sensitivity_response(loop, "k_p", "disturbance", points=11, delta=50.0).perturbed_stable
    assert sensitivity_response(loop, "k_p", "disturbance", points=11, delta=-0.99).perturbed_stable


@pytest.mark.parametrize("kwargs, message", [
    (dict(param="k"), "param = 'k' is not allowed"),
    (dict(input="step"), "input = 'step' is not allowed"),
    (dict(delta=-1.0), "delta = -1 is not allowed"),
    (dict(stop_time=0.0), "stop_time = 0 is not allowed"),
    (dict(points=1), "points = 1 is not allowed"),
])
def test_bad_arguments_are_refused(kwargs, message):
    args = dict(param="k_p", input="reference") | kwargs
    with pytest.raises(ParameterError, match=message):
        sensitivity_response(NominalLoop(), **args)


def test_bad_nominal_loop_is_refused():
    with pytest.raises(ParameterError, match="beta = 25 is not allowed"):
        NominalLoop(beta=25.0)
    with pytest.raises(ParameterError, match="T_sigma = 0 is not allowed"):
        NominalLoop(T_sigma0=0.0)
    with pytest.raises(ParameterError, match="k_p = -1 is not allowed"):
        NominalLoop(k_p0=-1.0)


@pytest.mark.parametrize("param, input, a", [("k_p", "reference", "k_p"), ("T_sigma", "disturbance", r"T_\Sigma")])
def test_sensitivity_figure_draws_the_models(param, input, a):
    """Top: y0, the true y at alpha0 (1 + delta) and the prediction, from the printed (24); bottom:
    lambda_1..3 against central finite differences of the printed (24), as above."""
    loop = NominalLoop(4.0, 1.0, 1.0)
    r = sensitivity_response(loop, param, input, stop_time=30.0, points=301, delta=0.2)
    fig = plot_sensitivity(r)
    top, bottom = fig.axes
    col = 0 if input == "reference" else 1
    states = []
    for value in (1.0, 1.2, 1 + 1e-4, 1 - 1e-4):
        plant = {"k_p": 1.0, "T_sigma": 1.0, param: value}
        A, B = printed_24(4.0, 1.0, 1.0, plant["k_p"], plant["T_sigma"])
        states.append(exact_step(A, B[:, col], r.time))
    nominal, perturbed, plus, minus = states
    lambdas = (plus - minus) / 2e-4  # O(eps^2) = 1e-8 off, relative
    change = "+20 %"
    lines = {ln.get_label(): ln for ln in top.get_lines() if not ln.get_label().startswith("_")}
    assert list(lines) == [r"nominal $y_0$", rf"true $y$, ${a}$ {change}",
                           rf"prediction $y_0 + \sigma\,\Delta {a}$, ${a}$ {change}"]
    y0, y_true, y_pred = (np.asarray(ln.get_ydata()) for ln in lines.values())
    for ln in lines.values():
        np.testing.assert_array_equal(ln.get_xdata(), r.time)
    np.testing.assert_allclose(y0, nominal[:, 0], atol=1e-12)
    np.testing.assert_allclose(y_true, perturbed[:, 0], atol=1e-12)
    np.testing.assert_allclose(y_pred, nominal[:, 0] + 0.2 * lambdas[:, 0], atol=1e-6 * np.abs(lambdas).max())
    assert np.abs(y_true - y0).max() > 0.05  # the three top curves are not one curve
    curves = {ln.get_label(): np.asarray(ln.get_ydata()) for ln in bottom.get_lines()
              if not ln.get_label().startswith("_")}
    assert list(curves) == [r"$\sigma = \lambda_1$", r"$\lambda_2$", r"$\lambda_3$"]
    for j, values in enumerate(curves.values()):
        scale = np.abs(lambdas[:, j]).max()
        np.testing.assert_allclose(values, lambdas[:, j], atol=1e-6 * scale, err_msg=f"lambda_{j + 1}")
    assert top.get_ylabel() == "y" and bottom.get_xlabel() == "time (s)"
    assert bottom.get_ylabel() == rf"$\partial x_j / \partial {a}$"
    assert top.get_title() == (f"{input} step, sensitivity to ${a}$ ($\\beta$ = 4, "
                               "$T_{\\Sigma 0}$ = 1 s, $k_{p0}$ = 1)")
    assert [t.get_text() for t in top.get_legend().get_texts()] == list(lines)
    assert [t.get_text() for t in bottom.get_legend().get_texts()] == list(curves)
