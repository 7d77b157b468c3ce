"""fmusim (Reference-FMUs v0.0.39) on every FMU, FMI 2.0 and FMI 3.0, with its defaults and with options.

fmusim computes each communication point as a difference of output times, so its steps come as
0.09999999999999998 or 0.1000000000000001 s.  With no option it runs the DefaultExperiment;
with the FMU's ``<model>_in.csv`` and the interval and stop time of ``<model>_ref.opt`` it must
give ``<model>_ref.csv``, which is computed from the core math, not by running the FMU.
"""

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from foreign_hosts import largest_difference, program, read_csv, run
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS

CASES = [(fmi, name) for fmi in (2, 3) for name in COMPONENTS]


@pytest.fixture
def folder(request, fmu_dir, fmu3_dir):
    return {2: fmu_dir, 3: fmu3_dir}


def fmusim(fmu, out, *options):
    done = run([program("fmusim"), *options, "--output-file", out, fmu])
    assert done.returncode == 0, done.stdout + done.stderr
    return read_csv(out)


def reference_options(opt):
    """``--stop-time`` and ``--output-interval`` from a ``_ref.opt`` (the FMI cross-check rules' file)."""
    values = dict(line.split(", ") for line in opt.read_text().splitlines())
    return ["--stop-time", values["StopTime"], "--output-interval", values["OutputIntervalLength"]]


@pytest.mark.parametrize("fmi, name", CASES)
def test_with_no_option_every_fmu_runs_its_default_experiment_as_fmpy_does(folder, tmp_path, fmi, name):
    fmu = fmu_path(folder[fmi], name)
    got = fmusim(fmu, tmp_path / "fmusim.csv")
    experiment = read_model_description(str(fmu)).defaultExperiment
    assert max(got[1]) == float(experiment.stopTime)
    assert min(np.diff(sorted(got[1]))) == pytest.approx(float(experiment.stepSize))  # fmusim steps by stepSize
    # fmpy on the same DefaultExperiment, at the same step (its own default is stopTime / 500): another host's loop
    expected = simulate_fmu(str(fmu), output_interval=float(experiment.stepSize))
    names = [n for n in expected.dtype.names]
    rows = {round(float(r[0]), 6): [float(x) for x in r] for r in expected}
    difference, time, column, times = largest_difference(got, (names, rows))
    assert times == len(rows)
    assert difference <= 1e-12 * max(1.0, abs(time)), (column, time)


@pytest.mark.parametrize("fmi, name", CASES)
def test_with_the_reference_inputs_every_fmu_gives_its_reference_results(folder, tmp_path, fmi, name):
    fmu = fmu_path(folder[fmi], name)
    model = fmu.stem
    inputs = fmu.parent / f"{model}_in.csv"
    options = reference_options(fmu.parent / f"{model}_ref.opt")
    if inputs.exists():
        options += ["--input-file", inputs]
    got = fmusim(fmu, tmp_path / "fmusim.csv", "--interface-type", "cs", *options)
    reference = read_csv(fmu.parent / f"{model}_ref.csv")
    difference, time, column, times = largest_difference(got, reference)
    assert times == len(reference[1])
    assert difference <= 1e-9, (column, time)  # measured: 1.3e-12


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_plant_with_zero_inputs_stays_at_its_start_state_exactly(folder, tmp_path, fmi):
    fmu = fmu_path(folder[fmi], "plant")
    names, rows = fmusim(fmu, tmp_path / "fmusim.csv", "--stop-time", "20", "--output-interval", "0.1",
                         "--start-value", "u1", "0", "--start-value", "u2", "0")
    table = np.array([rows[t] for t in sorted(rows)])
    start = table[0, [names.index(n) for n in ("x", "y", "theta", "v", "omega")]]
    assert len(table) == 201
    assert (table[:, [names.index(n) for n in ("x", "y", "theta", "v", "omega")]] == start).all()
