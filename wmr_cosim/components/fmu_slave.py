"""What every FMU slave of this project does, in FMI 2.0 (:mod:`.fmi2`) and FMI 3.0 (:mod:`.fmi3`) alike.

:class:`ComponentBehaviour` makes a component's block from the parameters at the end of
initialization and steps it; each FMI version's module puts it in front of its pythonfmu
base class (pythonfmu 0.7 for FMI 2.0, pythonfmu3 for FMI 3.0) and adds only what differs:
the library's variable classes, the names of the get/set calls, the model description.
What both share, here:

* the variables of the declaration, with their start values, registered once per instance;
* ``Get/Set`` of Reals (Float64) and Integers (Int32) through accessors prepared once per
  list of value references (one attribute fetch per call, no per-variable dispatch);
* refusing what FMI forbids: setting an output, a calculated parameter, or a parameter
  after initialization, and non-finite inputs at ``doStep``;
* reporting every failure through the FMI logger first: pythonfmu turns an exception
  into the bare status Fatal, so the reason would otherwise be lost;
* refusing without raising where the FMU's loader (:mod:`.loader`) stands in front of
  pythonfmu: a step it cannot take (``StepRefused``, or an error of the model such
  as the planner's diverged outer loop) returns False, which the loader reports as an
  error status; parameters refused at ``ExitInitializationMode`` leave the
  instance in initialization mode, and the loader learns of it by reading the
  reserved Integer :data:`REFUSAL_VR`.  Only a fault of the code itself is fatal.
* the FMU state (``Get/Set/Serialize/DeSerializeFMUstate``): every variable,
  whether initialized, and the core objects' memory, serialized as checked JSON.

All state lives on the instance: one process may hold several instances of one FMU.
No FMI library is imported here; the module travels inside every FMU.
"""

import functools
import hashlib
import json
import math
import operator
import os
import sys

from ..core.errors import WmrError
from .interface import StepRefused

__all__ = ["SlaveBehaviour", "ComponentBehaviour", "FmuState", "REFUSAL_VR", "START_TIME_VR", "STOP_TIME_VR",
           "LOADER_MANIFEST"]

# Read by the loader after a call the slave may refuse: bit 0 the call was refused (and
# logged), bit 1 the instance is initialized.  Outside every FMU's value references.
REFUSAL_VR = 2**31 - 1
# Set by the FMI 3.0 loader before fmi3EnterInitializationMode: the start time and (when the
# host gives one) the stop time, which pythonfmu3 does not pass on to the slave.  Outside every
# FMU's value references.
START_TIME_VR = 2**31 - 2
STOP_TIME_VR = 2**31 - 3
# Present in the resources of an FMU whose binary is the loader.
LOADER_MANIFEST = "wmr_cosim_loader.json"


class SlaveBehaviour:
    """Base of the project's FMU slaves, put in front of a pythonfmu base class (see the module docstring).

    The FMI version's class sets :attr:`ERROR_STATUS` (its library's error status, for the
    log), :attr:`TYPE_NAMES` (how its messages name the table's types), the names of its
    state calls, and defines :meth:`register_spec`.
    """

    MODEL_NAME = None
    VARIABLES = ()
    author = "wmr-cosim"
    license = "MIT"
    version = "0.1.0"
    STOP_TIME = 1200.0  # of the FMU's DefaultExperiment: what a host runs the FMU alone for
    ERROR_STATUS = None
    TYPE_NAMES = {"Real": "Real", "Integer": "Integer"}
    GET_STATE_CALL = "GetFMUstate"
    # True where the library passes a refused step on as an error status by itself (pythonfmu3;
    # pythonfmu 0.7 makes it fmi2Discard, which only the loader turns into fmi2Error).
    STEP_HAS_STATUS = False
    SET_STATE_CALL = "SetFMUstate"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = self.MODEL_NAME
        self.start_time = 0.0
        self.initialized = False
        self.refused = False  # the last call the loader asks about was refused (and logged why)
        # Behind the loader a refusal is answered through REFUSAL_VR; without it only an
        # exception stops the host (as a fatal status).
        self._behind_loader = bool(self.resources) and os.path.exists(os.path.join(self.resources, LOADER_MANIFEST))
        # pythonfmu puts the resources folder in front of sys.path at every instantiation: keep one.
        if self.resources and sys.path[:1] == [self.resources] and self.resources in sys.path[1:]:
            del sys.path[0]
        self._specs = {}
        self._forget_accessors()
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
            self.register_spec(spec, getter)
        self.read_inputs(inputs)
        self.parameters_changed()

    def read_inputs(self, names):
        """Step with the Real inputs ``names`` (in that order): each doStep checks and passes only them."""
        self._input_names = tuple(names)
        if len(names) > 1:
            self._input_values = operator.attrgetter(*names)
        elif names:
            name = names[0]
            self._input_values = lambda slave: (getattr(slave, name),)
        else:
            self._input_values = lambda slave: ()

    def register_spec(self, spec, getter):
        """Register the declared variable ``spec`` with the library (``getter``: None, or the calculated value's)."""
        raise NotImplementedError

    # -- to be provided by each component -------------------------------------------

    def initialize(self):
        """Build the core objects from the parameters (validates them); set initial outputs."""
        raise NotImplementedError

    def do_step(self, current_time, step_size):
        """Advance from ``current_time`` by ``step_size`` with the inputs read: True, or False for a refused
        step (:meth:`_refuse_non_finite` and :meth:`_step_failed` are what every component's uses)."""
        raise NotImplementedError

    def calculated_parameters(self):
        """Values of the calculated parameters from the current parameters (dict)."""
        return {}

    def parameters_changed(self):
        """Called after parameters are set before initialization (e.g. to show initial outputs)."""

    # Inputs whose values before the end of initialization show in outputs (a component's initial dependencies)
    _INITIAL_INPUTS = frozenset()

    # -- helpers for components -------------------------------------------------------

    def parameter_values(self):
        """The current parameter values as a dict name -> value."""
        return {s.name: getattr(self, s.name) for s in self.VARIABLES if s.causality == "parameter"}

    # -- FMI calls ----------------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)
        self.stop_time = None if stop_time is None else float(stop_time)

    def exit_initialization_mode(self):
        self.refused = False
        try:
            self.initialize()
        except Exception as e:
            self._report(e)
            if not self._behind_loader:
                raise
            self.refused = True  # an error status; still in initialization mode
            return
        self.initialized = True
        self._forget_accessors()  # parameters become read-only

    def _refuse_non_finite(self, current_time):
        bad = [n for n in self._input_names if not math.isfinite(getattr(self, n))]
        if bad:
            raise StepRefused(f"input {bad[0]} = {getattr(self, bad[0])!r} at t = {current_time:g} s is not finite")

    def _step_failed(self, error):
        """A step that raised ``error``: logged; False (an error status) where the instance stays usable."""
        self._report(error)
        if isinstance(error, StepRefused) or (isinstance(error, WmrError)
                                              and (self._behind_loader or self.STEP_HAS_STATUS)):
            return False
        raise error

    # One cache per call kind, keyed by the value references.  These two run for every element at
    # every macro step, with the same list of value references each time: the last list and its
    # accessor are kept beside the cache and tried first (a list comparison, no tuple made and
    # hashed); the accessor of outputs is the bare attrgetter, that of inputs an assigner.

    def get_reals(self, vrs):
        if vrs == self._last_get[0]:
            return list(self._last_get[1](self))
        key = tuple(vrs)
        accessor = self._get_real.get(key)
        if accessor is None:
            accessor = self._get_real[key] = self._make_accessor("get", "Real", key)
        self._last_get = (list(vrs), accessor)
        return list(accessor(self))

    def set_reals(self, vrs, values):
        if vrs == self._last_set[0]:
            self._last_set[1](values)
            return
        key = tuple(vrs)
        accessor = self._set_real.get(key)
        if accessor is None:
            accessor = self._set_real[key] = self._make_accessor("set", "Real", key)
        if type(accessor) is functools.partial:  # inputs only (an assigner): valid in every mode
            self._last_set = (list(vrs), accessor)
        accessor(values)

    def _forget_accessors(self):
        """Drop the accessors made so far (what may be set changes with initialization)."""
        self._get_real, self._set_real = {}, {}
        self._last_get = self._last_set = (None, None)

    def get_integers(self, vrs):
        if vrs == [REFUSAL_VR]:
            code = (1 if self.refused else 0) | (2 if self.initialized else 0)
            self.refused = False
            return [code]
        return list(self._make_accessor("get", "Integer", tuple(vrs))(self))

    def set_integers(self, vrs, values):
        self._make_accessor("set", "Integer", tuple(vrs))(values)

    # -- internals ----------------------------------------------------------------------

    def _report(self, error):
        text = str(error) or type(error).__name__
        self.log(text, self.ERROR_STATUS)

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
        if not vrs:  # a get or set of no variables (nvr = 0): FMI allows it, and it does nothing
            return (lambda slave: ()) if kind == "get" else (lambda values: None)
        specs = []
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                raise ValueError(f"no variable has valueReference {vr}")
            spec = self._specs[var.name]
            if spec.type != type_name:
                raise TypeError(f"variable {spec.name} (valueReference {vr}) is {self.TYPE_NAMES[spec.type]}, "
                                f"not {self.TYPE_NAMES[type_name]}")
            specs.append((spec, var))
        # A getter: slave -> the values (a sequence); a setter: values -> None.
        if kind == "get":
            if any(s.causality == "calculatedParameter" for s, _ in specs):
                getters = [v.getter for _, v in specs]
                return lambda slave: [g() for g in getters]
            names = [s.name for s, _ in specs]
            if len(names) == 1:
                fetch_one = operator.attrgetter(names[0])
                return lambda slave: (fetch_one(slave),)
            return operator.attrgetter(*names)
        for spec, _ in specs:
            if spec.causality not in ("input", "parameter"):
                raise ValueError(f"{spec.name} is a {spec.causality}: it cannot be set")
            if spec.causality == "parameter" and self.initialized:
                raise ValueError(f"parameter {spec.name} is fixed: it cannot change after initialization")
        names = tuple(s.name for s, _ in specs)
        if all(s.causality == "input" for s, _ in specs):
            assign = functools.partial(assigner(names), self.__dict__)
            if self.initialized or not self._INITIAL_INPUTS.intersection(names):
                return assign

            def set_initial_inputs(values):  # before the end of initialization: the outputs they show follow
                assign(values)
                self.parameters_changed()

            return set_initial_inputs

        def set_parameters(values):
            self.__dict__.update(zip(names, values))
            self.parameters_changed()

        return set_parameters

    # -- FMU state: Get/Set/Free/Serialize/DeSerializeFMUstate ----------------------------
    #
    # pythonfmu (0.7 and pythonfmu3) calls the four methods below.  A Python exception in any of them is
    # fatal, and pythonfmu then releases the instance's Python objects; so none of them
    # raises for a bad state or bad bytes.  A state that cannot be set is refused with a
    # log line, ``refused`` is set for the call, and the instance stays exactly as
    # it was.  A state holds every
    # variable value, whether the instance is initialized, the start time and the core
    # objects' memory (:meth:`core_state`); the core objects themselves are rebuilt from the
    # state's parameters when the instance does not already hold them.

    def core_state(self):
        """What the core objects' next step depends on beyond the parameters, as immutable plain data."""
        return None

    def restore_core_state(self, state):
        """Put back what :meth:`core_state` returned, into core objects built from the same parameters."""

    def _get_fmu_state(self):
        layout = _state_layout(type(self))
        try:
            core = self.core_state() if self.initialized else None
            return FmuState(self.MODEL_NAME, layout.names, layout.values(self), self.initialized, self.start_time,
                            core)
        except Exception as e:  # a bug: report it when the state is used, never lose the instance here
            self._report(f"{self.GET_STATE_CALL}: the state could not be taken: {e}")
            return FmuState.refusal(f"it could not be taken: {e}")

    def _set_fmu_state(self, state):
        self.refused = False
        problem = self._state_problem(state)
        if problem is None:
            backup = self._get_fmu_state()
            try:
                self._restore_state(state)
            except Exception as e:
                self._restore_state(backup)
                problem = f"it does not fit: {e}"
        if problem is None:
            return True
        self.refused = True
        self._report(f"{self.SET_STATE_CALL}: state refused, the instance is unchanged: {problem}")
        return False

    @staticmethod
    def _fmu_state_to_bytes(state):
        try:
            data = state.to_bytes() if type(state).__name__ == "FmuState" else None
        except Exception:
            data = None
        if not isinstance(data, bytes):
            data = FmuState.refusal(f"a {type(state).__name__} is not the state of a wmr-cosim FMU").to_bytes()
        return data

    @staticmethod
    def _fmu_state_from_bytes(data):
        # No instance to log to here: bytes that hold no state give a state that says why,
        # and setting it refuses it with that reason.
        return FmuState.from_bytes(data)

    def _state_problem(self, state):
        """Why ``state`` cannot be set on this instance, or None."""
        model = getattr(state, "model", None)
        if not isinstance(state, FmuState):
            if isinstance(model, str):  # the state of another FMU of this project
                return f"it is a state of {model}, not of {self.MODEL_NAME}"
            return f"a {type(state).__name__} is not a state of {self.MODEL_NAME}"
        if state.problem is not None:
            return state.problem
        if model != self.MODEL_NAME:
            return f"it is a state of {model}, not of {self.MODEL_NAME}"
        layout = _state_layout(type(self))
        if state.names != layout.names:
            return f"it was saved by another version of {self.MODEL_NAME}: the variables differ"
        for name, value in zip(state.names, state.values):
            if name in layout.integers:
                fits = type(value) is int and _INT_MIN <= value <= _INT_MAX  # Integer (Int32) is 32 bits
            else:
                fits = type(value) is float or (type(value) is int and abs(value) <= _EXACT_INT)
            if not fits:
                kind = "Integer" if name in layout.integers else "Real"
                return f"{name} = {value!r} is not a value of the {kind} variable {name}"
        return None

    def _restore_state(self, state):
        layout = _state_layout(type(self))
        n = layout.n_parameters
        values = state.values
        if state.initialized:
            held, saved = layout.values(self)[:n], values[:n]
            # The core objects are kept when they were built from exactly these parameters
            # (the same objects when the state came from this instance; else equal, and
            # equal in repr, which tells -0.0 from 0.0).
            rebuild = not (self.initialized and held == saved
                           and (all(map(operator.is_, held, saved)) or repr(held) == repr(saved)))
        attributes = self.__dict__
        attributes.update(zip(layout.names, values))
        self.start_time = state.start_time
        if state.initialized:
            if rebuild:
                self.initialize()
                attributes.update(zip(layout.names, values))  # over the initial outputs initialize() shows
            self.restore_core_state(state.core)
        if state.initialized != self.initialized:
            self._forget_accessors()  # parameters writable again, or no longer
        self.initialized = state.initialized


class ComponentBehaviour(SlaveBehaviour):
    """The slave of a declared component (``COMPONENT``, a :class:`~.interface.Component`): its block behind FMI."""

    COMPONENT = None

    def __init_subclass__(cls, **kwargs):
        component = cls.COMPONENT
        if component is None:  # a base of the slave classes, not a component's
            super().__init_subclass__(**kwargs)
            return
        cls.MODEL_NAME = component.model_name
        cls.VARIABLES = component.variables
        cls.STOP_TIME = component.stop_time
        cls.description = component.description
        cls._OUTPUTS = component.outputs
        cls._SETTABLE = tuple(v.name for v in component.variables if v.causality in ("parameter", "input"))
        cls._INITIAL_INPUTS = frozenset(i for inputs in component.block.initial_dependencies.values() for i in inputs)
        super().__init_subclass__(**kwargs)

    def parameters_changed(self):
        """Before the end of initialization the outputs are those of the block the values set so far make
        (FMI's InitialUnknowns, which a host may read in initialization mode), where they make one; else the
        block's preview of them."""
        values = {name: getattr(self, name) for name in self._SETTABLE}
        try:
            outputs = zip(self._OUTPUTS, self.COMPONENT.block(values, self.start_time).outputs())
        except Exception:  # values not (yet) valid: fmi2ExitInitializationMode says why
            outputs = self.COMPONENT.block.preview(self.parameter_values()).items()
        self.__dict__.update(outputs)

    def calculated_parameters(self):
        return self.COMPONENT.block.calculated(self.parameter_values())

    def initialize(self):
        values = {name: getattr(self, name) for name in self._SETTABLE}
        block = self.COMPONENT.block
        self.block = block(values, self.start_time)
        stop_time = getattr(self, "stop_time", None)
        if stop_time is not None and math.isfinite(stop_time) and stop_time > self.start_time:
            self.block.expect(self.start_time, stop_time)
        unused = set(block.unused_inputs(values))  # a suffix of the inputs (Block.unused_inputs)
        self.read_inputs([name for name in self.COMPONENT.inputs if name not in unused])
        self.__dict__.update(zip(self._OUTPUTS, self.block.outputs()))
        # What Block.step calls for a step of exactly h (a sampled block) or any step (a continuous
        # one), called here without it: do_step runs for every element at every macro step.
        self._h = self.block.sampling_period
        self._sample = self.block.sample
        self._advance = self.block.advance if self._h is None else self.block.step
        self._show_outputs = functools.partial(assigner(self._OUTPUTS), self.__dict__)

    def do_step(self, current_time, step_size):
        try:
            inputs = self._input_values(self)
            # A sum is finite when every term is (the sum of large finite terms may overflow: look closer).
            if not math.isfinite(sum(inputs)):
                self._refuse_non_finite(current_time)
            if step_size == self._h:
                outputs = self._sample(current_time, inputs)
            else:
                outputs = self._advance(current_time, step_size, inputs)
            self._show_outputs(outputs)
        except Exception as e:
            return self._step_failed(e)
        return True

    def core_state(self):
        return self.block.get_state()

    def restore_core_state(self, state):
        self.block.set_state(state)



_ASSIGNERS = {}


def assigner(names):
    """``assign(d, values)``: ``d[names[0]], d[names[1]], ... = values`` as one statement.

    The slaves set their inputs and outputs with it, for every element at every macro step:
    ``d.update(zip(names, values))`` takes five times as long.  ``values`` must have exactly
    ``len(names)`` items.  Made once per tuple of names (the way namedtuple makes its methods).
    """
    assign = _ASSIGNERS.get(names)
    if assign is None:
        if not names:
            def assign(d, values):
                pass
        else:
            namespace = {}
            exec(f"def assign(d, values):\n    {''.join(f'd[{n!r}], ' for n in names)}= values\n", namespace)
            assign = namespace["assign"]
        _ASSIGNERS[names] = assign
    return assign


class _StateLayout:
    """The variables a state holds, parameters first, and how to read them from an instance."""

    def __init__(self, variables):
        names = [s.name for s in variables if s.causality == "parameter"]
        self.n_parameters = len(names)
        names += [s.name for s in variables if s.causality not in ("parameter", "calculatedParameter")]
        self.names = tuple(names)
        self.integers = frozenset(s.name for s in variables if s.type == "Integer")
        fetch = operator.attrgetter(*names)
        self.values = fetch if len(names) > 1 else (lambda slave: (fetch(slave),))


def _state_layout(cls):
    layout = cls.__dict__.get("_STATE_LAYOUT")
    if layout is None:
        layout = _StateLayout(cls.VARIABLES)
        cls._STATE_LAYOUT = layout  # per class: pythonfmu makes a new class per instance
    return layout


STATE_HEADER = b"wmr-cosim FMU state 1\n"  # then the SHA-256 of the payload in hex, a newline, JSON
_STATE_KEYS = {"model", "variables", "values", "initialized", "start_time", "core"}
_MAX_DEPTH = 8
_INT_MIN, _INT_MAX = -(2**31), 2**31 - 1
_EXACT_INT = 2**53  # an int a Real variable may hold: a float holds it exactly


class FmuState:
    """One instance's state (fmi2FMUstate, fmi3FMUState), or, with ``problem`` set, why there is none.

    Immutable once made, and holding only immutable plain data, so that it stays
    independent of the instance's later steps and can be set any number of times.
    Serialized as JSON (which writes floats with ``repr``: they round-trip exactly)
    behind a header and a checksum; reading bytes builds nothing but numbers, strings,
    tuples and None.
    """

    __slots__ = ("model", "names", "values", "initialized", "start_time", "core", "problem", "_bytes")

    def __init__(self, model, names, values, initialized, start_time, core, problem=None):
        self.model = model
        self.names = names
        self.values = values
        self.initialized = initialized
        self.start_time = start_time
        self.core = core
        self.problem = problem
        self._bytes = None

    @classmethod
    def refusal(cls, problem):
        return cls(None, (), (), False, 0.0, None, problem)

    def to_bytes(self):
        if self._bytes is None:  # pythonfmu asks twice: for the size, then for the bytes
            if self.problem is not None:
                content = {"problem": self.problem}
            else:
                content = {"model": self.model, "variables": self.names, "values": self.values,
                           "initialized": self.initialized, "start_time": self.start_time, "core": self.core}
            payload = json.dumps(content, separators=(",", ":")).encode()
            self._bytes = STATE_HEADER + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload
        return self._bytes

    @classmethod
    def from_bytes(cls, data):
        """The state in ``data``; never raises (a refusal says what is wrong)."""
        try:
            return cls._parse(bytes(data))
        except Exception as e:
            return cls.refusal(f"the serialized state is not readable ({len(data)} bytes): {e}")

    @classmethod
    def _parse(cls, data):
        start = len(STATE_HEADER)
        if not data.startswith(STATE_HEADER):
            raise ValueError("it is not a wmr-cosim FMU state (no header)")
        digest, payload = data[start:start + 64], data[start + 65:]
        if data[start + 64:start + 65] != b"\n" or hashlib.sha256(payload).hexdigest().encode() != digest:
            raise ValueError("the checksum does not match: the bytes were changed or cut")
        content = json.loads(payload)
        if not isinstance(content, dict):
            raise ValueError("no state in it")
        if set(content) == {"problem"}:
            return cls.refusal(str(content["problem"]))
        if set(content) != _STATE_KEYS:
            raise ValueError(f"its fields are {sorted(content)}, not {sorted(_STATE_KEYS)}")
        model, names, values = content["model"], content["variables"], content["values"]
        initialized, start_time = content["initialized"], content["start_time"]
        if not (isinstance(model, str) and isinstance(names, list) and all(isinstance(n, str) for n in names)
                and isinstance(values, list) and len(values) == len(names) and all(map(_is_number, values))
                and type(initialized) is bool and _is_number(start_time)):
            raise ValueError("its fields do not have the types of a state")
        return cls(model, tuple(names), tuple(values), initialized, float(start_time), _plain(content["core"]))


def _is_number(value):
    return type(value) in (int, float)


def _plain(value, depth=0):
    """JSON data as immutable plain data: numbers, None, tuples; anything else is refused."""
    if value is None or _is_number(value):
        return value
    if isinstance(value, list) and depth < _MAX_DEPTH:
        return tuple(_plain(v, depth + 1) for v in value)
    raise ValueError("its core state holds something other than numbers")
