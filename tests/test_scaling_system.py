"""The two-robot system of benchmarks/bench_performance.py: ten instances in one SSP, each robot the paper case.

The scaling benchmark divides by the number of instances; that is only fair if both robots run the
whole paper case, independently of each other: each robot's columns must equal a run of
paper_case.ssp alone, to the bit.
"""

import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from bench_performance import two_robots  # noqa: E402

from wmr_cosim.orchestrator.simulate import simulate_ssp  # noqa: E402


def test_each_robot_of_the_two_robot_system_is_the_paper_case(fmu_dir, tmp_path):
    for fmu in fmu_dir.glob("*.fmu"):
        shutil.copy(fmu, tmp_path)
    both = simulate_ssp(two_robots(tmp_path), stop_time=60.0)
    alone = simulate_ssp(fmu_dir / "paper_case.ssp", stop_time=60.0)
    assert len(both.models) == 2 * len(alone.models) == 10
    for robot in "ab":
        columns = [both.columns.index(f"{robot}_{c}") for c in alone.columns]
        assert both.data[:, columns].tobytes() == alone.data.tobytes()
    assert np.ptp(alone.signal("plant.x")) > 0.1  # the robot moved: the comparison is not of constants
