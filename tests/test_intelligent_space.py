"""The paper case in its Intelligent Space: the people on the path, on-line against off-line
planning, clearance, and what degraded sensing does to the loop."""

import math
from dataclasses import replace

import pytest

from wmr_cosim.core import paper_case
from wmr_cosim.core.clearance import Target, clearance_series, min_clearance, obstacle_targets
from wmr_cosim.core.closed_loop import SIGNALS, paper_case_setup, simulate_closed_loop
from wmr_cosim.core.errors import ParameterError
from wmr_cosim.core.intelligent_space import (GOAL_TOLERANCE, PEOPLE, POSITIONING, REQUIRED_CLEARANCE,
                                              estimate_errors, intelligent_space_setup, sensing_degradation,
                                              simulate_intelligent_space)
from wmr_cosim.core.positioning import SOURCE_CAMERA, SOURCE_HOLD, SOURCE_ODOMETRY, PositioningParameters
from wmr_cosim.core.potential_field import reference_trajectory


# online_run, offline_run: the scenario in one process, once per session (tests/conftest.py).


# -- clearance ----------------------------------------------------------------------------------------

def test_clearance_finds_a_person_passing_between_two_samples():
    times = [0.0, 1.0, 2.0]
    robot = [0.0, 0.0, 0.0]
    walker = Target("walker", [-1.0, 1.0, 3.0], [0.5, 0.5, 0.5])
    post = Target("post", 2.0, 0.0)
    assert min_clearance(times, robot, robot, [walker, post]) == (0.5, "walker", 0.5)
    assert clearance_series(times, robot, robot, [walker, post]) == (
        [math.hypot(1.0, 0.5), math.hypot(1.0, 0.5), 2.0], ["walker", "walker", "post"])
    assert obstacle_targets(paper_case.OBSTACLES)[2] == Target("obstacle 3", 1.0, 2.0)


# -- the scenario -------------------------------------------------------------------------------------

def test_each_person_stands_by_the_reference_path_when_the_reference_passes():
    xs, ys, _ = reference_trajectory(paper_case.sources(), paper_case.START, (1.0, 11.0), paper_case.SPEED,
                                     paper_case.H)
    for person in PEOPLE:
        arrived, left = person._arrivals[0], person._departures[1]
        stand = person.waypoints[1]
        gaps = [(math.hypot(x - stand[0], y - stand[1]), 0.1 * k) for k, (x, y) in enumerate(zip(xs, ys))]
        gap, when = min(gaps)
        assert 0.25 < gap < 0.35
        assert arrived + 60.0 < when < left - 60.0
        # and the walk crosses the path: the ends of the walk lie on both sides of it
        k = round(when / 0.1)
        tx, ty = xs[k + 1] - xs[k - 1], ys[k + 1] - ys[k - 1]
        side = lambda p: math.copysign(1.0, tx * (p[1] - ys[k]) - ty * (p[0] - xs[k]))  # noqa: E731
        assert side(person.waypoints[0]) != side(person.waypoints[-1])


def test_online_the_robot_reaches_the_goal_and_keeps_clear(online_run):
    assert online_run.final_distance < GOAL_TOLERANCE
    distance, what, when = online_run.clearance
    assert distance >= REQUIRED_CLEARANCE
    assert min(online_run.clearance_distance) >= REQUIRED_CLEARANCE
    assert what in ("person 1", "person 2")


def test_offline_the_robot_passes_too_close_to_a_person(offline_run):
    distance, what, when = offline_run.clearance
    assert distance < REQUIRED_CLEARANCE
    assert what.startswith("person")
    assert offline_run.final_distance < GOAL_TOLERANCE  # it still reaches the goal, through the person


def test_the_run_records_as_the_cosimulation_does(online_run):
    run = online_run
    n = len(run.times)
    assert n == 12001 and run.times[-1] == pytest.approx(1200.0)
    assert all(len(column) == n for column in run.signals.values())
    assert set(SIGNALS) < set(run.signals)
    s = run.signals
    # the people are a continuous source: row k holds them at t_k, as the plant
    for k in (0, 1433, 1500, 2400, 6000):
        for i, person in enumerate(PEOPLE, start=1):
            assert (s[f"pedestrians.p{i}_x"][k], s[f"pedestrians.p{i}_y"][k]) == person.position(run.times[k])
    assert set(s["is_positioning.source"]) == {SOURCE_CAMERA}
    errors = estimate_errors(run)
    assert 0.0 < max(errors) < 0.08  # noise 1 cm, one frame of 0.2 s late at about 2 cm/s


def test_without_space_effects_the_loop_is_the_paper_case():
    """An ideal camera, no people, off-line: Fig. 3 exactly."""
    setup = intelligent_space_setup(online_mode=0, positioning=PositioningParameters(), people=())
    run = simulate_intelligent_space(setup, 200.0)
    times, signals = simulate_closed_loop(paper_case_setup(), 200.0, 0.1)
    assert run.times == times
    for name in SIGNALS:
        assert run.signals[name] == signals[name], name


def test_a_setup_of_another_h_is_refused():
    with pytest.raises(ParameterError, match=r"positioning h = 0.2 s is not allowed: it must be the planner's"):
        intelligent_space_setup(positioning=PositioningParameters(h=0.2, camera_period=0.2))
    with pytest.raises(ParameterError, match=r"online = 2 is not allowed"):
        intelligent_space_setup(online_mode=2)


# -- degraded sensing -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def degradation():
    return sensing_degradation(latencies=(0, 40, 80), sigmas=(0.0, 0.02, 0.1), loss_start=100.0,
                               loss_durations=(30.0,), stop_time=200.0)


def test_latency_is_harmless_until_the_stale_error_reaches_eps_then_the_loop_diverges(degradation):
    lat = degradation["latency"]
    assert lat[0].max_estimate_error == 0.0
    # a latency of L frames at about V = 0.02 m/s puts the estimate about V L h behind
    assert lat[40].max_estimate_error == pytest.approx(paper_case.SPEED * 40 * 0.1, rel=0.3)
    assert lat[40].rms_tracking_error == lat[0].rms_tracking_error  # (3), (4) never take e/h
    assert lat[0].diverged_at is None and lat[40].diverged_at is None
    assert lat[80].diverged_at is not None


def test_noise_is_harmless_while_it_stays_below_eps_and_diverges_above(degradation):
    sig = degradation["sigma"]
    assert sig[0.0].max_estimate_error < sig[0.02].max_estimate_error < sig[0.1].max_estimate_error
    assert sig[0.02].rms_tracking_error == sig[0.0].rms_tracking_error
    assert sig[0.02].diverged_at is None
    assert sig[0.1].diverged_at is not None


def test_odometry_carries_the_loop_over_a_link_loss_that_holding_does_not(degradation):
    odo = degradation["loss_odometry"][30.0]
    hold = degradation["loss_hold"][30.0]
    assert odo.diverged_at is None and odo.max_estimate_error < 0.05
    assert odo.rms_tracking_error == degradation["latency"][0].rms_tracking_error
    assert hold.diverged_at is not None and 100.0 < hold.diverged_at
    assert hold.max_estimate_error > 5 * odo.max_estimate_error


def test_the_scenario_camera_is_the_documented_one():
    assert (POSITIONING.camera_period, POSITIONING.latency, POSITIONING.sigma_position) == (0.2, 1, 0.01)


def test_a_random_link_is_hidden_by_odometry_and_fatal_without_it(online_run):
    lossy = replace(POSITIONING, loss_mean_up_time=30.0, loss_mean_down_time=10.0)
    run = simulate_intelligent_space(intelligent_space_setup(positioning=lossy), 300.0)
    assert set(run.signals["is_positioning.source"]) == {SOURCE_CAMERA, SOURCE_ODOMETRY}
    for name in ("plant.x", "plant.y", "planner.x_r", "planner.y_r"):  # the estimate stays within eps
        assert run.signals[name] == online_run.signals[name][:3001], name
    held = simulate_intelligent_space(intelligent_space_setup(positioning=replace(lossy, odometry_fallback=0)), 300.0,
                                      stop_on_divergence=True)
    assert held.diverged is not None and "diverged" in held.diverged[1]
    assert SOURCE_HOLD in held.signals["is_positioning.source"]
