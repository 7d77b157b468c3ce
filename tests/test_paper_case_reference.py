"""The paper case against its frozen reference, tests/data/paper_case_ref.csv, and the figures the docs publish.

The other paper-case tests compare the co-simulation with the in-process loop, which share
the core: a change of the core math moves both and goes unnoticed there. This file was
written once from the core (tests/data/make_paper_case_ref.py, see tests/data/README.md)
and changes only when a change of the results is intended.
"""

import csv
from pathlib import Path

import numpy as np
import pytest

from published import PAPER_CASE
from wmr_cosim.orchestrator.results import tracking_metrics

REFERENCE = Path(__file__).parent / "data" / "paper_case_ref.csv"
COLUMNS = {"x": "plant.x", "y": "plant.y", "theta": "plant.theta", "v": "plant.v",
           "u1": "pifc_v.u", "u2": "pifc_theta.u", "x_r": "planner.x_r", "y_r": "planner.y_r"}

# What small changes of the math do (tests/data/make_paper_case_ref.py --sensitivity):
#
#   change                          final     largest   rms       path moves by (10 s rows)
#   none                            0.005078  0.115042  0.074296  -
#   field (9) 1/r^2.02 not 1/r^2    0.005187  0.115340  0.074847  0.19 m
#   field (9) 1/r^1.98              0.004993  0.114751  0.073757  0.19 m
#   Table I (de ZE, e PS) PM not PS 0.014286  0.105102  0.067968  0.015 m
#   Table I (de PS, e ZE) PM not ZE 0.042464  0.103993  0.064247  0.039 m
#   Table I corner (NB, NB) NM      unchanged: the loop never reaches that rule
#   singleton m 0.81 not 0.8        0.004979  0.114855  0.074309  2.6e-4 m
#
# The co-simulation equals the in-process loop to the last bit, and is deterministic; across
# machines only libm's last bits differ, which a stable loop does not amplify past 1e-12.
# 1e-7 (m, rad, m/s, and the unitless u) is therefore safe and still 2600 times below the
# smallest change above (a 1.25 % move of one singleton).
PATH_TOLERANCE = 1e-7
# The figures as measured when the file was written (m); every change above but the unused
# rule moves at least one of them by more than 8e-5.
MEASURED = {"final_distance_to_goal": 0.005078, "max_tracking_error": 0.115042, "rms_tracking_error": 0.074296}
MEASURED_TOLERANCE = 2e-6  # the 6 decimals kept, plus margin
# The figures as docs/cosimulation.md and the README print them, to their last printed digit.
PUBLISHED = PAPER_CASE


def read_reference():
    with open(REFERENCE, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", *COLUMNS]
    table = np.array(rows[1:], dtype=float)
    return table[:, 0], {name: table[:, i] for i, name in enumerate(COLUMNS, start=1)}


@pytest.fixture(scope="module")
def gauss_seidel(runs):
    return runs["gauss-seidel", False]


def test_reference_file_covers_the_run_every_10_s():
    times, columns = read_reference()
    np.testing.assert_array_equal(times, np.arange(0.0, 1200.0 + 1, 10.0))
    assert (columns["x"][0], columns["y"][0]) == (10.0, 1.0)
    assert np.hypot(columns["x_r"][-1] - 1.0, columns["y_r"][-1] - 11.0) < 1e-12  # the reference ends on the goal


def test_cosimulation_follows_the_reference_path(gauss_seidel):
    times, columns = read_reference()
    rows = np.searchsorted(gauss_seidel.times, times - 1e-9)
    np.testing.assert_allclose(gauss_seidel.times[rows], times, rtol=0, atol=1e-9)
    for name, signal in COLUMNS.items():
        np.testing.assert_allclose(gauss_seidel.signal(signal)[rows], columns[name], rtol=0, atol=PATH_TOLERANCE,
                                   err_msg=name)


@pytest.mark.parametrize("figure", sorted(MEASURED))
def test_figures_are_the_measured_and_published_ones(gauss_seidel, figure):
    value = tracking_metrics(gauss_seidel)[figure]
    assert value == pytest.approx(MEASURED[figure], abs=MEASURED_TOLERANCE)
    published, half_digit = PUBLISHED[figure]
    assert abs(value - published) <= half_digit
