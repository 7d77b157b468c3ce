"""Loops (13), (14), filters (15), (16) and the Fig. 5 indices, against closed forms and solve_ivp."""

import csv
import math

import numpy as np
import pytest
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file

# python-control (0.9 s to import) is imported by the tests that use it, not at collection.

from wmr_cosim.core.errors import ParameterError
from wmr_cosim.design.fig5 import (DESIGN_COLUMNS, beta_grid, design_diagrams, performance_indices, step_indices,
                                   write_design)
from wmr_cosim.figures.design import plot_design
from wmr_cosim.design.loops import (closed_loop_13, eso_closed_loop, filtered_closed_loop, open_loop_14,
                                    phase_margin_closed_form, reference_filter)

CASES = [(4.0, 1.0, 1.0), (9.0, 0.5, 2.0), (2.2, 3.0, 0.4), (17.0, 0.2, 5.0)]


def frequency_responses(systems, omegas):
    import control
    return [np.array([complex(control.evalfr(G, 1j * w)) for w in omegas]) for G in systems]


@pytest.mark.parametrize("beta, T, k_p", CASES)
def test_loop_built_from_2_11_12_is_the_printed_13_and_14(beta, T, k_p):
    """feedback(H_C H_p, 1) with the PI tuned by (12) equals the printed (13); H_C H_p equals (14)."""
    import control
    H0, H = eso_closed_loop(beta, T, k_p)
    for built, printed in ((H, closed_loop_13(beta, T)), (H0, open_loop_14(beta, T))):
        num_b, den_b = (np.ravel(c) for c in control.tfdata(built))
        num_p, den_p = (np.ravel(c) for c in control.tfdata(printed))
        scale = den_b[0] / den_p[0]
        np.testing.assert_allclose(den_b / scale, den_p, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.trim_zeros(num_b, "f") / scale, num_p, rtol=1e-12)


@pytest.mark.parametrize("beta", [1.05, 1.5, 2.0, 4.0, 7.3, 12.0, 20.0])
def test_phase_margin_of_14_is_the_closed_form(beta):
    """phi_r = atan(sqrt(beta)) - atan(1/sqrt(beta)) to 1e-6, crossover at 1/(sqrt(beta) T_sigma)."""
    import control
    T = 0.7
    gm, pm, wg, wc = control.margin(open_loop_14(beta, T))
    assert abs(pm - phase_margin_closed_form(beta)) < 1e-6
    assert wc == pytest.approx(1 / (math.sqrt(beta) * T), rel=1e-9)
    # the closed form itself, from H0(j wc) evaluated by hand: |H0| = 1, phase = -180 deg + phi_r
    w = 1 / (math.sqrt(beta) * T)
    H0 = (1 + 1j * beta * T * w) / (beta**1.5 * T**2 * (1j * w) ** 2 * (1 + 1j * T * w))
    assert abs(H0) == pytest.approx(1.0, rel=1e-12)
    assert math.degrees(np.angle(H0)) + 180 == pytest.approx(phase_margin_closed_form(beta), abs=1e-9)


def test_phase_margin_check_value():
    assert phase_margin_closed_form(4.0) == pytest.approx(36.8699, abs=1e-4)
    assert performance_indices(4.0).phase_margin_deg == pytest.approx(36.8699, abs=1e-4)


@pytest.mark.parametrize("beta", [3.0, 4.0, 7.0, 12.0, 19.0])
def test_filter_16_leaves_no_zero_and_two_real_poles(beta):
    """With (16): H_RF H = 1 / ((1 + sqrt(beta) T s)(1 + (beta - sqrt(beta) - 1) T s))."""
    import control
    T = 1.3
    H = filtered_closed_loop("16", beta, T)
    # (13) = (1 + beta T s) / ((1 + sqrt(beta) T s)(1 + (beta - sqrt(beta)) T s + beta T^2 s^2)):
    # the pair is complex for beta < 9 (a triple pole at 9, real beyond); (16) cancels it and the zero
    pair = np.roots([beta * T**2, (beta - math.sqrt(beta)) * T, 1.0])
    assert np.iscomplex(pair).all() == (beta < 9)
    np.testing.assert_allclose(np.sort_complex(closed_loop_13(beta, T).poles()),
                               np.sort_complex(np.append(pair, -1 / (math.sqrt(beta) * T))), rtol=1e-9)
    reduced = control.minreal(H, tol=1e-7, verbose=False)
    assert reduced.zeros().size == 0
    poles = np.sort(reduced.poles())
    expected = np.sort([-1 / (math.sqrt(beta) * T), -1 / ((beta - math.sqrt(beta) - 1) * T)])
    np.testing.assert_allclose(poles.imag, 0.0, atol=1e-9)
    np.testing.assert_allclose(poles.real, expected, rtol=1e-6)
    # the same statement without any root finding: equal frequency responses
    target = control.tf([1.0], np.polymul([math.sqrt(beta) * T, 1.0], [(beta - math.sqrt(beta) - 1) * T, 1.0]))
    got, want = frequency_responses([H, target], np.geomspace(1e-3, 1e3, 61))
    np.testing.assert_allclose(got, want, rtol=1e-9)


@pytest.mark.parametrize("beta", [2.0, 4.0, 9.0])
def test_filter_15_removes_the_zero_of_13(beta):
    import control
    H = filtered_closed_loop("15", beta, 1.0)
    target = control.tf([1.0], [beta**1.5, beta**1.5, beta, 1.0])
    got, want = frequency_responses([H, target], np.geomspace(1e-3, 1e3, 61))
    np.testing.assert_allclose(got, want, rtol=1e-9)
    reduced = control.minreal(H, tol=1e-7, verbose=False)
    assert reduced.zeros().size == 0


def test_filter_16_below_golden_ratio_squared_is_refused():
    with pytest.raises(ParameterError, match=r"reference filter \(16\)"):
        reference_filter("16", 2.5, 1.0)
    with pytest.raises(ParameterError, match="reference filter 'x'"):
        reference_filter("x", 4.0, 1.0)


def step_of_13_by_solve_ivp(beta, kind, t_end):
    """Independent simulation of (13) (kind none) or (13) after (15): the ODE of the printed coefficients.

    z solves sqrt(beta^3) z''' + sqrt(beta^3) z'' + beta z' + z = 1 (T_sigma = 1), and
    y = z + beta z' for (13) (its zero 1 + beta s), y = z after (15) (the zero cancelled).
    """
    b32 = beta**1.5

    def f(t, x):
        z, dz, ddz = x
        return [dz, ddz, (1.0 - z - beta * dz - b32 * ddz) / b32]

    sol = scipy.integrate.solve_ivp(f, (0, t_end), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                                    dense_output=True)
    if kind == "none":
        return lambda t: sol.sol(t)[0] + beta * sol.sol(t)[1]
    return lambda t: sol.sol(t)[0]


def indices_from_dense(y, t_end, band, dt=2e-4):
    """Overshoot, t_1 and t_s read off a dense grid of an independent solution (accuracy ~dt)."""
    t = np.arange(0.0, t_end, dt)
    v = y(t)
    out = np.abs(v - 1.0) > band
    return 100 * (v.max() - 1.0), t[np.flatnonzero(~out)[0]], t[np.flatnonzero(out)[-1] + 1]


@pytest.mark.parametrize("beta, kind, band", [(4.0, "none", 0.02), (2.0, "none", 0.05), (4.0, "15", 0.02),
                                              (6.0, "15", 0.05), (1.5, "15", 0.02)])
def test_indices_agree_with_an_independent_simulation_of_13(beta, kind, band):
    import control
    t_end = 120.0
    y = step_of_13_by_solve_ivp(beta, kind, t_end)
    t = np.linspace(0, 60, 601)
    resp = control.step_response(filtered_closed_loop(kind, beta, 1.0), T=t)
    np.testing.assert_allclose(resp.outputs, y(t), atol=1e-9)
    overshoot, t1, ts = indices_from_dense(y, t_end, band)
    p = performance_indices(beta, kind, band)
    assert p.overshoot_pct == pytest.approx(overshoot, abs=1e-5)
    assert p.first_settling_time == pytest.approx(t1, abs=3e-4)
    assert p.settling_time == pytest.approx(ts, abs=3e-4)
    assert p.first_settling_time <= p.settling_time


def test_overshoot_check_value_at_beta_4():
    """Check value: 43.4 % without a filter; (15) brings it to 8.1 %, (16) to none."""
    assert performance_indices(4.0, "none").overshoot_pct == pytest.approx(43.4, abs=0.05)
    assert performance_indices(4.0, "15").overshoot_pct == pytest.approx(8.1, abs=0.05)
    assert performance_indices(4.0, "16").overshoot_pct == 0.0


@pytest.mark.parametrize("beta, band", [(4.0, 0.02), (9.0, 0.05), (2.7, 0.02)])
def test_filter_16_settling_equals_closed_form(beta, band):
    """With (16) the response 1 - (a e^{-t/a} - b e^{-t/b}) / (a - b) is monotone: t_1 = t_s, solved by brentq."""
    a, b = math.sqrt(beta), beta - math.sqrt(beta) - 1

    def y(t):
        return 1 - (a * math.exp(-t / a) - b * math.exp(-t / b)) / (a - b)

    t_band = scipy.optimize.brentq(lambda t: y(t) - (1 - band), 1e-9, 1e3, xtol=1e-13)
    p = performance_indices(beta, "16", band)
    assert p.settling_time == pytest.approx(t_band, rel=1e-8)
    assert p.first_settling_time == pytest.approx(t_band, rel=1e-8)
    assert p.overshoot_pct == 0.0


def test_step_indices_of_a_second_order_system():
    """zeta = 0.5, omega_n = 2: overshoot 100 exp(-pi zeta / sqrt(1 - zeta^2)), peak at pi / omega_d."""
    import control
    zeta, wn = 0.5, 2.0
    s = step_indices(control.tf([3 * wn**2], [1, 2 * zeta * wn, wn**2]), band=0.05)
    assert s.overshoot_pct == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-8)
    assert s.peak_time == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta**2)), rel=1e-6)
    assert s.final_value == pytest.approx(3.0)
    assert s.peak == pytest.approx(3.0 * (1 + s.overshoot_pct / 100))


def test_indices_are_normalised_by_t_sigma():
    p = performance_indices(4.0, "none", 0.02)
    s = step_indices(closed_loop_13(4.0, 2.5), 0.02)
    assert s.settling_time / 2.5 == pytest.approx(p.settling_time, rel=1e-8)
    assert s.first_settling_time / 2.5 == pytest.approx(p.first_settling_time, rel=1e-8)
    assert s.overshoot_pct == pytest.approx(p.overshoot_pct, rel=1e-8)


def test_wider_band_settles_sooner():
    narrow, wide = performance_indices(4.0, "none", 0.02), performance_indices(4.0, "none", 0.05)
    assert wide.settling_time < narrow.settling_time
    assert wide.first_settling_time < narrow.first_settling_time


def test_beta_grid_and_the_range_of_filter_16():
    g = beta_grid(points=5)
    assert g[0] == pytest.approx(1.05) and g[-1] == pytest.approx(20.0)
    np.testing.assert_allclose(g[1:] / g[:-1], g[1] / g[0])  # geometric
    assert beta_grid(points=3, ref_filter="16")[0] == pytest.approx(2.65)
    with pytest.raises(ParameterError, match=r"beta_min = 1.05 is not allowed with reference filter \(16\)"):
        beta_grid(beta_min=1.05, ref_filter="16")
    with pytest.raises(ParameterError, match="beta_max = 25 is not allowed.*stop at beta = 20"):
        beta_grid(beta_max=25)
    with pytest.raises(ParameterError, match="beta_min = 1 is not allowed"):
        beta_grid(beta_min=1.0)
    with pytest.raises(ParameterError, match="beta_min = 5 is not allowed: it must be < beta_max = 3"):
        beta_grid(beta_min=5.0, beta_max=3.0)
    with pytest.raises(ParameterError, match="points = 1"):
        beta_grid(points=1)


def test_band_is_checked():
    with pytest.raises(ParameterError, match="band = 0 is not allowed"):
        performance_indices(4.0, "none", 0.0)


def printed_13(beta, kind):
    """Numerator and denominator of (13), T_sigma = 1, through no filter, (15) or (16), as printed.

    (13) = (1 + beta s) / (sqrt(beta^3) s^3 + sqrt(beta^3) s^2 + beta s + 1); (15) cancels the zero;
    after (16) two real poles are left (docs/design.md).
    """
    b = math.sqrt(beta)
    if kind == "16":
        return [1.0], np.polymul([b, 1.0], [beta - b - 1.0, 1.0])
    return ([beta, 1.0] if kind == "none" else [1.0]), [beta * b, beta * b, beta, 1.0]


def step_closed_form(num, den):
    """Unit step response by partial fractions, for distinct poles p: 1 + sum N(p) e^{pt} / (p D'(p))."""
    poles = np.roots(den)
    residues = np.polyval(num, poles) / (poles * np.polyval(np.polyder(den), poles))
    final = np.polyval(num, 0.0) / np.polyval(den, 0.0)
    return lambda t: final + np.real(np.exp(np.multiply.outer(np.asarray(t, dtype=float), poles)) @ residues)


def indices_closed_form(beta, kind, band):
    """(overshoot %, t_s, t_1) of the closed-form response: crossings by brentq, the peak by minimize_scalar."""
    y = step_closed_form(*printed_13(beta, kind))
    t = np.linspace(0.0, 150.0 * beta, 60001)
    v = y(t)
    out = np.abs(v - 1.0) > band
    i, j = np.flatnonzero(~out)[0], np.flatnonzero(out)[-1]
    off = lambda s: abs(y(s) - 1.0) - band  # noqa: E731
    t_1 = scipy.optimize.brentq(off, t[i - 1], t[i], xtol=1e-13)
    t_s = scipy.optimize.brentq(off, t[j], t[j + 1], xtol=1e-13)
    k = int(np.argmax(v))
    peak = -scipy.optimize.minimize_scalar(lambda s: -y(s), bounds=(t[k - 1], t[k + 1]), method="bounded",
                                           options={"xatol": 1e-12}).fun if 0 < k < len(t) - 1 else v[-1]
    return max(0.0, 100.0 * (peak - 1.0)), t_s, t_1


def phase_margin_14(beta):
    """phi_r = atan(sqrt(beta)) - atan(1/sqrt(beta)) in degrees (SPEC section 5)."""
    return math.degrees(math.atan(math.sqrt(beta)) - math.atan(1.0 / math.sqrt(beta)))


# docs/design.md, "Check values at beta = 4": (sigma_1 %, t_s, t_1) by filter and band, phi_r = 36.87 deg.
PUBLISHED_AT_4 = {("none", 0.02): (43.41, 16.55, 3.03), ("none", 0.05): (43.41, 14.69, 2.94),
                  ("15", 0.02): (8.15, 13.27, 7.33), ("15", 0.05): (8.15, 11.93, 7.02),
                  ("16", 0.02): (0.0, 9.20, 9.20), ("16", 0.05): (0.0, 7.35, 7.35)}


@pytest.mark.parametrize("kind, band", sorted(PUBLISHED_AT_4))
def test_published_check_values_at_beta_4(kind, band):
    """The docs' table, to half its last printed digit, and the closed form to 1e-6 (both are exact)."""
    p = performance_indices(4.0, kind, band)
    got = (p.overshoot_pct, p.settling_time, p.first_settling_time)
    for value, published, exact in zip(got, PUBLISHED_AT_4[kind, band], indices_closed_form(4.0, kind, band)):
        assert abs(value - published) <= 0.005
        assert value == pytest.approx(exact, abs=1e-6)
    assert round(p.phase_margin_deg, 2) == 36.87 and p.phase_margin_deg == pytest.approx(phase_margin_14(4.0),
                                                                                       abs=1e-6)


def test_design_command_prints_the_published_line_for_filter_15(capsys, tmp_path):
    """docs/design.md: `wmr-cosim design --out out/d15 --filter 15` prints this line at beta = 4."""
    from wmr_cosim.cli import main

    assert main(["design", "--out", str(tmp_path), "--filter", "15", "--points", "2", "--beta-min", "3.9",
                 "--beta-max", "4.1"]) == 0
    out = capsys.readouterr().out
    assert "at beta = 4: overshoot 8.15 %, t_s/T_sigma 13.275, t_1/T_sigma 7.326, phase margin 36.87 deg\n" in out


def test_design_figure_draws_the_four_indices():
    """Each panel's curve against the closed forms: overshoot 43.4 % and phi_r 36.87 deg at beta = 4."""
    betas = np.array([2.0, 4.0, 8.0])
    fig = plot_design(design_diagrams(betas, "none", 0.02))
    # Figure.get_suptitle needs matplotlib 3.8; pyproject allows 3.7
    assert fig._suptitle.get_text() == (r"Fig. 5: performance indices of the ESO loop (13), (14) versus $\beta$, "
                                        "no reference filter")
    panels = {ax.get_ylabel(): ax for ax in fig.axes}
    assert list(panels) == [r"overshoot $\sigma_1$ (%)", r"settling time $t_s/T_\Sigma$ (band $\pm$2 %)",
                            r"first settling time $t_1/T_\Sigma$ (band $\pm$2 %)",
                            r"phase margin $\varphi_r$ (deg), of (14)"]
    exact = np.array([indices_closed_form(b, "none", 0.02) for b in betas])  # overshoot, t_s, t_1
    expected = [exact[:, 0], exact[:, 1], exact[:, 2], [phase_margin_14(b) for b in betas]]
    for ax, values in zip(panels.values(), expected):
        assert ax.get_xlabel() == r"$\beta$" and ax.get_xscale() == "log"
        (curve,) = ax.get_lines()
        np.testing.assert_array_equal(curve.get_xdata(), betas)
        np.testing.assert_allclose(curve.get_ydata(), values, rtol=0, atol=1e-6, err_msg=ax.get_ylabel())
    overshoot, settling, first, margin = (ax.get_lines()[0].get_ydata()[1] for ax in panels.values())
    assert round(overshoot, 1) == 43.4 and round(margin, 2) == 36.87  # SPEC section 5
    assert abs(settling - 16.55) <= 0.005 and abs(first - 3.03) <= 0.005  # docs/design.md
    assert fig.axes[1].get_yscale() == "log"  # t_s grows without bound as beta -> 1


def test_design_files(tmp_path):
    """The CSV columns against the closed forms, computed here: 12 significant digits are written."""
    betas = beta_grid(2.0, 6.0, 4)
    d = design_diagrams(betas, "15", 0.05)
    csv_path, png_path = write_design(tmp_path / "out", d)
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == DESIGN_COLUMNS
    values = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(values[:, 0], betas, rtol=1e-11)
    for row, beta in zip(values, betas):
        overshoot, t_s, t_1 = indices_closed_form(beta, "15", 0.05)
        np.testing.assert_allclose(row[1:], [overshoot, t_s, t_1, phase_margin_14(beta)], rtol=1e-9)
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["design.csv", "design.png"]
