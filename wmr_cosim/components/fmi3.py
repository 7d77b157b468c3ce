"""The FMI 3.0 glue shared by every component: pythonfmu3's slave over the same block as FMI 2.0.

A component's FMI 3.0 slave class is :func:`slave_class` of its declaration; everything but
what FMI 3.0 names or writes differently is :mod:`.fmu_slave`'s, shared with :mod:`.fmi2`.
Here:

* the table's Reals are ``Float64`` (with their SI units) and its Integers ``Int32`` (with
  their ranges ``min``..``max``), registered with pythonfmu3 with descriptions and start values
  (written with ``repr``: 17 significant digits, exact, where pythonfmu3 writes 16);
* the model description is completed: ``UnitDefinitions`` from :data:`~.interface.UNITS`,
  ``Output`` elements with empty ``dependencies`` (no output changes when an input is set:
  each is computed at ``fmi3DoStep``), ``InitialUnknown`` for the outputs and calculated
  parameters with their dependencies (:meth:`~.interface.Component.initial_unknowns`), and the capability flags of the build (pythonfmu3 0.3 writes one of its own
  for ``canHandleVariableCommunicationStepSize``; the builder passes the right one);
* the independent variable ``time`` (FMI 3.0 requires exactly one), after the declared
  variables: value references 0..n-1 are those of the FMI 2.0 FMU, ``time`` is n;
* a refused step (``StepRefused``, or an error of the model) is ``fmi3Error`` with its
  log line, and the instance stays usable: pythonfmu3 passes the status of
  :class:`~pythonfmu3.Fmi3StepResult` through;
* ``fmi3EnterInitializationMode``'s start time and stop time, which pythonfmu3 drops, reach
  the slave through the reserved Float64s :data:`~.fmu_slave.START_TIME_VR` and
  :data:`~.fmu_slave.STOP_TIME_VR` that the FMU's loader sets (without the loader the start
  time is 0 and there is no stop time).

pythonfmu3 finds the slave class in its entry module by a base named ``Fmi3Slave``
(``findClassName`` in PySlaveInstance.cpp): hence this class's name.  It imports that module
once per process and instantiates the class it found for every instance.
"""

from pythonfmu3 import DefaultExperiment, Float64, Int32, Unit
from pythonfmu3 import Fmi3Slave as _PythonFmu3Slave
from pythonfmu3 import Fmi3StepResult
from pythonfmu3.enums import Fmi3Causality, Fmi3Status, Fmi3Variability

from .fmu_slave import START_TIME_VR, STOP_TIME_VR, ComponentBehaviour, SlaveBehaviour
from .interface import UNITS, Variable

__all__ = ["Fmi3Slave", "slave_class", "START_TIME_VR"]

# FMI 3.0's independent variable, as the Reference FMUs declare it.
TIME = Variable("time", "independent", "continuous", "Real", None, "s", "Simulation time", None, None)
_STEP_DONE = Fmi3StepResult()
_STEP_REFUSED = Fmi3StepResult(status=Fmi3Status.error)


class Fmi3Slave(ComponentBehaviour, _PythonFmu3Slave):
    """The FMI 3.0 slave of a declared component (``COMPONENT``): its block behind pythonfmu3."""

    ERROR_STATUS = Fmi3Status.error
    TYPE_NAMES = {"Real": "Float64", "Integer": "Int32"}
    GET_STATE_CALL = "fmi3GetFMUState"
    SET_STATE_CALL = "fmi3SetFMUState"
    STEP_HAS_STATUS = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=cls.STOP_TIME, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3 sets these on the instance, to None: the declaration's values.
        cls = type(self)
        self.author, self.license, self.version = cls.author, cls.license, cls.version
        self.description = cls.description
        self.default_experiment = cls._DEFAULT_EXPERIMENT
        self.time = 0.0
        self._specs[TIME.name] = TIME
        self.register_spec(TIME, None)
        used = sorted({s.unit for s in self.VARIABLES + (TIME,) if s.unit is not None})
        self.register_units([Unit(name, **UNITS[name]) for name in used])

    def register_spec(self, spec, getter):
        kind = Float64 if spec.type == "Real" else Int32
        extra = {"unit": spec.unit} if spec.type == "Real" and spec.unit is not None else {}
        self.register_variable(
            kind(spec.name, causality=Fmi3Causality[spec.causality], variability=Fmi3Variability[spec.variability],
                 description=spec.description, getter=getter, **extra),
            nested=False,
        )

    # pythonfmu3's names of the get/set calls
    get_float64 = SlaveBehaviour.get_reals
    get_int32 = SlaveBehaviour.get_integers
    set_int32 = SlaveBehaviour.set_integers

    def set_float64(self, vrs, values):
        if vrs == [START_TIME_VR]:  # from the loader, before fmi3EnterInitializationMode
            self.start_time = float(values[0])
            return
        if vrs == [STOP_TIME_VR]:  # the same, when the host gives a stop time (Block.expect)
            self.stop_time = float(values[0])
            return
        self.set_reals(vrs, values)

    def exit_initialization_mode(self):
        self.time = self.start_time
        super().exit_initialization_mode()

    def do_step(self, current_time, step_size):
        if super().do_step(current_time, step_size):
            self.time = current_time + step_size
            return _STEP_DONE
        return _STEP_REFUSED

    # The FMU state holds the time too: after fmi3SetFMUState ``time`` is that of the state.
    def core_state(self):
        return self.time, super().core_state()

    def restore_core_state(self, state):
        self.time, core = state
        super().restore_core_state(core)

    def to_xml(self, model_options=None):
        """pythonfmu3's model description, completed (see the module docstring)."""
        root = super().to_xml(model_options or {})
        by_name = {}
        for element in root.find("ModelVariables"):
            spec = self._specs[element.get("name")]
            by_name[spec.name] = element
            if element.get("start") is not None:
                vr = int(element.get("valueReference"))
                start = repr(float(self.get_reals([vr])[0])) if spec.type == "Real" else str(self.get_integers([vr])[0])
                element.set("start", start)
            if spec.min is not None:
                element.set("min", str(spec.min))
                element.set("max", str(spec.max))
        structure = root.find("ModelStructure")
        for node in structure.findall("Output"):
            node.set("dependencies", "")
        vr = {name: element.get("valueReference") for name, element in by_name.items()}
        name_of = {r: name for name, r in vr.items()}
        initial = self.COMPONENT.initial_unknowns()
        for node in structure.findall("InitialUnknown"):
            known = initial[name_of[node.get("valueReference")]]
            node.set("dependencies", " ".join(sorted((vr[k] for k in known), key=int)))
        return root


def slave_class(component):
    """The FMI 3.0 slave class of ``component``, as the FMU's entry module defines it."""
    return type(component.slave_class_name, (Fmi3Slave,), {"COMPONENT": component, "__module__": __name__})
