"""Several copies of a system in one SSP (ssp.systems.replicated), as the scaling benchmark runs two robots.

The scaling benchmark (benchmarks/bench_performance.py) divides by the number of instances; that is
only fair if each robot runs the whole paper case, independently of the others: each robot's
columns must equal a run of paper_case.ssp alone, to the bit.
"""

import shutil

import numpy as np
import pytest

from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.paper_case import PAPER_CASE
from wmr_cosim.ssp.systems import replicated, write_system


def test_each_robot_of_two_in_one_system_is_the_paper_case(fmu_dir, tmp_path):
    for fmu in fmu_dir.glob("*.fmu"):
        shutil.copy(fmu, tmp_path)
    system = replicated(PAPER_CASE, ("a", "b"), "two_robots.ssp", "two_robots")
    both = simulate_ssp(write_system(system, tmp_path).path, stop_time=60.0)
    alone = simulate_ssp(fmu_dir / "paper_case.ssp", stop_time=60.0)
    assert len(both.models) == 2 * len(alone.models) == 10
    for robot in "ab":
        columns = [both.columns.index(f"{robot}_{c}") for c in alone.columns]
        assert both.data[:, columns].tobytes() == alone.data.tobytes()
    assert np.ptp(alone.signal("plant.x")) > 0.1  # the robot moved: the comparison is not of constants


@pytest.mark.parametrize("prefixes", [(), ("a", "a")])
def test_replicated_refuses_no_or_repeated_prefixes(prefixes):
    with pytest.raises(ValueError, match="must be distinct"):
        replicated(PAPER_CASE, prefixes, "x.ssp", "x")
