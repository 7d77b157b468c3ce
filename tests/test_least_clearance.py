"""The run summary's closest approach (orchestrator.results.least_clearance) is the core's min_clearance
to the bit, on runs made up to meet each of its cases: fixed and moving targets, approaches between
samples, ties between targets and between samples, a single sample, non-finite samples."""

import math

import numpy as np
import pytest

from wmr_cosim.core.clearance import Target, min_clearance
from wmr_cosim.orchestrator.results import least_clearance


def both(times, x, y, targets):
    core = min_clearance(list(map(float, times)), list(map(float, x)), list(map(float, y)), targets)
    fast = least_clearance(np.asarray(times, float), np.asarray(x, float), np.asarray(y, float), targets)
    return core, fast


def same(core, fast):
    assert (fast.distance, fast.what) == (core.distance, core.what)
    assert fast.time == core.time or (fast.time is None and core.time is None)


@pytest.mark.parametrize("seed", range(40))
def test_random_walks_past_fixed_and_moving_targets(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    times = np.cumsum(rng.uniform(0.01, 0.3, n))
    x, y = np.cumsum(rng.normal(0, 0.3, n)), np.cumsum(rng.normal(0, 0.3, n))
    targets = [Target(f"obstacle {j}", float(rng.normal(0, 3)), float(rng.normal(0, 3))) for j in range(3)]
    targets += [Target(f"person {j}", list(np.cumsum(rng.normal(0, 0.3, n)) + rng.normal(0, 2)),
                       list(np.cumsum(rng.normal(0, 0.3, n)))) for j in range(int(rng.integers(0, 3)))]
    same(*both(times, x, y, targets))


def test_the_least_approach_between_two_samples():
    # the robot passes the obstacle at (0, 1) on the chord from (-1, 0) to (1, 0): 1 m at t = 0.5 s
    core, fast = both([0.0, 1.0], [-1.0, 1.0], [0.0, 0.0], [Target("obstacle 1", 0.0, 1.0)])
    same(core, fast)
    assert (fast.distance, fast.what, fast.time) == (1.0, "obstacle 1", 0.5)


def test_ties_go_to_the_first_target_and_the_first_sample():
    # two obstacles mirrored about the path, the path symmetric about its middle: four equal approaches
    times, x = np.linspace(0, 4, 41), np.linspace(-2, 2, 41)
    y = 0.1 * x ** 2
    targets = [Target("obstacle 1", -1.0, 2.0), Target("obstacle 2", 1.0, 2.0)]
    core, fast = both(times, x, y, targets)
    same(core, fast)
    assert fast.what == "obstacle 1" and fast.time < 2.0


def test_one_sample_and_non_finite_samples_are_the_core_functions_own():
    same(*both([0.0], [0.0], [0.0], [Target("obstacle 1", 3.0, 4.0)]))
    x = [0.0, math.nan, 2.0, 3.0]
    same(*both([0, 1, 2, 3], x, [0.0] * 4, [Target("obstacle 1", 2.0, 1.0)]))
    same(*both([0, 1, 2], [0.0, 1.0, 2.0], [0.0] * 3, [Target("person 1", [5.0, math.inf, 5.0], [0.0] * 3)]))


def test_the_paper_case(paper_ssp):
    from wmr_cosim.orchestrator import simulate_ssp
    from wmr_cosim.orchestrator.results import clearance_targets

    result = simulate_ssp(paper_ssp, in_process=True)
    targets = clearance_targets(result)
    assert len(targets) == 3
    same(*both(result.times, result.signal("plant.x"), result.signal("plant.y"), targets))
