"""The FMI 2.0 glue shared by every component: pythonfmu's slave plus what an FMU of this project needs.

A component's slave module declares ``class WmrX(Fmi2Slave):`` with its interface
table (``VARIABLES``) and two methods, ``initialize()`` (parameters -> core objects)
and ``step(t, dt)``.  The base class here:

* registers the variables from the table, with descriptions, SI units, Integer ranges
  and start values;
* completes the model description pythonfmu writes: ``UnitDefinitions``, ``Outputs``
  with their (empty) direct dependencies and ``InitialUnknowns``, so that
  ``fmpy.validate_fmu`` reports no problem;
* serves ``fmi2Get/SetReal/Integer`` through accessors prepared once per list of value
  references (one attribute fetch per call, no per-variable dispatch);
* refuses what FMI forbids: setting an output, a calculated parameter, or a parameter
  after initialization, and non-finite inputs at ``doStep``;
* reports every failure through the FMI logger first: pythonfmu turns an exception
  into the bare status ``fmi2Fatal``, so the reason would otherwise be lost.

The class keeps pythonfmu's name ``Fmi2Slave`` on purpose: pythonfmu's loader finds a
slave class by the literal text ``class <Name>(Fmi2Slave):`` in the slave module.

All state lives on the instance: one process may hold several instances of one FMU,
and pythonfmu reloads the slave module at every instantiation.
"""

import math
import operator
import xml.etree.ElementTree as ET

from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu import Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from .interface import UNITS

__all__ = ["Fmi2Slave", "StepRefused", "COMMUNICATION_STEP_TOLERANCE"]

# Relative tolerance when comparing a communication step with a sampling period.
COMMUNICATION_STEP_TOLERANCE = 1e-9

_TYPES = {"Real": Real, "Integer": Integer}


class StepRefused(Exception):
    """doStep cannot be done as asked; nothing changed (reported as fmi2Discard)."""


class Fmi2Slave(_PythonFmuSlave):
    """Base of the project's FMU slaves (see the module docstring)."""

    MODEL_NAME = None
    VARIABLES = ()
    author = "wmr-cosim"
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1200.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = self.MODEL_NAME
        self.start_time = 0.0
        self.initialized = False
        self._specs = {}
        self._get_real = {}
        self._set_real = {}
        inputs = []
        for spec in self.VARIABLES:
            self._specs[spec.name] = spec
            if spec.causality == "calculatedParameter":
                getter = self._calculated_getter(spec.name)
            else:
                setattr(self, spec.name, spec.start if spec.start is not None else 0.0)
                getter = None
                if spec.causality == "input" and spec.type == "Real":
                    inputs.append(spec.name)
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
        self._input_names = tuple(inputs)
        if len(inputs) > 1:
            self._input_values = operator.attrgetter(*inputs)
        elif inputs:
            name = inputs[0]
            self._input_values = lambda slave: (getattr(slave, name),)
        else:
            self._input_values = lambda slave: ()
        self.parameters_changed()

    # -- to be provided by each component -------------------------------------------

    def initialize(self):
        """Build the core objects from the parameters (validates them); set initial outputs."""
        raise NotImplementedError

    def step(self, current_time, step_size):
        """Advance from ``current_time`` by ``step_size`` using the current inputs."""
        raise NotImplementedError

    def calculated_parameters(self):
        """Values of the calculated parameters from the current parameters (dict)."""
        return {}

    def parameters_changed(self):
        """Called after parameters are set before initialization (e.g. to show initial outputs)."""

    # -- helpers for components -------------------------------------------------------

    def parameter_values(self):
        """The current parameter values as a dict name -> value."""
        return {s.name: getattr(self, s.name) for s in self.VARIABLES if s.causality == "parameter"}

    def sampling_period(self, h):
        """Note the sampling period ``h`` (s) of a sampled component, at initialization."""
        self.h = h
        self.one_sample_tolerance = COMMUNICATION_STEP_TOLERANCE * h

    def samples_in_step(self, step_size, h):
        """N for a communication step of N h (N a whole number >= 1); any other step is refused.

        A sampled component given N h takes N samples with its inputs held over the
        step (docs/cosimulation.md): it is a sampled controller behind a zero-order hold
        at the communication step.
        """
        n = round(step_size / h) if step_size > 0.0 and math.isfinite(step_size) else 0
        if n >= 1 and abs(step_size - n * h) <= COMMUNICATION_STEP_TOLERANCE * step_size:
            return n
        below = math.floor(step_size / h) if n else 0
        nearest = f"{below * h:g} s or {(below + 1) * h:g} s" if below >= 1 else f"{h:g} s"
        raise StepRefused(
            f"communication step {step_size:g} s is not a whole multiple of the sampling period h = {h:g} s: "
            f"this component samples at h and accepts N h (N = 1, 2, ...); the nearest allowed steps are {nearest}"
        )

    # -- FMI calls ----------------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self.initialize()
        except Exception as e:
            self._report(e)
            raise
        self.initialized = True
        self._get_real.clear()
        self._set_real.clear()  # parameters become read-only

    def do_step(self, current_time, step_size):
        try:
            # A sum is finite when every term is (the sum of large finite terms may overflow: look closer).
            if not math.isfinite(sum(self._input_values(self))):
                bad = [n for n in self._input_names if not math.isfinite(getattr(self, n))]
                if bad:
                    raise StepRefused(
                        f"input {bad[0]} = {getattr(self, bad[0])!r} at t = {current_time:g} s is not finite"
                    )
            self.step(current_time, step_size)
        except StepRefused as e:
            self._report(e)
            return False
        except Exception as e:
            self._report(e)
            raise
        return True

    # One cache per call kind, keyed by the value references: one lookup per FMI call.

    def get_real(self, vrs):
        key = tuple(vrs)
        accessor = self._get_real.get(key)
        if accessor is None:
            accessor = self._get_real[key] = self._make_accessor("get", "Real", key)
        return accessor()

    def set_real(self, vrs, values):
        key = tuple(vrs)
        accessor = self._set_real.get(key)
        if accessor is None:
            accessor = self._set_real[key] = self._make_accessor("set", "Real", key)
        accessor(values)

    def get_integer(self, vrs):
        return self._make_accessor("get", "Integer", tuple(vrs))()

    def set_integer(self, vrs, values):
        self._make_accessor("set", "Integer", tuple(vrs))(values)

    # -- internals ----------------------------------------------------------------------

    def _report(self, error):
        text = str(error) or type(error).__name__
        self.log(text, Fmi2Status.error)

    def _calculated_getter(self, name):
        def getter():
            try:
                return float(self.calculated_parameters()[name])
            except Exception:  # parameters not (yet) valid: nothing to show
                return math.nan

        return getter

    def _make_accessor(self, kind, type_name, vrs):
        try:
            return self._build_accessor(kind, type_name, vrs)
        except Exception as e:
            self._report(e)
            raise

    def _build_accessor(self, kind, type_name, vrs):
        specs = []
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                raise ValueError(f"no variable has valueReference {vr}")
            spec = self._specs[var.name]
            if spec.type != type_name:
                raise TypeError(f"variable {spec.name} (valueReference {vr}) is {spec.type}, not {type_name}")
            specs.append((spec, var))
        if kind == "get":
            if any(s.causality == "calculatedParameter" for s, _ in specs):
                getters = [v.getter for _, v in specs]
                return lambda: [g() for g in getters]
            names = [s.name for s, _ in specs]
            if len(names) == 1:
                fetch_one = operator.attrgetter(names[0])
                return lambda: [fetch_one(self)]
            fetch = operator.attrgetter(*names)
            return lambda: list(fetch(self))
        for spec, _ in specs:
            if spec.causality in ("output", "calculatedParameter"):
                raise ValueError(f"{spec.name} is a {spec.causality}: it cannot be set")
            if spec.causality == "parameter" and self.initialized:
                raise ValueError(f"parameter {spec.name} is fixed: it cannot change after initialization")
        names = tuple(s.name for s, _ in specs)
        state = self.__dict__
        if all(s.causality == "input" for s, _ in specs):
            return lambda values: state.update(zip(names, values))

        def set_parameters(values):
            state.update(zip(names, values))
            self.parameters_changed()

        return set_parameters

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
        initial = sorted(
            index[s.name] for s in self.VARIABLES if s.causality in ("output", "calculatedParameter")
        )
        if initial:
            node = ET.SubElement(structure, "InitialUnknowns")
            for i in initial:
                ET.SubElement(node, "Unknown", {"index": str(i)})
        return root

