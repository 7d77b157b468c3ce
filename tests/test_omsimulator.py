"""OMSimulator (v3.0.0.post111) on the FMUs and the SSPs as ``wmr-cosim build`` writes them.

Its Python API (``OMSimulator.SSP``) builds the system itself and reads SSP 1.0 and SSP 2.0;
its command line imports an SSP 1.0 system from OpenModelica's annotation, which the writer
puts on every system.  Its master is Jacobi-like: every element steps on the outputs of the
previous communication point, which is our ``--algorithm jacobi``.  It accumulates its time
(t += h) and ends with one more step of what is left to the stop time: 7e-12 s at 200 s,
0.0999999998 s at 1000 s.  Each run is a process of its own, as a user's script is.
"""

import pytest

from foreign_hosts import largest_difference, omsimulator_python, program, read_csv, run, run_python
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.read import read_structure

# A user's script: the system, its stop time and step, a result file; "--no-terminate" ends it as a
# script whose simulation raised does, without terminate() and delete().
API_SCRIPT = """
import sys
from OMSimulator import SSP
path, stop, result = sys.argv[1], float(sys.argv[2]), sys.argv[3]
instance = SSP(path).instantiate()
instance.setResultFile(result)
instance.setStopTime(stop)
instance.setFixedStepSize(0.1)
instance.initialize()
instance.simulate()
if "--no-terminate" not in sys.argv:
    instance.terminate()
    instance.delete()
"""
TOLERANCE = 1e-8  # m, and the same relative to 1 for the other signals: OMSimulator's CSV has 12 digits


def api_run(ssp, stop, out, *flags):
    done = run_python(API_SCRIPT, [ssp, repr(stop), out, *flags], omsimulator_python(), out.parent)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    if read_structure(ssp).version == "1.0":  # over FMI 2.0 FMUs; OMSimulator 3.0 reads no FMI 3.0 InitialUnknown
        assert "Alg. loop" not in done.stdout + done.stderr  # the InitialUnknowns' dependencies are stated
    return read_csv(out)


def cli_run(target, out, *options):
    done = run([program("OMSimulator"), *options, f"--resultFile={out}", target], cwd=out.parent)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "error:" not in done.stdout + done.stderr, done.stdout[-3000:]
    return read_csv(out)


def as_elements(result):
    """OMSimulator's columns ``[<model>.]<system>.<element>.<variable>`` named ``<element>.<variable>``."""
    names, rows = result
    return [names[0]] + [".".join(n.split(".")[-2:]) for n in names[1:]], rows


def jacobi(ssp, stop):
    """Our Jacobi run as a host CSV would hold it: its outputs, one row per communication point."""
    result = simulate_ssp(ssp, stop_time=stop, algorithm="jacobi")
    names = ["time", *result.columns]
    return names, {round(float(row[0]), 6): list(row) for row in result.table}


def assert_equal_runs(result, expected, rows):
    difference, time, column, times = largest_difference(as_elements(result), expected, expected[0][1:])
    assert times == rows
    assert difference <= TOLERANCE * max(1.0, abs(expected[1][time][expected[0].index(column)])), (column, time)


@pytest.fixture(scope="module")
def systems(fmu_dir, fmu3_dir):
    return {(name, fmi): folder / f"{name}.ssp" for name in ("paper_case", "intelligent_space")
            for fmi, folder in ((2, fmu_dir), (3, fmu3_dir))}


@pytest.mark.parametrize("stop", [10.0, 200.0])
def test_the_api_runs_the_paper_case_as_our_jacobi_master(systems, tmp_path, stop):
    """At 10 s and 200 s OMSimulator ends with a step of 2e-14 s and 7e-12 s: no sample, nothing changed."""
    ssp = systems["paper_case", 2]
    assert_equal_runs(api_run(ssp, stop, tmp_path / "oms.csv"), jacobi(ssp, stop), int(stop / 0.1) + 1)


@pytest.mark.parametrize("system", ["paper_case", "intelligent_space"])
def test_the_api_runs_the_ssp_1_archives_as_our_jacobi_master(systems, tmp_path, system):
    stop = 100.0
    assert_equal_runs(api_run(systems[system, 2], stop, tmp_path / "one.csv"), jacobi(systems[system, 2], stop), 1001)


def test_the_api_runs_the_ssp_2_paper_case_as_the_ssp_1_one(systems, tmp_path):
    stop = 100.0
    one = api_run(systems["paper_case", 2], stop, tmp_path / "one.csv")
    two = api_run(systems["paper_case", 3], stop, tmp_path / "two.csv")
    difference, time, column, times = largest_difference(as_elements(one), as_elements(two))
    assert times == 1001 and difference == 0.0, (column, time)  # the same code, in FMI 2.0 and FMI 3.0


def test_the_api_cannot_initialize_the_ssp_2_intelligent_space_as_docs_fmi3_says(systems, tmp_path):
    """OMSimulator 3.0 reads no FMI 3.0 InitialUnknown (it looks for FMI 2.0's InitialUnknowns element), so it
    takes every output for dependent on every input, one algebraic loop, which it solves with KINSOL and the
    FMUs' directional derivatives; the positioning's initial estimate follows its input x, so KINSOL needs them."""
    done = run_python(API_SCRIPT, [systems["intelligent_space", 3], "1.0", tmp_path / "oms.csv"], omsimulator_python(),
                      tmp_path)
    assert done.returncode != 0
    assert ('[getDirectionalDerivative] FMU "model.root.plant" doesn\'t support directional derivatives'
            in done.stdout + done.stderr)


def test_the_command_line_runs_the_paper_case_as_the_api_and_our_jacobi_master(systems, tmp_path):
    ssp, stop = systems["paper_case", 2], 200.0
    cli = cli_run(ssp, tmp_path / "cli.csv", f"--stopTime={stop}", "--stepSize=0.1")
    assert_equal_runs(cli, jacobi(ssp, stop), 2001)
    difference, time, column, _ = largest_difference(as_elements(cli), as_elements(api_run(ssp, stop, tmp_path / "api.csv")))
    assert difference == 0.0, (column, time)


def test_the_command_line_runs_the_intelligent_space_with_no_option_but_its_stop_time(systems, tmp_path):
    """The step comes from the system's OpenModelica annotation."""
    ssp, stop = systems["intelligent_space", 2], 100.0
    assert_equal_runs(cli_run(ssp, tmp_path / "cli.csv", f"--stopTime={stop}"), jacobi(ssp, stop), 1001)


def test_the_command_line_cannot_read_ssp_2_types_as_docs_fmi3_says(systems, tmp_path):
    """OMSimulator 3.0's C++ importer takes SSP 2.0 connector types for unknown SSP 1.0 ones (docs/fmi3.md)."""
    done = run([program("OMSimulator"), "--stopTime=1", systems["paper_case", 3]], cwd=tmp_path)
    assert done.returncode != 0
    assert "[getTypeString] Failed to import ssd:Connector:type Version-1.0" in done.stdout + done.stderr


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_script_that_ends_without_terminate_exits_cleanly(systems, tmp_path, fmi):
    """OMSimulator's static destructors terminate the instances after Python was finalized: the loaders
    answer without calling into Python (a segfault in PyThreadState_New before)."""
    names, rows = api_run(systems["paper_case", fmi], 10.0, tmp_path / "oms.csv", "--no-terminate")
    assert max(rows) == 10.0
