"""How a component's FMI interface is declared: one :class:`Variable` per FMU variable.

Each component folder has an ``interface.py`` with a tuple ``VARIABLES`` of these
and a function that turns parameter values into the core's parameter objects.  The
FMI glue (:mod:`.fmi2`), the README tables and the in-process simulation all read
the same table, so the interface is written once.

Standard library only: this module travels inside every FMU.
"""

from collections import namedtuple

__all__ = [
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
