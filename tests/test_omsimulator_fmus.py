"""OMSimulator's command line (v3.0.0.post111) on each FMU alone, FMI 2.0 and FMI 3.0.

With no option it runs an FMU's DefaultExperiment.  It accumulates its time (t += h) and ends
with one more step of what is left to the stop time, even for an FMU that declares
``canHandleVariableCommunicationStepSize="false"``: a sampled FMU takes such steps as the
steps they mean (``wmr_cosim.components.interface.samples_in_step``).
"""

import numpy as np
import pytest

from foreign_hosts import largest_difference, program, read_csv, run
from test_omsimulator import TOLERANCE, as_elements, cli_run
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS


@pytest.mark.parametrize("fmi, name", [(fmi, name) for fmi in (2, 3) for name in COMPONENTS])
def test_the_command_line_runs_every_fmu_alone_with_no_option_as_fmusim(fmu_dir, fmu3_dir, tmp_path, fmi, name):
    fmu = fmu_path(fmu_dir if fmi == 2 else fmu3_dir, name)
    oms = cli_run(fmu, tmp_path / "oms.csv")
    done = run([program("fmusim"), "--output-file", tmp_path / "fmusim.csv", fmu])
    assert done.returncode == 0, done.stderr
    reference = read_csv(tmp_path / "fmusim.csv")
    assert max(oms[1]) == max(reference[1])  # the DefaultExperiment's stop time, reached
    difference, time, column, times = largest_difference(as_elements(oms), reference, reference[0][1:])
    assert times == len(reference[1])
    assert difference <= TOLERANCE * max(1.0, abs(reference[1][time][reference[0].index(column)])), (column, time)


@pytest.mark.parametrize("stop", [10.0, 200.0, 1000.0, 1200.0])
def test_a_sampled_fmu_takes_omsimulators_accumulated_time_at_any_stop_time(fmu_dir, tmp_path, stop):
    """The last step is a remainder of picoseconds (10 s, 200 s), or 0.0999999998 s (1000 s), or it overshoots
    (1200 s): the PI-FC takes exactly stop / h samples, each equal to the core's."""
    names, rows = cli_run(fmu_path(fmu_dir, "pifc"), tmp_path / "oms.csv", f"--stopTime={stop}", "--stepSize=0.1")
    block = COMPONENTS["pifc"].block(COMPONENTS["pifc"].defaults(), 0.0)
    inputs = (COMPONENTS["pifc"].defaults()["r"], COMPONENTS["pifc"].defaults()["y"])
    expected = {0.0: block.outputs()}
    for k in range(round(stop / 0.1)):
        expected[round((k + 1) * 0.1, 6)] = block.sample(k * 0.1, inputs)
    assert sorted(rows) == sorted(expected)
    got = np.array([[rows[t][names.index(n)] for n in ("u", "r_f", "e")] for t in sorted(rows)])
    np.testing.assert_allclose(got, np.array([expected[t] for t in sorted(rows)]), rtol=1e-11, atol=1e-12)
