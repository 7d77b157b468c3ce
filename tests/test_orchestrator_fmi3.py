"""The orchestrator over FMI 3.0 FMUs, and over a system mixing FMI 2.0 and FMI 3.0 FMUs.

The FMI 2.0 run of the paper case (checked against the in-process loop of the core and the
closed forms elsewhere) is the reference: the FMI 3.0 FMUs run the same core through another
FMI library and another C API, so equal trajectories say that nothing is lost between them.
"""

import shutil

import numpy as np
import pytest

from wmr_cosim.components.build import fmu_path
from wmr_cosim.core.errors import SimulationError, UserError
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.paper_case import write_paper_case


def same_signals(result, reference, tolerance):
    assert result.columns == reference.columns
    np.testing.assert_array_equal(result.times, reference.times)
    for j, column in enumerate(reference.columns):
        np.testing.assert_allclose(result.data[:, j], reference.data[:, j], rtol=0, atol=tolerance, err_msg=column)


@pytest.fixture(scope="module")
def fmi3_run(fmu3_dir):
    return simulate_ssp(fmu3_dir / "paper_case.ssp")


def test_gauss_seidel_over_fmi3_equals_the_fmi2_run(fmi3_run, runs):
    same_signals(fmi3_run, runs["gauss-seidel", False], 1e-12)
    assert set(fmi3_run.models.values()) == {"wmr_plant", "wmr_pifc", "wmr_planner", "wmr_disturbance"}


def test_gauss_seidel_over_fmi3_equals_the_in_process_loop(fmi3_run, runs):
    same_signals(fmi3_run, runs["gauss-seidel", True], 1e-9)


def test_jacobi_over_fmi3_equals_the_fmi2_run(fmu3_dir, runs):
    same_signals(simulate_ssp(fmu3_dir / "paper_case.ssp", algorithm="jacobi"), runs["jacobi", False], 1e-12)


def test_a_system_mixing_fmi2_and_fmi3(fmu_dir, fmu3_dir, runs, tmp_path):
    """The plant and the planner FMI 2.0, the controllers and the disturbance FMI 3.0: the same run."""
    for name, folder in (("plant", fmu_dir), ("planner", fmu_dir), ("pifc", fmu3_dir), ("disturbance", fmu3_dir)):
        shutil.copy(fmu_path(folder, name), tmp_path)
    result = simulate_ssp(write_paper_case(tmp_path).path)
    same_signals(result, runs["gauss-seidel", False], 1e-12)


def test_fmi3_refusals_reach_the_user(fmu3_dir):
    """A step the FMI 3.0 planner refuses is a UserError before the run; a diverged loop names fmi3DoStep."""
    ssp = fmu3_dir / "paper_case.ssp"
    with pytest.raises(UserError, match="step size 0.15 s differs from planner.h"):
        simulate_ssp(ssp, step_size=0.15)
    with pytest.raises(SimulationError, match=r"planner: fmi3DoStep at t = [0-9.]+ s failed: .*tracking error"):
        simulate_ssp(ssp, overrides=["planner.eps_x=0.05", "planner.eps_y=0.05"], stop_time=600.0)


def test_the_intelligent_space_over_fmi3_is_the_scenario_computed_in_one_process(fmu3_dir, online_run):
    """intelligent_space.ssp as SSP 2.0 over the FMI 3.0 FMUs (positioning and people included)."""
    from test_intelligent_space_ssp import TOLERANCE, _largest_difference

    result = simulate_ssp(fmu3_dir / "intelligent_space.ssp")
    assert list(result.times) == online_run.times
    assert _largest_difference(result, online_run) <= TOLERANCE


def loops_seen(monkeypatch, ssp, **kwargs):
    """The run of ``ssp`` and the stepping loops the master used for it (a spy on Execution.advance)."""
    from wmr_cosim.orchestrator.master import Execution

    monkeypatch.delenv("WMR_COSIM_LOOP", raising=False)
    seen, original = [], Execution.advance

    def spy(self, k0, k1):
        seen.append(self.loop_kind)
        return original(self, k0, k1)

    monkeypatch.setattr(Execution, "advance", spy)
    return simulate_ssp(ssp, **kwargs), set(seen)


def test_the_fmi3_fmus_step_in_the_compiled_loop(fmu3_dir, runs, monkeypatch):
    """Their loader exports fmi3SetFloat64/DoStep/GetFloat64 in FMI 2.0's shape, which the compiled loop calls."""
    from wmr_cosim.orchestrator import compiled

    if compiled.loop_choice() != "compiled":
        pytest.skip("no compiled loop here")
    result, seen = loops_seen(monkeypatch, fmu3_dir / "paper_case.ssp", stop_time=100.0)
    assert seen == {"compiled"}
    reference = runs["gauss-seidel", False]
    np.testing.assert_array_equal(result.data, reference.data[: len(result.times)])


def test_an_fmi3_fmu_without_this_projects_loader_steps_in_pythons_loop(fmu_dir, fmu3_dir, runs, tmp_path,
                                                                        monkeypatch):
    """The FMI 3.0 PI-FC with pythonfmu3's own library as its binary (no loader, so none of its calls in
    FMI 2.0's shape): the master calls fmi3SetFloat64/DoStep/GetFloat64 through closures, in its Python
    loop, and the run is the same."""
    from conftest import without_loader

    for name, folder in (("plant", fmu3_dir), ("planner", fmu_dir), ("disturbance", fmu3_dir)):
        shutil.copy(fmu_path(folder, name), tmp_path)
    without_loader(fmu_path(fmu3_dir, "pifc"), fmu_path(tmp_path, "pifc"))
    result, seen = loops_seen(monkeypatch, write_paper_case(tmp_path).path, stop_time=100.0)  # 1000 steps of the loop
    assert seen == {"python"}
    reference = runs["gauss-seidel", False]
    n = len(result.times)
    assert n == 1001 and result.columns == reference.columns
    np.testing.assert_array_equal(result.times, reference.times[:n])
    np.testing.assert_allclose(result.data, reference.data[:n], rtol=0, atol=1e-12)
