"""fmpy's command line on each FMU with no options at all gives a real run.

fmpy picks the stop time from the FMU's DefaultExperiment and an output interval of its own
(for the PI-FC and the planner a whole multiple of h, which they take as that many samples),
and holds every input at its start value. Each run is checked against a computation that
does not go through FMI: a closed form, or the core stepped sample by sample.
"""

import sys

import numpy as np
import pytest

from closed_forms import eq20, lag_integrator_step
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.core import paper_case
from wmr_cosim.core.pifc import PIFuzzyController
from wmr_cosim.core.planner import OuterLoop


def fmpy_simulate(fmu, tmp_path):
    """``fmpy simulate FMU`` and nothing else, fmpy's command-line entry point run in this process;
    the result as a structured array.

    In this process, not in a new one: an ``fmpy simulate`` process of its own was seen to abort
    at exit ("corrupted double-linked list" in libgfortran's or OpenBLAS's exit handlers) after
    writing complete results, in up to half the runs under pytest and in none of 60 from a shell
    (pythonfmu's library releasing its state twice at exit, which the FMUs' loader now prevents:
    README, "Aborts at exit", and its test in test_c_host.py).
    """
    from fmpy.cli import main

    out = tmp_path / f"{fmu.stem}.csv"
    argv = sys.argv
    sys.argv = ["fmpy", "simulate", str(fmu), "--output-file", str(out)]
    try:
        main()
    finally:
        sys.argv = argv
    return np.genfromtxt(out, delimiter=",", names=True)


PLANT, PIFC, PLANNER = (COMPONENTS[name] for name in ("plant", "pifc", "planner"))


def defaults(component):
    return {v.name: v.start for v in component.variables if v.start is not None}


def test_plant(fmu_dir, tmp_path):
    rows = fmpy_simulate(fmu_path(fmu_dir, "plant"), tmp_path)
    p = defaults(PLANT)
    assert rows["time"][-1] == PLANT.stop_time and len(rows) > 100
    for r in rows[:: len(rows) // 10]:
        t = r["time"]
        assert r["v"] == pytest.approx(lag_integrator_step(t, p["k_p1"], p["u1"], p["T_sigma1"]), rel=1e-12, abs=1e-15)
        assert r["theta"] == pytest.approx(p["theta0"] + lag_integrator_step(t, p["k_p2"], p["u2"], p["T_sigma2"]),
                                           rel=1e-12)
    assert rows["x"][-1] - rows["x"][0] > 5.0  # the robot drove off


def test_pifc(fmu_dir, tmp_path):
    rows = fmpy_simulate(fmu_path(fmu_dir, "pifc"), tmp_path)
    values = defaults(PIFC)
    controller = PIFuzzyController(PIFC.block.core(values))
    h = values["h"]
    assert rows["time"][-1] == pytest.approx(PIFC.stop_time)
    samples = round((rows["time"][1] - rows["time"][0]) / h)  # fmpy's output interval, in samples
    expected = [0.0]
    for _ in range(len(rows) - 1):
        for _ in range(samples):
            u = controller.step(values["r"], values["y"])
        expected.append(u)
    np.testing.assert_array_equal(rows["u"], expected)
    assert rows["u"][-1] > 1.0  # integral action on a held error


def test_planner(fmu_dir, tmp_path):
    rows = fmpy_simulate(fmu_path(fmu_dir, "planner"), tmp_path)
    values = defaults(PLANNER)
    loop = OuterLoop(PLANNER.block.core(values))
    loop.precompute()
    x, y, theta = values["x"], values["y"], values["theta"]
    loop.initialize(x, y, theta)
    h = values["h"]
    samples = round((rows["time"][1] - rows["time"][0]) / h)
    assert samples >= 1 and rows["time"][-1] == pytest.approx(PLANNER.stop_time)
    k = 0
    for r in rows[1:]:
        for _ in range(samples):
            x_r, y_r, v_r, theta_r, _, _ = loop.step(k * h, x, y, theta)
            k += 1
        assert (r["x_r"], r["y_r"], r["v_r"]) == (x_r, y_r, v_r)
    # the reference moved along the (curved) field at the reference speed V of (10)
    path = np.hypot(np.diff(rows["x_r"]), np.diff(rows["y_r"])).sum()
    assert path == pytest.approx(paper_case.SPEED * PLANNER.stop_time, rel=1e-3)
    assert rows["v_r"][-1] > 1.0  # the robot stood still: the correction branch of (3), (4) asks for e / h


def test_disturbance(fmu_dir, tmp_path):
    rows = fmpy_simulate(fmu_path(fmu_dir, "disturbance"), tmp_path)
    step = rows["time"][1] - rows["time"][0]
    for r in rows[1:]:
        t = r["time"] - step  # sampled at the start of the step, held over it
        assert r["d1"] == pytest.approx(eq20(paper_case.DELTA1, t), abs=1e-15)
        assert r["d2"] == pytest.approx(eq20(paper_case.DELTA2, t), abs=1e-15)
    assert set(np.round(rows["d1"], 6)) == {0.0, 0.006, -0.006}  # it switched both ways
