"""The in-process loop of Fig. 3: the paper case and the divergence of the outer loop."""

import math
from dataclasses import replace

import pytest
from published import DIVERGENCE, DIVERGENCE_TOLERANCE

from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop
from wmr_cosim.core.errors import TrackingError


def distance_and_error(signals):
    final = math.hypot(signals["plant.x"][-1] - 1.0, signals["plant.y"][-1] - 11.0)
    error = max(math.hypot(a, b) for a, b in zip(signals["planner.e_x"], signals["planner.e_y"]))
    return final, error


@pytest.mark.parametrize("mode", [0, 1])
def test_paper_case_reaches_the_goal(mode):
    setup = paper_case_setup()
    setup.pifc_v = replace(setup.pifc_v, mode=mode)
    setup.pifc_theta = replace(setup.pifc_theta, mode=mode)
    times, signals = simulate_closed_loop(setup, 1200.0, 0.1)
    assert len(times) == 12001 and times[-1] == pytest.approx(1200.0)
    final, error = distance_and_error(signals)
    assert final < 0.05
    assert error < 0.3


def test_small_eps_diverges_as_published():
    """eps = 0.05 m: the tracking error passes 1 m at t = 10.0 s and 10 m at 18.3 s (docs/cosimulation.md)."""
    setup = paper_case_setup()
    setup.planner = replace(setup.planner, eps_x=0.05, eps_y=0.05, max_tracking_error=1e6)
    times, signals = simulate_closed_loop(setup, 30.0, 0.1)
    error = [math.hypot(a, b) for a, b in zip(signals["planner.e_x"], signals["planner.e_y"])]
    first = lambda bound: next(t for t, e in zip(times, error) if e > bound)  # noqa: E731
    for bound, published in DIVERGENCE.items():
        assert first(bound) == pytest.approx(published, abs=DIVERGENCE_TOLERANCE), bound


def test_divergence_stops_the_run():
    setup = paper_case_setup()
    setup.planner = replace(setup.planner, eps_x=0.05, eps_y=0.05)
    with pytest.raises(TrackingError, match=r"at t = 1\d\.\d+ s exceeds max_tracking_error = 5 m"):
        simulate_closed_loop(setup, 1200.0, 0.1)


def test_jacobi_adds_a_delay():
    setup = paper_case_setup()
    _, gs = simulate_closed_loop(setup, 100.0, 0.1)
    _, jac = simulate_closed_loop(setup, 100.0, 0.1, algorithm="jacobi")
    # The planner's first non-zero v_r reaches C-1 one step later under Jacobi.
    assert gs["pifc_v.r_f"][3] > 0 and jac["pifc_v.r_f"][3] == 0.0
    assert max(abs(a - b) for a, b in zip(gs["plant.x"], jac["plant.x"])) > 1e-4
