"""The FMI 2.0 glue shared by every component: pythonfmu's slave plus what an FMU of this project needs.

A component's slave class is :func:`slave_class` of its declaration
(:class:`~.interface.Component`): :class:`ComponentSlave` makes the component's block from
the parameters at the end of initialization and steps it.  What FMI 2.0 and FMI 3.0 share
(accessors, refusals, the FMU state) is :mod:`.fmu_slave`'s; the FMI 2.0 base class here:

* registers the variables from the table with pythonfmu's Real and Integer, with
  descriptions and start values;
* completes the model description pythonfmu writes: ``UnitDefinitions``, ``Outputs``
  with their (empty) direct dependencies and ``InitialUnknowns`` with theirs
  (:meth:`~.interface.Component.initial_unknowns`: no host sees an algebraic loop), so that
  ``fmpy.validate_fmu`` reports no problem.

The class keeps pythonfmu's name ``Fmi2Slave`` on purpose: pythonfmu's library finds the
slave class among the classes of the slave module by a base named ``Fmi2Slave``.

All state lives on the instance: one process may hold several instances of one FMU.
pythonfmu imports the slave module once per process and runs its text again at every
instantiation; the builder makes that text a bare import of the slave class, so the class
is made once (``wmr_cosim.components.build._entry_module`` says why), and the slave undoes
the two traces pythonfmu's instantiation leaves in the process (:meth:`hold_namespace`,
the copy of the resources folder in ``sys.path``).
"""

import xml.etree.ElementTree as ET

from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu import Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from .fmu_slave import LOADER_MANIFEST, REFUSAL_VR, ComponentBehaviour, FmuState, SlaveBehaviour
from .interface import COMMUNICATION_STEP_TOLERANCE, UNITS, StepRefused

__all__ = ["Fmi2Slave", "ComponentSlave", "slave_class", "StepRefused", "COMMUNICATION_STEP_TOLERANCE",
           "REFUSAL_VR", "LOADER_MANIFEST", "FmuState"]

_TYPES = {"Real": Real, "Integer": Integer}

# One reference to the slave module's globals per instantiation, in place of the one pythonfmu
# releases without having taken it (see Fmi2Slave.hold_namespace).
_HELD_NAMESPACES = []


class Fmi2Slave(SlaveBehaviour, _PythonFmuSlave):
    """Base of the project's FMI 2.0 slaves (see the module docstring)."""

    ERROR_STATUS = Fmi2Status.error
    GET_STATE_CALL = "fmi2GetFMUstate"
    SET_STATE_CALL = "fmi2SetFMUstate"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.default_experiment = DefaultExperiment(start_time=0.0, stop_time=cls.STOP_TIME, step_size=0.1)

    def register_spec(self, spec, getter):
        self.register_variable(
            _TYPES[spec.type](
                spec.name,
                causality=Fmi2Causality[spec.causality],
                variability=Fmi2Variability[spec.variability],
                description=spec.description,
                getter=getter,
            ),
            nested=False,
        )

    @staticmethod
    def hold_namespace(namespace):
        """Keep a reference to the slave module's globals; the slave module calls this as it runs.

        pythonfmu 0.7 (``findClass`` in PySlaveInstance.cpp) releases one reference to them at
        every ``fmi2Instantiate`` that it never took; without this one the module's globals would
        be freed after a few instances while the module still uses them.  Costs 8 bytes per
        instance.
        """
        _HELD_NAMESPACES.append(namespace)

    # pythonfmu 0.7's names of the get/set calls
    get_real = SlaveBehaviour.get_reals
    set_real = SlaveBehaviour.set_reals
    get_integer = SlaveBehaviour.get_integers
    set_integer = SlaveBehaviour.set_integers

    def to_xml(self, model_options=None):
        """pythonfmu's model description, completed with units and the ModelStructure."""
        root = super().to_xml(model_options or {})
        variables = root.find("ModelVariables")
        index = {}
        for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
            spec = self._specs[sv.get("name")]
            index[spec.name] = i
            typed = sv.find(spec.type)
            if spec.unit is not None:
                typed.set("unit", spec.unit)
            if spec.min is not None:
                typed.set("min", str(spec.min))
                typed.set("max", str(spec.max))
        # UnitDefinitions come right after CoSimulation (FMI 2.0 element order).
        used = sorted({s.unit for s in self.VARIABLES if s.unit is not None})
        if used:
            units = ET.Element("UnitDefinitions")
            for name in used:
                unit = ET.SubElement(units, "Unit", {"name": name})
                ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()})
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, units)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = [index[s.name] for s in self.VARIABLES if s.causality == "output"]
        if outputs:
            node = ET.SubElement(structure, "Outputs")
            for i in outputs:
                # No output changes when an input is set: each is computed at doStep.
                ET.SubElement(node, "Unknown", {"index": str(i), "dependencies": ""})
        initial = self.COMPONENT.initial_unknowns()
        if initial:
            node = ET.SubElement(structure, "InitialUnknowns")
            for name in sorted(initial, key=index.get):
                known = " ".join(str(i) for i in sorted(index[k] for k in initial[name]))
                ET.SubElement(node, "Unknown", {"index": str(index[name]), "dependencies": known})
        return root



class ComponentSlave(ComponentBehaviour, Fmi2Slave):
    """The FMI 2.0 slave of a declared component: its block behind pythonfmu 0.7."""


def slave_class(component):
    """The slave class of ``component``, as the FMU's slave module defines it."""
    return type(component.slave_class_name, (ComponentSlave,), {"COMPONENT": component, "__module__": __name__})
