"""The numpy step responses of the design tools (wmr_cosim.design.lti) against scipy and python-control.

python-control stays the independent check: its ``step_response`` and ``forced_response`` step
the same exact recurrence with scipy's ``expm`` in a Python loop, its ``margin`` finds the
crossover from polynomial roots, so each comparison is between two exact computations and the
tolerances are round-off (said at each one).
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file

# python-control (0.9 s to import) is imported by the tests that use it, not at collection.

from wmr_cosim.design.fig5 import performance_indices, step_indices
from wmr_cosim.design.loops import (filtered_closed_loop, filtered_closed_loop_coefficients, open_loop_14,
                                    phase_margin_closed_form, reference_filter, closed_loop_13)
from wmr_cosim.design.lti import Interval, augmented, controllable_form, expm, step_samples
from wmr_cosim.design.sensitivity import (NominalLoop, closed_loop_24, sensitivity_response, sensitivity_system)

FILTERS = ("none", "15", "16")
BETAS = (1.3, 2.7, 4.0, 9.0, 3.0 + 2.0 * math.sqrt(2.0), 15.0)  # 9: triple pole of (13); 3 + 2 sqrt 2: double of (16)


def jordan(eigenvalue, size):
    return eigenvalue * np.eye(size) + np.eye(size, k=1)


@pytest.mark.parametrize("X", [
    np.array([[0.0]]),
    np.array([[-1.0, 2.0], [0.0, -1.0]]),
    jordan(-0.3, 4) * 7.0,  # defective, norm ~ 9: three squarings
    np.random.default_rng(1).normal(size=(6, 6)) * 40.0,  # large norm: many squarings
    np.block([[jordan(-2.0, 3), np.zeros((3, 3))], [np.eye(3), jordan(-2.0, 3)]]) * 1e3,
])
def test_expm_is_scipys(X):
    """Scaling and squaring of the Taylor series against scipy's Pade: relative 1e-12 of the largest entry
    (both are accurate to about ||X|| eps per squaring; here at most 1e-13 is seen)."""
    want = scipy.linalg.expm(X)
    got = expm(X)
    assert np.max(np.abs(got - want)) <= 1e-12 * max(np.max(np.abs(want)), 1e-300) or np.max(np.abs(want)) == 0.0


@pytest.mark.parametrize("kind", FILTERS)
@pytest.mark.parametrize("beta", [3.0, 9.0])
def test_realisation_is_python_controls(kind, beta):
    """The coefficients are python-control's product H_RF H, and the realisation scipy's tf2ss of them: equal bits."""
    num, den = filtered_closed_loop_coefficients(kind, beta, 1.3)
    tf = filtered_closed_loop(kind, beta, 1.3)
    if kind != "none":
        product = reference_filter(kind, beta, 1.3) * closed_loop_13(beta, 1.3)
        np.testing.assert_array_equal(np.ravel(product.num[0][0]), num)
        np.testing.assert_array_equal(np.ravel(product.den[0][0]), den)
    np.testing.assert_array_equal(np.ravel(tf.num[0][0]), num)
    for ours, scipys in zip(controllable_form(num, den), scipy.signal.tf2ss(num, den)):
        np.testing.assert_array_equal(ours, scipys)


@pytest.mark.parametrize("kind, beta", [(k, b) for k in FILTERS for b in BETAS if k != "16" or b > 2.62])
def test_sampled_step_response_is_python_controls(kind, beta):
    """y on a grid of 4001 samples against control.step_response: 1e-12 (the two recurrences differ in
    the order of their sums only; the response is of order 1 and the error grows like log2 N vs N eps).
    (16) exists only for beta > 2.618."""
    import control
    num, den = filtered_closed_loop_coefficients(kind, beta, 1.0)
    T = np.linspace(0.0, 60.0 * beta, 4001)
    M, z0, c = augmented(*controllable_form(num, den))
    y = step_samples(M, z0, T[1], len(T)) @ c[0]
    want = control.step_response(filtered_closed_loop(kind, beta, 1.0), T=T).outputs
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-12)


def reference_indices(kind, beta, band):
    """The Fig. 5 indices by python-control: its step response on the same grid as the module's,
    the crossings by brentq and the peak by minimize_scalar on y(t) = C expm(M t) of scipy."""
    import control
    sys = control.ss(filtered_closed_loop(kind, beta, 1.0))
    n = sys.A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = sys.A, sys.B[:, 0]

    def y_exact(t):
        return float(sys.C[0] @ scipy.linalg.expm(M * t)[:n, n] + sys.D[0, 0])

    final = float(np.real(control.dcgain(sys)))
    poles = sys.poles()
    t_end = (math.log(1 / band) + 12.0) / np.min(-poles.real)
    T = np.linspace(0.0, t_end, max(int(math.ceil(t_end * np.max(np.abs(poles)) * 20)) + 1, 2001))
    y = control.step_response(sys, T=T).outputs
    out = np.abs(y - final) > band * final
    assert not out[-len(T) // 10:].any()
    off = lambda t: abs(y_exact(t) - final) - band * final  # noqa: E731
    i, j = np.flatnonzero(~out)[0], np.flatnonzero(out)[-1]
    t_1 = scipy.optimize.brentq(off, T[i - 1], T[i], xtol=1e-13) if i else 0.0
    t_s = scipy.optimize.brentq(off, T[j], T[j + 1], xtol=1e-13)
    k = int(np.argmax(y))
    if 0 < k < len(T) - 1:
        peak = -scipy.optimize.minimize_scalar(lambda t: -y_exact(t), bounds=(T[k - 1], T[k + 1]), method="bounded",
                                               options={"xatol": 1e-12}).fun
    else:
        peak = y[k]
    overshoot = 100 * (peak - final) / final
    _, pm, _, _ = control.margin(open_loop_14(beta, 1.0))
    return (overshoot if overshoot > 1e-8 else 0.0), t_s, t_1, pm


@pytest.mark.parametrize("kind, beta, band", [
    ("none", 1.3, 0.02), ("none", 4.0, 0.02), ("none", 9.0, 0.05), ("none", 15.0, 1e-4),
    ("15", 2.7, 0.05), ("15", 9.0, 0.02), ("16", 2.7, 0.02), ("16", 3.0 + 2.0 * math.sqrt(2.0), 0.02),
    ("16", 9.0, 1e-3),
])
def test_indices_are_python_controls(kind, beta, band):
    """Every Fig. 5 index against python-control's computation: 1e-9, relative (times) or in percentage
    points (overshoot).  Both refine to round-off (brentq to 1e-13, the Taylor polynomial to 4e-16 of a
    grid step); what is left is the rounding of two different exact computations, ~1e-12 here, while
    any error of method (a crossing on the wrong grid step, a peak on a sample) would be 1e-3 or more.
    The phase margin: the closed form against control.margin, 1e-9 deg."""
    p = performance_indices(beta, kind, band)
    overshoot, t_s, t_1, pm = reference_indices(kind, beta, band)
    assert p.overshoot_pct == pytest.approx(overshoot, abs=1e-9)
    assert p.settling_time == pytest.approx(t_s, rel=1e-9)
    assert p.first_settling_time == pytest.approx(t_1, rel=1e-9)
    assert p.phase_margin_deg == pytest.approx(pm, abs=1e-9)
    assert p.phase_margin_deg == phase_margin_closed_form(beta)


def test_step_indices_takes_python_control_coefficients_and_matrices():
    """The three forms of a system give the same indices (the same realisation: equal bits)."""
    import control
    tf = control.tf([2.0, 3.0], [1.0, 1.2, 4.0])
    ss = control.ss(tf)
    by_tf = step_indices(tf, 0.05)
    assert step_indices(([2.0, 3.0], [1.0, 1.2, 4.0]), 0.05) == by_tf
    assert step_indices((ss.A, ss.B, ss.C, ss.D), 0.05) == by_tf
    assert by_tf.final_value == pytest.approx(0.75, rel=1e-14)


def test_interval_pieces_cover_a_long_sample_step():
    """A step of 2 s of a system with a pole at -10: ||M h|| = 20, cut into pieces of norm <= 1/2; the
    crossing of the level 0.5 by 1 - e^{-10 t} is ln 2 / 10, and the maximum, at the end, 1 - e^{-20}."""
    M, z0, c = augmented([[-10.0]], [10.0], [1.0], 0.0)
    interval = Interval(M, c[0], 2.0)
    assert interval.count >= 32 and len(interval.pieces(z0)) == interval.count
    assert interval.crossing(z0, 0.5) == pytest.approx(math.log(2.0) / 10.0, rel=1e-14)
    t, value = interval.maximum(z0)
    assert t == 2.0 and value == pytest.approx(1.0 - math.exp(-20.0), rel=1e-15)


def test_peak_inside_a_sample_step():
    """y = 1 - e^{-t} (cos t + sin t) of 2 / (s^2 + 2 s + 2): peak at pi, 1 + e^{-pi}, found between samples."""
    M, z0, c = augmented(*controllable_form([2.0], [1.0, 2.0, 2.0]))
    h = 0.3
    Z = step_samples(M, z0, h, 12)
    k = int(np.argmax(Z @ c[0]))
    interval = Interval(M, c[0], h)
    t, value = max((interval.maximum(Z[i]) for i in (k - 1, k)), key=lambda pair: pair[1])
    start = (k - 1) * h if interval.maximum(Z[k - 1])[1] >= interval.maximum(Z[k])[1] else k * h
    assert start + t == pytest.approx(math.pi, rel=1e-12)
    assert value == pytest.approx(1.0 + math.exp(-math.pi), rel=1e-14)


LOOPS = [NominalLoop(4.0, 1.0, 1.0), NominalLoop(6.0, 0.5, 2.0), NominalLoop(1.5, 1e-3, 1e4)]


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("param", ["k_p", "T_sigma"])
@pytest.mark.parametrize("input", ["reference", "disturbance"])
def test_sensitivity_responses_are_python_controls(loop, param, input):
    """Every column against control.forced_response of sensitivity_system and of the perturbed (24): 1e-11 of the
    column's largest value (the same recurrence, summed in another order, over 2001 samples)."""
    import control
    r = sensitivity_response(loop, param, input, points=2001, delta=0.3)
    want = control.forced_response(sensitivity_system(loop, param, input), T=r.time, U=np.ones_like(r.time))
    perturbed = closed_loop_24(loop, **{param: loop.nominal(param) * 1.3})
    col = 0 if input == "reference" else 1
    y_perturbed = control.forced_response(perturbed[:, col], T=r.time, U=np.ones_like(r.time)).outputs
    columns = {"y": (r.y, want.outputs[0]), "sigma": (r.sigma, want.outputs[1]),
               "y_perturbed": (r.y_perturbed, y_perturbed)}
    columns.update({f"x{j + 1}": (r.states[j], want.states[j]) for j in range(3)})
    columns.update({f"lambda_{j + 1}": (r.lambdas[j], want.states[3 + j]) for j in range(3)})
    for name, (got, expected) in columns.items():
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * np.max(np.abs(expected)), err_msg=name)


def test_response_property_is_python_controls():
    """SensitivityResponse.response is python-control's TimeResponseData of the same grid, computed when asked."""
    r = sensitivity_response(LOOPS[0], "k_p", "reference", points=501)
    resp = r.response
    np.testing.assert_array_equal(resp.time, r.time)
    np.testing.assert_allclose(resp.outputs[1], r.sigma, atol=1e-12)
    np.testing.assert_allclose(resp.states[:3], r.states, atol=1e-12)


def test_design_tools_import_neither_python_control_nor_matplotlib_unless_drawing(tmp_path):
    """tune and the computations of design and sensitivity stay off python-control and matplotlib (their
    imports alone took most of each command's second); writing a figure imports matplotlib, never control."""
    script = f"""
import json, sys
from wmr_cosim.cli import main
seen = {{}}
assert main(["tune", "--beta", "4", "--t-sigma", "1", "--k-p", "1", "--h", "0.1", "--b-e", "0.3", "--json"]) == 0
seen["tune"] = sorted(m for m in ("control", "matplotlib", "scipy") if m in sys.modules)
from wmr_cosim.design import beta_grid, design_diagrams, NominalLoop, sensitivity_response
design_diagrams(beta_grid(points=3))
sensitivity_response(NominalLoop(), "k_p", "reference", delta=0.2)
seen["compute"] = sorted(m for m in ("control", "matplotlib", "scipy") if m in sys.modules)
assert main(["design", "--points", "3", "--out", {str(tmp_path)!r}]) == 0
assert main(["sensitivity", "--param", "k_p", "--input", "reference", "--out", {str(tmp_path)!r}]) == 0
seen["draw"] = sorted(m for m in ("control", "matplotlib") if m in sys.modules)
print(json.dumps(seen))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout.splitlines()[-1])
    assert seen == {"tune": [], "compute": [], "draw": ["matplotlib"]}


def test_long_responses_are_drawn_through_their_extremes():
    """Above DRAWN_SAMPLES a curve keeps each run's smallest and largest sample: the same envelope, every
    peak (a one-sample spike included), the ends, in time order, from the samples themselves."""
    from wmr_cosim.figures.design import DRAWN_SAMPLES, plot_sensitivity, visible_samples

    t = np.linspace(0.0, 1.0, 100_001)
    y = np.sin(40 * t)
    y[54_321] = 3.0
    tv, yv = visible_samples(t, y)
    assert len(tv) <= DRAWN_SAMPLES + 2 and np.all(np.diff(tv) > 0)
    assert tv[0] == 0.0 and tv[-1] == 1.0 and yv.max() == 3.0 and yv.min() == y.min()
    np.testing.assert_array_equal(yv, y[np.searchsorted(t, tv)])
    short = np.linspace(0.0, 1.0, DRAWN_SAMPLES)
    assert visible_samples(short, short)[0] is short  # what the eye can see is drawn as it is
    r = sensitivity_response(LOOPS[0], "k_p", "reference", points=100_001, delta=0.2)
    fig = plot_sensitivity(r)
    for ax in fig.axes:
        for line, values in zip(ax.get_lines(), ((r.y, r.y_perturbed, r.y_predicted) if ax is fig.axes[0]
                                                 else tuple(r.lambdas))):
            assert len(line.get_xdata()) <= DRAWN_SAMPLES + 2
            assert np.max(line.get_ydata()) == np.max(values) and np.min(line.get_ydata()) == np.min(values)
