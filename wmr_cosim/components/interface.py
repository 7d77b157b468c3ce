"""How a component is declared: one :class:`Component` with its :class:`Variable` table and :class:`Block`.

Each component folder ``<name>_fmu`` has a ``component.py`` that binds ``COMPONENT``:
its name, description, one :class:`Variable` per FMU variable, the stop time of its
DefaultExperiment, and its block, the class that makes the core objects from parameter
values and steps them.  The FMU slave (:mod:`.fmi2`), the builder, the README tables,
the SSP writer, the reference results and the in-process run all read that one
declaration; :mod:`.registry` lists the components.

Standard library only: this module travels inside every FMU.
"""

import math
from collections import namedtuple
from dataclasses import dataclass

__all__ = [
    "Component",
    "Block",
    "StepRefused",
    "COMMUNICATION_STEP_TOLERANCE",
    "samples_in_step",
    "Variable",
    "UNITS",
    "parameter",
    "integer_parameter",
    "calculated_parameter",
    "real_input",
    "real_output",
    "unit_label",
    "interface_table",
]

Variable = namedtuple("Variable", "name causality variability type start unit description min max")
Variable.__doc__ = (
    "One FMU variable: name, FMI causality and variability, type ('Real' or 'Integer'), "
    "start value (None where FMI forbids one), SI unit (Real only; None declares none, for "
    "values in the units of whatever they are connected to), description, and for "
    "Integers the allowed range min..max."
)

# Unit name -> exponents of the SI base units (FMI 2.0 BaseUnit attributes).
UNITS = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m2/s": {"m": 2, "s": -1},
}


def parameter(name, start, unit, description):
    """A Real parameter, fixed after initialization."""
    return Variable(name, "parameter", "fixed", "Real", float(start), unit, description, None, None)


def integer_parameter(name, start, low, high, description):
    """An Integer parameter with allowed range low..high, fixed after initialization."""
    return Variable(name, "parameter", "fixed", "Integer", int(start), None, description, low, high)


def calculated_parameter(name, unit, description):
    """A Real value derived from the parameters (FMI causality calculatedParameter)."""
    return Variable(name, "calculatedParameter", "fixed", "Real", None, unit, description, None, None)


def real_input(name, start, unit, description):
    """A Real input."""
    return Variable(name, "input", "continuous", "Real", float(start), unit, description, None, None)


def real_output(name, unit, description, variability):
    """A Real output; ``variability`` is 'continuous' (plant) or 'discrete' (sampled blocks)."""
    return Variable(name, "output", variability, "Real", None, unit, description, None, None)


def unit_label(v):
    """What the unit column of an interface table shows for ``v``: its unit, its range, or none."""
    if v.type == "Integer":
        return f"Integer {v.min}..{v.max}"
    return "(none)" if v.unit is None else v.unit


def interface_table(variables):
    """The interface as a Markdown table: name, causality, unit, default, description."""
    lines = ["| name | causality | unit | default | description |", "|---|---|---|---|---|"]
    for v in variables:
        default = "calculated" if v.start is None else f"{v.start:.10g}"
        lines.append(f"| `{v.name}` | {v.causality} | {unit_label(v)} | {default} | {v.description} |")
    return "\n".join(lines) + "\n"


# -- the declaration -------------------------------------------------------------------------

# Relative tolerance when comparing a communication step with N sampling periods: relative to the
# larger of the step and the time it ends at.  A host that accumulates its time (t += h) hands steps
# that are off by a few ulps of t, not of h: at t = 1000 s, 2e-10 s (OMSimulator, fmuCheck).
COMMUNICATION_STEP_TOLERANCE = 1e-9


class StepRefused(Exception):
    """A step cannot be done as asked; nothing changed (an FMU reports it as fmi2Error)."""


def samples_in_step(step_size, h, t=0.0):
    """N for a communication step from ``t`` of N h (N a whole number >= 0); any other step is refused.

    A sampled component given N h takes N samples with its inputs held over the step
    (docs/cosimulation.md): it is a sampled block behind a zero-order hold at the
    communication step.  The step is N h within :data:`COMMUNICATION_STEP_TOLERANCE` of the
    larger of ``step_size`` and ``|t + step_size|``; N = 0 is a remainder that small (a host
    that accumulated its time and ends with what is left to its stop time), which takes no
    sample and changes nothing.  At t = 0 a step takes at least one sample.
    """
    finite = step_size > 0.0 and math.isfinite(step_size) and math.isfinite(t)
    tolerance = COMMUNICATION_STEP_TOLERANCE * max(step_size, abs(t + step_size)) if finite else 0.0
    n = round(step_size / h) if finite else 0
    if finite and abs(step_size - n * h) <= tolerance < 0.5 * h:
        return n
    below = math.floor(step_size / h) if n else 0
    nearest = f"{below * h:g} s or {(below + 1) * h:g} s" if below >= 1 else f"{h:g} s"
    ratio, within = (f" ({step_size / h:.10g} h)", f" within {tolerance:.3g} s") if finite else ("", "")
    raise StepRefused(
        f"communication step {step_size!r} s{ratio} at t = {t!r} s is not a whole multiple of the sampling "
        f"period h = {h!r} s{within}: this component samples at h and accepts N h "
        f"(N = 1, 2, ...); the nearest allowed steps are {nearest}"
    )


class Block:
    """The core objects of one element behind the interface every host of a component uses.

    A block is made at the end of initialization from ``values``, the element's parameter and
    input values by name, and the start time.  :meth:`outputs` gives the outputs in the order of
    the component's output variables; :meth:`step` advances over one communication step with
    the inputs (in the order of the input variables) held.  A sampled block sets
    ``sampling_period`` and defines :meth:`sample` (one sample at ``t``); a step of N h takes N
    samples (none for a remainder of a few ulps of the time, :func:`samples_in_step`), any other
    step is refused.  A continuous block defines :meth:`advance`.
    """

    sampling_period = None  # s, for a sampled block
    # Output name -> the inputs its value at the end of initialization depends on (FMI's InitialUnknowns
    # dependencies; any output may depend on any parameter).  An output not named depends on no input.
    initial_dependencies = {}

    @staticmethod
    def core(values):
        """The core's parameter objects from parameter values (validates them)."""
        raise NotImplementedError

    @staticmethod
    def preview(values):
        """The outputs the parameter values fix before initialization (e.g. the initial state): name -> value."""
        return {}

    @staticmethod
    def unused_inputs(values):
        """The inputs the block does not read with these parameter values (not worth a warning unconnected).

        They must be the last inputs: an FMU slave then passes :meth:`step` only the inputs before them.
        """
        return ()

    @staticmethod
    def calculated(values):
        """The calculated parameters for these parameter values: name -> value."""
        return {}

    def expect(self, start_time, stop_time):
        """The run goes from ``start_time`` to ``stop_time``: a block may compute ahead what that needs."""

    def outputs(self):
        raise NotImplementedError

    def advance(self, t, h, inputs):
        """A continuous block: advance from ``t`` over ``h``; returns the outputs."""
        raise NotImplementedError

    def sample(self, t, inputs):
        """A sampled block: one sample at ``t``; returns the outputs it then holds."""
        raise NotImplementedError

    def step(self, t, step_size, inputs):
        """Advance from ``t`` over ``step_size`` with ``inputs`` held; returns the outputs."""
        h = self.sampling_period
        if h is None:
            return self.advance(t, step_size, inputs)
        if abs(step_size - h) <= COMMUNICATION_STEP_TOLERANCE * h:
            return self.sample(t, inputs)
        n = samples_in_step(step_size, h, t)
        if n == 0:  # what was left of an accumulated time: the outputs held
            return self.outputs()
        for i in range(n - 1):
            self.sample(t + i * h, inputs)
        return self.sample(t + (n - 1) * h, inputs)

    def get_state(self):
        """What the next step depends on beyond the parameters, as immutable plain data."""
        return None

    def set_state(self, state):
        """Put back what :meth:`get_state` returned, into a block made from the same parameters."""


@dataclass(frozen=True)
class Component:
    """One FMU type: everything the builder, the slave, the SSP and the in-process run need of it.

    ``name`` is the folder's (``<name>_fmu``); the FMU's model is ``wmr_<name>``.  A ``sampled``
    component accepts only whole multiples of its sampling period as communication step.
    """

    name: str
    description: str
    variables: tuple
    block: type
    stop_time: float  # of the FMU's DefaultExperiment: what a host runs the FMU alone for
    sampled: bool

    @property
    def model_name(self):
        return f"wmr_{self.name}"

    @property
    def slave_class_name(self):
        """``wmr_is_positioning`` -> ``WmrIsPositioning``."""
        return "".join(part.capitalize() for part in self.model_name.split("_"))

    def names(self, causality):
        return tuple(v.name for v in self.variables if v.causality == causality)

    @property
    def inputs(self):
        return self.names("input")

    @property
    def outputs(self):
        return self.names("output")

    def defaults(self):
        """Parameter and input values when a host sets none: the start values of the table."""
        return {v.name: v.start for v in self.variables if v.causality in ("parameter", "input")}

    def initial_unknowns(self):
        """The outputs and calculated parameters, each with the knowns of initialization it depends on: name -> names.

        The knowns are the parameters and, for an output, the inputs of the block's
        ``initial_dependencies`` (FMI 2.0 section 3.2.2 / FMI 3.0 section 2.4.8: no such list
        reads "depends on every known", inputs included, which makes a host see algebraic loops).
        """
        parameters = self.names("parameter")
        declared = self.block.initial_dependencies
        return {v.name: parameters + tuple(declared.get(v.name, ())) for v in self.variables
                if v.causality in ("output", "calculatedParameter")}

    def parameter_defaults(self):
        return {v.name: v.start for v in self.variables if v.causality == "parameter"}
