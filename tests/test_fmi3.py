"""The FMI 3.0 FMUs: built from the same declarations as the FMI 2.0 ones, valid, and the same numbers.

Every check reads the FMU as a host would (its model description through fmpy, its binary
through fmpy's FMU3Slave) and compares with the declaration or with the FMI 2.0 FMU, whose
numbers the rest of the suite checks against closed forms and the core.
"""

import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.interface import UNITS
from wmr_cosim.components.reference import read_ref_opt
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.orchestrator.slave import extracted_fmu
from wmr_cosim.ssp.read import read_structure

NAMES = list(COMPONENTS)
TYPES = {"Real": "Float64", "Integer": "Int32"}


def slave(fmu, name="a"):
    """An instantiated fmpy FMU3Slave of ``fmu``, with its value references by name."""
    md = read_model_description(str(fmu))
    s = FMU3Slave(guid=md.guid, unzipDirectory=extracted_fmu(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(loggingOn=False)
    s.vr = {v.name: v.valueReference for v in md.modelVariables}
    return s


def initialized(fmu, name="a"):
    s = slave(fmu, name)
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    return s


def outputs(s, component):
    return s.getFloat64([s.vr[n] for n in component.outputs])


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates(fmu3_dir, name):
    assert validate_fmu(str(fmu_path(fmu3_dir, name))) == []


@pytest.mark.parametrize("name", NAMES)
def test_model_description_is_the_declaration(fmu3_dir, fmu_dir, name):
    component = COMPONENTS[name]
    md = read_model_description(str(fmu_path(fmu3_dir, name)))
    md2 = read_model_description(str(fmu_path(fmu_dir, name)))
    assert md.fmiVersion == "3.0" and md.modelName == component.model_name
    assert md.defaultExperiment.stopTime == str(component.stop_time) or float(md.defaultExperiment.stopTime) == component.stop_time
    by_name = {v.name: v for v in md.modelVariables}
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    assert list(by_name) == [v.name for v in component.variables] + ["time"]
    for v in component.variables:
        x = by_name[v.name]
        assert (x.type, x.causality, x.variability, x.description) == (TYPES[v.type], v.causality, v.variability,
                                                                        v.description)
        assert x.valueReference == vr2[v.name]  # the FMI 2.0 FMU's value references
        if v.start is None:
            assert x.start is None
        elif v.type == "Real":
            assert float(x.start) == v.start  # exactly: 17 significant digits
        else:
            assert int(x.start) == v.start
        assert x.unit == (v.unit if v.type == "Real" else None)
        if v.type == "Integer":
            assert (int(x.min), int(x.max)) == (v.min, v.max)
    time = by_name["time"]
    assert (time.causality, time.variability, time.unit) == ("independent", "continuous", "s")
    units = {u.name: u for u in md.unitDefinitions}
    for unit in {v.unit for v in md.modelVariables if v.unit is not None}:
        exponents = {k: getattr(units[unit].baseUnit, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
        assert {k: e for k, e in exponents.items() if e} == UNITS[unit]
    assert [(u.variable.name, u.dependencies) for u in md.outputs] == [(n, []) for n in component.outputs]
    assert sorted(u.variable.name for u in md.initialUnknowns) == sorted(
        v.name for v in component.variables if v.causality in ("output", "calculatedParameter"))
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize is (not component.sampled)
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


@pytest.mark.parametrize("name", NAMES)
def test_default_experiment_equals_the_fmi2_fmu(fmu3_dir, fmu_dir, name):
    """fmpy's simulate_fmu with its defaults: the same numbers, bit for bit, as the FMI 2.0 FMU."""
    r3 = simulate_fmu(str(fmu_path(fmu3_dir, name)))
    r2 = simulate_fmu(str(fmu_path(fmu_dir, name)))
    assert r3.dtype.names == r2.dtype.names and len(r3) == len(r2) > 100
    for column in r2.dtype.names:
        np.testing.assert_array_equal(r3[column], r2[column])


@pytest.mark.parametrize("name", NAMES)
def test_reference_results_beside_it(fmu3_dir, name):
    """The FMU reproduces the _ref.csv beside it from its _in.csv and _ref.opt (FMI cross-check rules)."""
    model = COMPONENTS[name].model_name
    opt = read_ref_opt(fmu3_dir / f"{model}_ref.opt")
    inputs = fmu3_dir / f"{model}_in.csv"
    result = simulate_fmu(str(fmu_path(fmu3_dir, name)), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                          output_interval=opt["StepSize"], input=read_csv(inputs) if inputs.exists() else None)
    reference = read_csv(fmu3_dir / f"{model}_ref.csv")
    assert len(result) == len(reference)
    for column in reference.dtype.names[1:]:
        scale = max(np.abs(reference[column]).max(), 1e-300)
        assert np.abs(result[column] - reference[column]).max() / scale < 1e-10, column


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_command_line(fmu3_dir, fmu_dir, tmp_path, name):
    """``fmpy simulate`` with no option runs each FMI 3.0 FMU as it runs the FMI 2.0 one (whose run
    test_fmpy_cli checks against closed forms and the core)."""
    from fmpy.cli import main

    results = []
    for folder in (fmu3_dir, fmu_dir):
        out = tmp_path / f"{folder.name}.csv"
        argv, sys.argv = sys.argv, ["fmpy", "simulate", str(fmu_path(folder, name)), "--output-file", str(out)]
        try:
            main()
        finally:
            sys.argv = argv
        results.append(np.genfromtxt(out, delimiter=",", names=True))
    assert len(results[0]) > 100
    for column in results[1].dtype.names:
        np.testing.assert_array_equal(results[0][column], results[1][column])


@pytest.mark.parametrize("name", ["pifc", "planner"])
def test_sampled_components_take_n_h_and_refuse_other_steps(fmu3_dir, name):
    component = COMPONENTS[name]
    fmu = fmu_path(fmu3_dir, name)
    a, b = initialized(fmu, "a"), initialized(fmu, "b")
    with pytest.raises(FMICallException) as refused:
        a.doStep(0.0, 0.15)
    assert refused.value.status == 3  # fmi3Error: refused, the instance usable
    a.doStep(0.0, 0.3)  # three samples with the inputs held
    for k in range(3):
        b.doStep(0.1 * k, 0.1)
    assert outputs(a, component) == outputs(b, component)
    assert a.getFloat64([a.vr["time"]]) == [0.3]
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_plant_takes_any_step(fmu3_dir):
    s = initialized(fmu_path(fmu3_dir, "plant"))
    s.doStep(0.0, 0.037)
    s.doStep(0.037, 1.5)
    assert s.getFloat64([s.vr["time"]]) == [0.037 + 1.5]
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_fmu_state_is_exact(fmu3_dir, name):
    """Get, serialize, step on, deserialize, set: the next steps repeat bit for bit."""
    component = COMPONENTS[name]
    s = initialized(fmu_path(fmu3_dir, name))
    for k in range(5):
        s.doStep(0.1 * k, 0.1)
    data = s.serializeFMUState(s.getFMUState())
    first = []
    for k in range(5, 10):
        s.doStep(0.1 * k, 0.1)
        first.append(outputs(s, component))
    state = s.deserializeFMUState(data)
    s.setFMUState(state)
    s.freeFMUState(state)
    assert s.getFloat64([s.vr["time"]]) == [0.1 * 4 + 0.1]  # the time of the state, not of the last step
    again = []
    for k in range(5, 10):
        s.doStep(0.1 * k, 0.1)
        again.append(outputs(s, component))
    assert again == first
    fresh = slave(fmu_path(fmu3_dir, name), "fresh")  # never initialized: the state brings it all
    state = fresh.deserializeFMUState(data)
    fresh.setFMUState(state)
    fresh.freeFMUState(state)
    elsewhere = []
    for k in range(5, 10):
        fresh.doStep(0.1 * k, 0.1)
        elsewhere.append(outputs(fresh, component))
    assert elsewhere == first
    for x in (s, fresh):
        x.terminate()
        x.freeInstance()


def test_build_record_and_guid(fmu3_dir):
    """The FMU's build record names the instantiation token of its model description."""
    import json

    for name in NAMES:
        with zipfile.ZipFile(fmu_path(fmu3_dir, name)) as z:
            token = ET.fromstring(z.read("modelDescription.xml")).get("instantiationToken")
            assert json.loads(z.read("resources/wmr_cosim_build.json"))["guid"] == token


def test_refused_calls_are_errors_and_the_instance_completes_its_run(fmu3_dir, fmu_dir):
    """Through the FMU's loader every mistake is fmi3Error with its reason, never fmi3Fatal."""
    pifc, plant = fmu_path(fmu3_dir, "pifc"), fmu_path(fmu3_dir, "plant")
    messages = []

    def log(env, status, category, message):
        messages.append((status, message.decode()))

    md = read_model_description(str(pifc))
    s = FMU3Slave(guid=md.guid, unzipDirectory=extracted_fmu(pifc), modelIdentifier="wmr_pifc", instanceName="c")
    s.instantiate(loggingOn=False, logMessage=log)
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def refused(call, *args, said):
        with pytest.raises(FMICallException) as e:
            call(*args)
        assert e.value.status == 3 and said in messages[-1][1], messages[-1:]

    s.enterInitializationMode(startTime=0.0)
    s.setFloat64([vr["beta"]], [0.5])  # beta > 1 is required: refused when the block is made
    refused(s.exitInitializationMode, said="beta")
    s.setFloat64([vr["beta"]], [4.0])  # still in initialization mode: the parameter can be set again
    s.exitInitializationMode()
    refused(s.setFloat64, [vr["u"]], [1.0], said="fmi3SetFloat64: u is an output: it cannot be set")
    refused(s.setFloat64, [vr["mode"]], [1.0], said="variable mode (valueReference 13) is Int32")
    refused(s.setFloat64, [vr["beta"]], [3.0], said="parameter beta is fixed")
    refused(s.setFloat64, [vr["time"]], [3.0], said="time is the independent variable")
    refused(s.setFloat64, [999], [3.0], said="no variable has valueReference 999")
    refused(s.setBoolean, [0], [True], said="no Boolean variable")
    refused(s.enterInitializationMode, said="not allowed in step mode")
    other = initialized(plant, "p")
    foreign = other.getFMUState()
    refused(s.setFMUState, foreign, said="it is not a state this FMU handed out")
    s.setFloat64([vr["r"]], [1.0])
    for k in range(10):
        s.doStep(0.1 * k, 0.1)
    assert s.getFloat64([vr["u"]])[0] != 0.0 and all(status < 4 for status, _ in messages)
    other.freeFMUState(foreign)
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_validate_checks_fmi3_fmus_and_ssp2_archives(fmu3_dir, capsys):
    from wmr_cosim.cli import main

    assert main(["validate", str(fmu3_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(NAMES) + 2 and all(": OK (" in line for line in lines)
    assert sum("FMI 3.0 co-simulation FMU" in line for line in lines) == len(NAMES)
    assert any("paper_case.ssp: OK (SSP 2.0, 5 components of 4 FMUs, 11 connections)" in line for line in lines)
    assert any("intelligent_space.ssp: OK (SSP 2.0, " in line for line in lines)


def test_validate_finds_a_foreign_model_description_in_an_fmi3_fmu(fmu3_dir, tmp_path, capsys):
    from wmr_cosim.cli import main

    source = fmu_path(fmu3_dir, "plant")
    target = tmp_path / source.name
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w") as out:
        for info in z.infolist():
            data = z.read(info)
            if info.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                data = data.replace(root.get("instantiationToken").encode(), b"00000000-1111-2222-3333-444444444444")
            out.writestr(info, data)
    assert main(["validate", str(target)]) == 1
    out = capsys.readouterr().out
    assert "its binary refuses fmi3InstantiateCoSimulation" in out


def test_build_both_keeps_each_generation_in_its_folder(fmu_dir, fmu3_dir, tmp_path, capsys):
    """``build --fmi both``: FMI 2.0 and SSP 1.0 in DIR, FMI 3.0 and SSP 2.0 in DIR/fmi3 (here up to date)."""
    import shutil

    from wmr_cosim.cli import main

    out = tmp_path / "out"
    shutil.copytree(fmu_dir, out)
    shutil.copytree(fmu3_dir, out / "fmi3")
    capsys.readouterr()
    assert main(["build", "--out", str(out), "--fmi", "both"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and all(line.startswith("up to date ") for line in lines)
    for folder, version, ssp in ((out, "2.0", "1.0"), (out / "fmi3", "3.0", "2.0")):
        assert f"up to date {folder / 'paper_case.ssp'}" in lines
        assert read_model_description(str(fmu_path(folder, "plant"))).fmiVersion == version
        assert read_structure(folder / "paper_case.ssp").version == ssp


def test_the_fmus_pythonfmu3_leaves_its_builder_unimported(fmu3_dir, tmp_path):
    """pythonfmu3's package in the FMUs imports its builder (argparse, logging, xml.dom) only when asked for."""
    from test_fmus import assert_builder_unimported

    assert_builder_unimported([fmu_path(fmu3_dir, name) for name in NAMES], "pythonfmu3", "Fmi3Slave, Float64",
                              tmp_path)
