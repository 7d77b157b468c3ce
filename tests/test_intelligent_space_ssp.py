"""intelligent_space.ssp: the scenario co-simulated over its FMUs, against the same scenario computed in one
process by the core's own loop (wmr_cosim.core.intelligent_space, written independently of the
components' blocks), and what it must show: on-line the robot reaches the goal and keeps 0.5 m from
everyone; the paper's off-line planner in the same space passes closer than that to a person."""

import json

import numpy as np
import pytest

from wmr_cosim.cli import main
from wmr_cosim.core.intelligent_space import GOAL_TOLERANCE, PEOPLE, REQUIRED_CLEARANCE
from wmr_cosim.orchestrator.results import clearance
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.intelligent_space import SSP_NAME, intelligent_space_structure
from wmr_cosim.ssp.read import read_structure

# Same operations in the same order but for the people's time t_k + h against t_0 + (k + 1) h:
# measured 1.1e-13 m; 1e-9 leaves room for round-off and catches any change of the models.
TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def space_ssp(fmu_dir):
    return fmu_dir / SSP_NAME


@pytest.fixture(scope="module")
def online(space_ssp):
    return simulate_ssp(space_ssp)


def _largest_difference(result, run):
    worst = 0.0
    compared = 0
    for name, values in run.signals.items():
        if name in result.columns:
            worst = max(worst, float(np.max(np.abs(result.signal(name) - np.asarray(values)))))
            compared += 1
    assert compared >= 30  # Fig. 3's signals, the estimate and the people
    return worst


def test_the_archive_holds_the_scenario(space_ssp):
    assert read_structure(space_ssp) == intelligent_space_structure()


def test_the_cosimulation_is_the_scenario_computed_in_one_process(online, online_run):
    assert list(online.times) == online_run.times
    assert _largest_difference(online, online_run) <= TOLERANCE


def test_on_line_the_robot_reaches_the_goal_and_keeps_clear_of_everyone(online, online_run):
    c = clearance(online)
    assert c["distance"] >= REQUIRED_CLEARANCE and c["what"].startswith("person")
    assert c["distance"] == pytest.approx(online_run.clearance.distance, abs=1e-9)
    assert np.hypot(online.signal("plant.x")[-1] - 1.0, online.signal("plant.y")[-1] - 11.0) < GOAL_TOLERANCE


def test_off_line_the_robot_passes_closer_than_half_a_metre_to_a_person(space_ssp, offline_run):
    # The off-line run reaches person 2 at about 654 s: 700 s show it.
    result = simulate_ssp(space_ssp, stop_time=700.0, overrides=["planner.online=0"])
    c = clearance(result)
    assert c["distance"] < REQUIRED_CLEARANCE and c["what"] == "person 2"
    assert c["distance"] == pytest.approx(offline_run.clearance.distance, abs=1e-9)
    assert c["time"] == pytest.approx(offline_run.clearance.time, abs=1e-6)


def test_the_in_process_run_is_the_cosimulation(space_ssp, online):
    alone = simulate_ssp(space_ssp, stop_time=300.0, in_process=True)
    n = len(alone.times)
    assert alone.columns == online.columns
    np.testing.assert_array_equal(alone.data, online.data[:n])


def test_summary_names_the_closest_approach(space_ssp, tmp_path, capsys):
    status = main(["run", str(space_ssp), "--out", str(tmp_path), "--stop-time", "400", "--no-plots"])
    out = capsys.readouterr().out
    assert status == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    c = summary["min_clearance"]
    assert c["what"] == "person 1" and 0.5 < c["distance"] < 2.0  # person 1 stands by the path 143-333 s
    assert f"closest approach {c['distance']:.3f} m, to person 1 at t = {c['time']:.1f} s" in out
    assert summary["unconnected_inputs"] == []  # person3..8 are not read with n_people = 2
    assert len(PEOPLE) == 2
