"""The FMU Compliance Checker (FMI Library 2.0.3) on every FMI 2.0 FMU, with its defaults and with options.

With no option it takes stopTime / 500 as its step, whatever the DefaultExperiment's stepSize
says, and accumulates its time (t += h): each FMU's DefaultExperiment makes that step one the
FMU takes (a whole multiple of h for the sampled ones).  Its results are checked against
fmusim's run of the same FMU with the same step (the inputs at their start values), which
computes its times as differences of output times, not sums.
"""

import pytest
from fmpy import read_model_description

from foreign_hosts import largest_difference, program, read_csv, run
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS


def check(fmu, tmp_path, *options):
    """fmuCheck on ``fmu`` with ``options``: its results (host CSV) once it passed without error."""
    out, log = tmp_path / "fmucheck.csv", tmp_path / "fmucheck.log"
    done = run([program("fmuCheck"), *options, "-o", out, "-e", log, fmu])
    text = log.read_text()
    assert done.returncode == 0, text[-3000:]
    assert "[FATAL]" not in text and "[ERROR]" not in text, text[-3000:]
    assert "0 Error(s)" in text  # its closing count
    return read_csv(out)


def fmusim(fmu, tmp_path, stop, step):
    out = tmp_path / "fmusim.csv"
    done = run([program("fmusim"), "--interface-type", "cs", "--stop-time", repr(stop), "--output-interval",
                repr(step), "--output-file", out, fmu])
    assert done.returncode == 0, done.stderr
    return read_csv(out)


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_with_no_option_every_fmu_passes_and_runs_its_default_experiment(fmu_dir, tmp_path, name):
    fmu = fmu_path(fmu_dir, name)
    stop = float(read_model_description(str(fmu)).defaultExperiment.stopTime)
    result = check(fmu, tmp_path)
    assert max(result[1]) == pytest.approx(stop, abs=1e-9)  # ran to the stop time, no step refused
    # fmuCheck writes 500 of the 501 points (its output times are sums too: one falls between two of them)
    difference, time, column, times = largest_difference(result, fmusim(fmu, tmp_path, stop, stop / 500))
    assert times >= 500
    assert difference <= 1e-9 * max(1.0, time), (column, time)  # its sums of h beside fmusim's products


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_with_a_step_of_h_and_every_output_point_every_fmu_passes(fmu_dir, tmp_path, name):
    fmu = fmu_path(fmu_dir, name)
    stop = 30.0
    result = check(fmu, tmp_path, "-h", "0.1", "-s", "30", "-n", "0")
    assert len(result[1]) == 301
    difference, time, column, times = largest_difference(result, fmusim(fmu, tmp_path, stop, 0.1))
    assert times == 301
    assert difference <= 1e-9 * max(1.0, time), (column, time)
