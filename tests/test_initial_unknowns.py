"""The dependencies of the initial unknowns: declared once per block, measured, written, and shown by the FMU.

FMI reads an InitialUnknown without ``dependencies`` as depending on every known, inputs included,
which makes a host that orders its initialization by them (OMSimulator) see one algebraic loop over
the whole system.  Each block declares which inputs its outputs at the end of initialization depend
on (``Block.initial_dependencies``); here that declaration is checked against the block itself,
by perturbing each input, and against what the FMU writes and shows in initialization mode.
"""

import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description

from conftest import get, set_
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS

# Parameter values beside the defaults under which the dependencies are measured
VARIANTS = {
    "planner": [{"online": 1, "n_people": 8}],
    "is_positioning": [{"quantization_position": 0.0, "quantization_heading": 0.0, "latency": 0}],
}


def measured_dependencies(component, changes):
    """output -> the inputs whose change moves it at the end of initialization, by perturbing each input."""
    values = {**component.defaults(), **changes}
    base = component.block(dict(values), 0.0).outputs()
    found = {}
    for name in component.inputs:
        for delta in (0.37, -1.3):
            moved = component.block({**values, name: values[name] + delta}, 0.0).outputs()
            for output, a, b in zip(component.outputs, base, moved):
                if a != b:
                    found.setdefault(output, set()).add(name)
    return found


@pytest.mark.parametrize("name, changes", [(n, c) for n in COMPONENTS for c in [{}, *VARIANTS.get(n, [])]])
def test_the_declared_initial_dependencies_are_the_measured_ones(name, changes):
    component = COMPONENTS[name]
    declared = {output: set(inputs) for output, inputs in component.block.initial_dependencies.items()}
    assert measured_dependencies(component, changes) == declared


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_the_model_description_states_every_initial_unknowns_knowns(fmu_dir, fmu3_dir, name):
    component = COMPONENTS[name]
    parameters = set(component.names("parameter"))
    declared = component.block.initial_dependencies
    # FMI 2.0: by index (1-based, in the order of ModelVariables)
    fmu = fmu_path(fmu_dir, name)
    md = read_model_description(str(fmu))
    names = [v.name for v in md.modelVariables]
    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    unknowns = root.findall("ModelStructure/InitialUnknowns/Unknown")
    expected = {v.name for v in component.variables if v.causality in ("output", "calculatedParameter")}
    assert {names[int(u.get("index")) - 1] for u in unknowns} == expected
    for u in unknowns:
        unknown = names[int(u.get("index")) - 1]
        knowns = {names[int(i) - 1] for i in u.get("dependencies").split()}
        assert knowns == parameters | set(declared.get(unknown, ()))
    # FMI 3.0: by value reference
    md3 = read_model_description(str(fmu_path(fmu3_dir, name)))
    by_vr = {v.valueReference: v.name for v in md3.modelVariables}
    root3 = ET.fromstring(zipfile.ZipFile(fmu_path(fmu3_dir, name)).read("modelDescription.xml"))
    for u in root3.findall("ModelStructure/InitialUnknown"):
        unknown = by_vr[int(u.get("valueReference"))]
        assert {by_vr[int(i)] for i in u.get("dependencies").split()} == parameters | set(declared.get(unknown, ()))


@pytest.mark.parametrize("name, inputs", [("planner", {"x": 9.5, "y": 1.4}),
                                          ("is_positioning", {"x": 3.0, "y": -2.0, "theta": 0.7})])
def test_in_initialization_mode_the_outputs_follow_the_inputs_they_depend_on(fmu_dir, host, name, inputs):
    """A host may read the initial unknowns in initialization mode (FMI 2.0 section 3.2.3): they are what
    fmi2ExitInitializationMode will show for the inputs set so far."""
    component = COMPONENTS[name]
    s = host.instance(fmu_path(fmu_dir, name), "in initialization")
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    set_(s, **inputs)
    shown = get(s, *component.outputs)
    expected = component.block({**component.defaults(), **inputs}, 0.0).outputs()
    assert list(shown) == list(expected)
    moved = [o for o in component.block.initial_dependencies]
    assert all(a != b for a, b, o in zip(shown, component.block(component.defaults(), 0.0).outputs(),
                                         component.outputs) if o in moved)
    s.exitInitializationMode()
    assert list(get(s, *component.outputs)) == list(shown)
