"""Reference results next to each FMU (FMI cross-check rules): their format, and each FMU reproducing its own.

The reference outputs are computed from the core math in this process; here every FMU is
simulated by fmpy from its ``_in.csv`` and ``_ref.opt`` alone and must give its ``_ref.csv``.
"""

import shutil

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

from wmr_cosim.components.build import COMPONENTS, fmu_path
from wmr_cosim.components.reference import (SUFFIXES, read_ref_opt, reference_case, reference_files,
                                            write_reference_results)
from wmr_cosim.core.pifc import MODE_LINEAR

NAMES = list(COMPONENTS)

# The FMU runs its own copy of the same core on the same inputs, and the CSV files carry 17
# significant digits (they read back bit for bit). What remains is fmpy's time grid: it steps
# by (n + 1) h - n h, which differs from h in the last bits, and it applies an input at a time
# that may differ from the row's by the last bit. Measured, relative to each signal's peak:
# plant 1.0e-13, planner 7.7e-15, PI-FC 2.4e-15, disturbance 0. 1e-10 leaves room for another
# libm and is eight orders below a 1 % change of one plant gain (1e-2, test below).
TOLERANCE = 1e-10


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    out = tmp_path_factory.mktemp("references")
    write_reference_results(out)
    return out


def simulate(host, fmu, folder, model, **kwargs):
    """fmpy's simulate_fmu from the model's _in.csv and _ref.opt, on an instance the host keeps."""
    opt = read_ref_opt(folder / f"{model}_ref.opt")
    inputs = folder / f"{model}_in.csv"
    return simulate_fmu(str(fmu), fmu_instance=host.instance(fmu, model), fmi_type="CoSimulation",
                        start_time=opt["StartTime"], stop_time=opt["StopTime"], output_interval=opt["StepSize"],
                        input=read_csv(inputs) if inputs.exists() else None, **kwargs)


def largest_difference(result, reference):
    """Largest difference between the result and the reference, relative to each signal's peak."""
    assert len(result) == len(reference)
    np.testing.assert_allclose(result["time"], reference["time"], rtol=1e-12, atol=0)
    worst = 0.0
    for name in reference.dtype.names[1:]:
        scale = max(np.abs(reference[name]).max(), 1e-300)
        worst = max(worst, np.abs(result[name] - reference[name]).max() / scale)
    return worst


def test_every_fmu_has_its_reference_files(references):
    names = sorted(p.name for p in references.iterdir())
    expected = sorted(f"{COMPONENTS[n].model_name}{s}" for n in NAMES for s in SUFFIXES
                      if COMPONENTS[n].inputs or s != "_in.csv")  # sources (disturbance, pedestrians): no inputs
    assert names == expected


@pytest.mark.parametrize("name", NAMES)
def test_files_follow_the_cross_check_rules(fmu_dir, references, tmp_path, name):
    """fmpy's validator of the cross-check repository accepts the FMU with its files."""
    model = COMPONENTS[name].model_name
    folder = tmp_path / "fmus" / "2.0" / "cs" / "linux64" / "wmr-cosim" / "0.1.0" / model
    folder.mkdir(parents=True)
    shutil.copy(fmu_path(fmu_dir, name), folder)
    for file in references.glob(f"{model}_*"):
        shutil.copy(file, folder)
    assert validate_test_fmu(str(folder)) == []
    md = read_model_description(str(folder / f"{model}.fmu"))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    opt = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
    assert opt["StepSize"] == opt["OutputIntervalLength"] > 0
    for suffix, names in (("_in.csv", inputs), ("_ref.csv", outputs)):
        path = folder / f"{model}{suffix}"
        if not names:
            assert not path.exists()
            continue
        lines = path.read_text().splitlines()
        assert lines[0] == ",".join(f'"{n}"' for n in ["time"] + names)  # names quoted, as in the FMU
        assert path.stat().st_size < 1e6 and 100 < len(lines) < 1000
        t = read_csv(str(path))["time"]
        assert t[0] == opt["StartTime"] and t[-1] == pytest.approx(opt["StopTime"], rel=1e-12)
        assert np.all(np.diff(t) >= 0)


@pytest.mark.parametrize("name", NAMES)
def test_fmu_reproduces_its_reference(fmu_dir, references, host, name):
    model = COMPONENTS[name].model_name
    reference = read_csv(str(references / f"{model}_ref.csv"))
    result = simulate(host, fmu_path(fmu_dir, name), references, model, output=list(reference.dtype.names[1:]))
    assert largest_difference(result, reference) <= TOLERANCE
    assert not any("error" in m.lower() for m in host.text().splitlines())


def test_references_exercise_the_models(references):
    """Every output moves (but for people beyond n_people, standing at (0, 0) by declaration), and the
    PI-FC's error passes B_e (the fuzzy block saturates)."""
    walking = COMPONENTS["pedestrians"].parameter_defaults()["n_people"]
    idle = {f"p{i}_{q}" for i in range(walking + 1, 9) for q in ("x", "y", "vx", "vy")}
    for file in references.glob("*_ref.csv"):
        reference = read_csv(str(file))
        for name in reference.dtype.names[1:]:
            if file.name == "wmr_pedestrians_ref.csv" and name in idle:
                assert np.ptp(reference[name]) == 0 and reference[name][0] == 0, name
                continue
            assert np.ptp(reference[name]) > 0, (file.name, name)
    pifc = read_csv(str(references / "wmr_pifc_ref.csv"))
    assert np.abs(pifc["e"]).max() > 0.3 * 2  # B_e = 0.3 (C-1)
    planner = read_csv(str(references / "wmr_planner_ref.csv"))
    assert np.abs(planner["e_x"]).max() > 0.2  # eps_x: the correction branch of (3)


def test_pifc_in_linear_mode_reproduces_its_reference(fmu_dir, host, tmp_path):
    """mode = 1 (linear PI (17)): the same case, the reference computed in process for that mode."""
    for file, data in reference_files(reference_case("pifc", mode=MODE_LINEAR)).items():
        (tmp_path / file).write_bytes(data)
    reference = read_csv(str(tmp_path / "wmr_pifc_ref.csv"))
    result = simulate(host, fmu_path(fmu_dir, "pifc"), tmp_path, "wmr_pifc", start_values={"mode": MODE_LINEAR},
                      output=["u", "r_f", "e"])
    assert largest_difference(result, reference) <= TOLERANCE
    fuzzy = reference_case("pifc").outputs[1]
    assert max(abs(a[1] - b[1]) for a, b in zip(fuzzy, reference_case("pifc", mode=MODE_LINEAR).outputs[1])) > 0.01  # u


def test_a_changed_parameter_is_seen(fmu_dir, references, host):
    """The comparison can fail: a plant gain 1 % off moves the pose far beyond the tolerance."""
    reference = read_csv(str(references / "wmr_plant_ref.csv"))
    result = simulate(host, fmu_path(fmu_dir, "plant"), references, "wmr_plant", start_values={"k_p2": 1.01},
                      output=list(reference.dtype.names[1:]))
    assert largest_difference(result, reference) > 1e6 * TOLERANCE


def test_files_are_rewritten_only_when_their_content_changes(references, tmp_path):
    first = write_reference_results(tmp_path)
    with_inputs = sum(1 for c in COMPONENTS.values() if c.inputs)
    assert all(r.built for r in first) and len(first) == 2 * len(COMPONENTS) + with_inputs
    assert not any(r.built for r in write_reference_results(tmp_path))
    (tmp_path / "wmr_plant_ref.csv").write_text("stale\n")
    again = write_reference_results(tmp_path)
    assert [r.path.name for r in again if r.built] == ["wmr_plant_ref.csv"]
    assert all(r.built for r in write_reference_results(tmp_path, force=True))
    for file in references.iterdir():
        assert (tmp_path / file.name).read_bytes() == file.read_bytes()  # reproducible
