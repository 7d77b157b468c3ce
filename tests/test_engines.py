"""Other co-simulation engines run paper_case.ssp as written and agree with our Jacobi run.

ecos (ecospy) and libcosim (libcosimpy) each load the archive themselves: its SSD, its
``.ssv`` bindings, its FMUs.  Both step every element from the same sampled values and
then pass them on, which is our Jacobi master; the signals of Fig. 3 must agree to 1e-6
over 300 s of simulated time (the robot is well on its way, the disturbance has switched
twice).  How each engine picks parameter sets (their sources):

* libcosim's ``ssp_loader`` makes a default set from the first binding of every component
  and a set per name; ``cosim_ssp_execution_create`` applies the default one.
* ecos collects the bindings of all components by set name; ``simulation::init`` applies
  only the set it is given by name, none when called plainly (ecos 0.7.2).  The archive
  names every set :data:`PARAMETER_SET`, so that one name carries every binding.
"""

import importlib
from pathlib import Path

import numpy as np
import pytest

from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.paper_case import PARAMETER_SET, paper_case_structure, write_paper_case
from wmr_cosim.ssp.read import read_structure
from wmr_cosim.ssp.write import write_ssp

STOP_TIME = 300.0
TOLERANCE = 1e-6
SIGNALS = [("plant", "x"), ("plant", "y"), ("plant", "theta"), ("pifc_v", "u"), ("pifc_theta", "u")]


def engine(module):
    """The engine's Python package, or a skip saying why it cannot be used here."""
    try:
        return importlib.import_module(module)
    except (ImportError, OSError) as e:  # OSError: the wheel's shared library does not load
        pytest.skip(f"{module} cannot be imported ({e}); it comes with pip install -e '.[test]', "
                    "ecospy also needs Debian's libtbb12")


@pytest.fixture(scope="module")
def ssp(fmu_dir):
    write_paper_case(fmu_dir)
    return fmu_dir / "paper_case.ssp"


@pytest.fixture(scope="module")
def step_size(ssp):
    return read_structure(ssp).master.step_size


@pytest.fixture(scope="module")
def jacobi(ssp):
    """Our Jacobi run: one row per communication point t_k = k h, k = 0..N, one column per signal."""
    result = simulate_ssp(ssp, stop_time=STOP_TIME, algorithm="jacobi")
    return np.column_stack([result.signal(f"{e}.{v}") for e, v in SIGNALS])


def assert_agrees(rows, jacobi, first=0):
    rows = np.asarray(rows)
    assert rows.shape == jacobi[first:].shape
    difference = np.abs(rows - jacobi[first:]).max(axis=0)
    assert (difference <= TOLERANCE).all(), dict(zip((f"{e}.{v}" for e, v in SIGNALS), difference))


def test_the_run_compared_is_a_real_one(jacobi):
    start, end = jacobi[0, :2], jacobi[-1, :2]
    assert np.hypot(*(end - start)) > 3.0  # metres travelled: a path, not a robot at rest
    assert np.ptp(jacobi[:, 4]) > 0.1  # the heading controller works


def ecos_run(ecospy, ssp, stop_time, step_size, parameter_set=PARAMETER_SET):
    """ecos on ``ssp``: rows at t_k = k h, k = 0..N (``parameter_set`` None: a plain init())."""
    ecospy.EcosLib.set_log_level("warn")
    with ecospy.EcosSimulation(ssp_path=str(ssp), step_size=step_size) as sim:
        sim.init(parameter_set=parameter_set) if parameter_set else sim.init()
        rows = [[sim.get_real(f"{e}::{v}") for e, v in SIGNALS]]
        for _ in range(round(stop_time / step_size)):
            sim.step()
            rows.append([sim.get_real(f"{e}::{v}") for e, v in SIGNALS])
        assert sim.get_time() == pytest.approx(stop_time)
        bound = (sim.get_real("pifc_v::B_e"), sim.get_real("pifc_theta::B_e"))
        sim.terminate()
    return np.array(rows), bound


def libcosim_run(ssp, stop_time, step_size):
    """libcosim on ``ssp`` (its step size from the archive's OSP annotation): rows at t_k, k = 1..N."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    n_steps = round(stop_time / step_size)
    execution = CosimExecution.from_ssp_file(str(ssp))
    observer = CosimObserver.create_time_series(buffer_size=n_steps + 1)
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    references = {e: {v.name.decode(): v.reference for v in execution.slave_variables(index[e])} for e, _ in SIGNALS}
    for e, v in SIGNALS:
        observer.start_time_series(index[e], references[e][v], CosimVariableType.REAL)
    assert execution.simulate_until(round(stop_time * 1e9))  # libcosim counts nanoseconds
    columns = []
    for e, v in SIGNALS:  # steps 1..N: libcosimpy trims its answer by the number of step-0 samples
        times, steps, samples = observer.time_series_real_samples(index[e], references[e][v], from_step=1,
                                                                  sample_count=n_steps)
        assert steps == list(range(1, n_steps + 1))
        assert np.allclose(np.array(times) * 1e-9, np.arange(1, n_steps + 1) * step_size, rtol=0, atol=1e-9)
        columns.append(samples)
    return np.column_stack(columns)


def test_ecos_runs_the_archive_as_written(ssp, step_size, jacobi):
    rows, bound = ecos_run(engine("ecospy"), ssp, STOP_TIME, step_size)
    assert bound == (0.3, 0.45)  # both controllers' bindings applied
    assert_agrees(rows, jacobi)


def test_libcosim_runs_the_archive_as_written(ssp, step_size, jacobi):
    engine("libcosimpy")
    assert_agrees(libcosim_run(ssp, STOP_TIME, step_size), jacobi, first=1)


def test_archives_with_a_set_per_element_still_read(tmp_path, ssp):
    """Archives written before the common set name bound the same values under element names."""
    old = paper_case_structure()
    for component in old.components:
        component.parameter_sets = [(component.name, entries, source) for _, entries, source in
                                    component.parameter_sets]
    fmus = {c.source: ssp.parent / c.source.removeprefix("resources/") for c in old.components}
    write_ssp(old, tmp_path / "old.ssp", fmus)
    read = read_structure(tmp_path / "old.ssp")
    assert [s[0] for c in read.components for s in c.parameter_sets] == [c.name for c in read.components]
    assert {c.name: c.parameters() for c in read.components} == {
        c.name: c.parameters() for c in read_structure(ssp).components}
    assert read.component("pifc_theta").parameters()["B_e"].value == 0.45


def test_the_ecos_command_line_runs_the_archive_with_no_python_in_its_process(ssp, step_size, jacobi, tmp_path):
    """ecos's own executable: a C++ host whose process has no interpreter but the FMUs' loaders bring."""
    import os
    import shutil
    import subprocess

    ecospy = engine("ecospy")
    shipped = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not shipped.exists():
        pytest.skip(f"this ecospy wheel ships no command-line tool ({shipped} is missing)")
    executable = tmp_path / "ecos"
    shutil.copyfile(shipped, executable)  # the wheel ships it without the execute bit
    executable.chmod(0o755)
    libraries = sorted({str(p.parent) for p in Path(ecospy.__file__).parent.rglob("libecos*.so*")})
    env = {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": os.pathsep.join(libraries)}
    stop_time = 120.0  # past the first switch of the disturbance; the executable is slow to log
    done = subprocess.run([str(executable), "simulate", "--path", str(ssp), "--stepSize", repr(step_size),
                           "--stopTime", repr(stop_time), "--parameterSet", PARAMETER_SET, "-l", "warn"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(tmp_path / "paper_case.csv") as f:
        header = [h.strip().removesuffix("[REAL]") for h in f.readline().split(",")]
        data = np.loadtxt(f, delimiter=",")
    columns = [header.index(f"{e}::{v}") for e, v in SIGNALS]
    # its CSV keeps 6 decimals: the comparison is to its rounding, 5e-7
    expected = jacobi[: round(stop_time / step_size) + 1]
    assert data.shape[0] == expected.shape[0]
    difference = np.abs(data[:, columns] - expected).max(axis=0)
    assert (difference <= 5.1e-7).all(), dict(zip((f"{e}.{v}" for e, v in SIGNALS), difference))
