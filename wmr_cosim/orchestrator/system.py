"""A system ready to simulate: the SSP structure joined with its FMUs' model descriptions.

Loading checks everything that can be checked before any FMU runs:

* every connection joins an existing output to an existing input of the same type
  (the connectors are declared in the SSD and the variables exist in the FMU with that
  causality), each input is fed once, and the units of its two ends are equal wherever both
  declare one (:func:`_end_unit`: a connector's unit is the SSD's or else the FMU's, and the
  two must not differ; "1" is a unit like any other, only a missing unit matches anything);
* every parameter binding names a variable of the FMU that may be set (a name that
  matches none is ignored, as SSP specifies, with a warning);
* inputs left unconnected are listed (they keep their start values), but for those a declared
  component does not read with its parameters (the planner's person inputs off-line);
* an FMU of this project declares in its model description the GUID it was built with (its
  build record holds it; its loader refuses ``fmi2Instantiate`` with any other GUID, and
  an FMU without the loader would not notice).

The Gauss-Seidel order is derived from the connections (:func:`derive_order`).

FMUs may be FMI 2.0 or FMI 3.0, in one system too.  Types are compared by kind
(:func:`type_kind`): FMI 3.0's Float64 is a Real and its Int32 an Integer, so an SSP 1.0
connector of type Real matches an FMI 3.0 Float64 variable and an SSP 2.0 connector of
type Float64 an FMI 2.0 Real.  Connections carry Reals and Float64s only.
"""

import contextlib
import difflib
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy import read_model_description

from ..components.record import build_record
from ..core.errors import UserError
from ..numerals import INT32, parse_integer, parse_real
from ..ssp import schema
from ..ssp.model import SSP2_TYPES
from .slave import extracted_fmu

__all__ = ["Element", "Link", "LoadedSystem", "load_system", "derive_order", "parse_value", "SETTABLE", "type_kind",
           "FMI_VERSIONS"]

FMI_VERSIONS = ("2.0", "3.0")
# A type name of FMI 2.0, FMI 3.0 or SSP -> the kind it is compared by (others are their own kind).
_KINDS = {**SSP2_TYPES, "Enumeration": "Integer"}
# The Real types a connection carries: 64-bit floats, which the master moves as doubles.
_REALS = ("Real", "Float64")


def type_kind(type_name):
    """``Real``, ``Integer``, ``Boolean`` or ``String``: what ``type_name`` (FMI 2.0 or 3.0, SSP 1.0 or 2.0) holds."""
    return _KINDS.get(type_name, type_name)

# Causalities a parameter binding or --set may give a value to.
SETTABLE = ("parameter", "input")


@dataclass
class Element:
    """One component of the system with what its FMU declares."""

    name: str
    fmu_path: Path
    md: object
    outputs: list  # names of the Real outputs, in the FMU's order
    inputs: list  # names of the Real inputs
    parameters: dict = field(default_factory=dict)  # name -> value to set (bindings, then --set)

    @property
    def variables(self):
        return {v.name: v for v in self.md.modelVariables}

    @property
    def model_name(self):
        return self.md.modelName

    @property
    def variable_step(self):
        return bool(self.md.coSimulation.canHandleVariableCommunicationStepSize)

    def values(self):
        """Parameter and input values by name: the FMU's start values, overridden by bindings and --set."""
        values = {v.name: _start(v) for v in self.md.modelVariables if v.causality in SETTABLE}
        values.update(self.parameters)
        return values

    def unused_inputs(self):
        """Inputs the element does not read with its parameters (a declared component says which)."""
        from ..components.registry import find_component

        component = find_component(self.model_name)
        return frozenset(component.block.unused_inputs(self.values())) if component else frozenset()


def _start(var):
    if var.start is None:
        return None
    if type_kind(var.type) in ("Integer", "Boolean"):  # FMI 3.0's Int32 too
        return int(var.start)
    return float(var.start)


@dataclass(frozen=True)
class Link:
    """A connection: ``source`` output feeds ``target`` input, both as (element, variable)."""

    source: tuple
    target: tuple

    def __str__(self):
        return f"{'.'.join(self.source)} -> {'.'.join(self.target)}"


@dataclass
class LoadedSystem:
    structure: object
    elements: list
    links: list
    warnings: list

    @property
    def unconnected(self):
        """(element, input) pairs with no connection that the element reads (with its current parameters)."""
        fed = {link.target for link in self.links}
        unconnected = []
        for e in self.elements:
            inputs = [i for i in e.inputs if (e.name, i) not in fed]
            if inputs:
                unused = e.unused_inputs()
                unconnected += [(e.name, i) for i in inputs if i not in unused]
        return unconnected

    def element(self, name):
        found = next((e for e in self.elements if e.name == name), None)
        if found is None:
            raise UserError(f"unknown element '{name}'{_suggest(name, [e.name for e in self.elements])}")
        return found

    def set_parameter(self, assignment):
        """Apply one ``element.variable=value`` override (the CLI's ``--set``)."""
        target, sep, text = assignment.partition("=")
        element_name, dot, var_name = target.strip().partition(".")
        if not sep or not dot or not element_name or not var_name:
            raise UserError(f"--set {assignment}: expected element.parameter=value")
        element = self.element(element_name)
        variables = element.variables
        if var_name not in variables:
            settable = [n for n, v in variables.items() if v.causality in SETTABLE]
            raise UserError(f"--set {assignment}: {element_name} has no parameter '{var_name}'{_suggest(var_name, settable)}")
        var = variables[var_name]
        if var.causality not in SETTABLE:
            raise UserError(f"--set {assignment}: {element_name}.{var_name} is a {var.causality}, not a parameter")
        element.parameters[var_name] = parse_value(var, text.strip(), f"--set {assignment}")

    def sampling_periods(self):
        """Elements that sample at a fixed period ``h`` (they cannot take other steps): name -> h."""
        periods = {}
        for e in self.elements:
            v = e.variables.get("h")
            if not e.variable_step and v is not None and v.causality == "parameter" and v.type in _REALS:
                periods[e.name] = float(e.parameters.get("h", v.start))
        return periods


def _suggest(name, candidates):
    close = difflib.get_close_matches(name, candidates, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def parse_value(var, text, context):
    """Convert the text ``text`` to the type of FMU variable ``var``; UserError if it does not fit."""
    try:
        if type_kind(var.type) == "Real":
            return parse_real(text)
        if type_kind(var.type) == "Integer":
            return parse_integer(text)  # fmi2Integer (fmi3Int32) is 32 bits: a larger value would wrap
        if var.type == "Boolean":
            lowered = text.lower()
            if lowered in ("true", "1"):
                return True
            if lowered in ("false", "0"):
                return False
            raise ValueError
        return text
    except ValueError:
        integer = f"an integer in {INT32[0]}..{INT32[1]}"
        expected = {"Real": "a finite number", "Integer": integer,
                    "Boolean": "true or false"}.get(type_kind(var.type), "a value")
        raise UserError(f"{context}: bad value '{text}' for {var.name}: expected {expected}") from None


def _binding_value(element, entry, var, context):
    """A parameter-set entry converted to the FMU variable's type."""
    value = entry.value
    if type_kind(var.type) == "Real" and type_kind(entry.type) in ("Real", "Integer"):
        return float(value)
    if type_kind(var.type) == "Integer" and type_kind(entry.type) == "Integer":
        return int(value)
    if type_kind(var.type) == type_kind(entry.type):
        return value
    raise UserError(f"{context}: {element}.{var.name} is {var.type} but the binding gives {entry.type} {value!r}")


def _model_description(path, cache, package):
    """The model description of the FMU at ``path``, once it is unpacked safely and has its binary,
    and the GUID it was built with (None: not recorded)."""
    key = str(path)
    if key not in cache:
        label = package.label(path.relative_to(package.root).as_posix()) if path.is_relative_to(package.root) \
            else str(path)
        folder = Path(extracted_fmu(path, package.limits, label))  # bounded, before anything reads it
        # Validated against the FMI schema once per content: the unpacked folder is named by the FMU's digest,
        # and the mark sits beside it, outside what the FMU's archive can write.
        validated = folder.with_name(folder.name + ".validated")
        try:
            if validated.exists():
                md = read_model_description(str(folder), validate=False)
            else:
                with schema.LOCK:  # it compiles the FMI schema
                    md = read_model_description(str(folder), validate=True)
                with contextlib.suppress(OSError):
                    validated.touch()
        except Exception as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise UserError(f"{path.name}: not a valid FMU: {first}") from None
        if md.coSimulation is not None:
            platform = fmpy.platform_tuple if md.fmiVersion.startswith("3.") else fmpy.platform
            binary = f"binaries/{platform}/{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
            if not (folder / binary).is_file():
                raise UserError(f"{label}: the FMU has no binary for this platform ({binary})")
        cache[key] = md, (build_record(folder) or {}).get("guid")
    return cache[key]


def load_system(package):
    """Join the structure of an opened SSP (``ssp.read.open_ssp``) with its FMUs: a :class:`LoadedSystem`."""
    structure = package.structure
    warnings = []
    elements = []
    cache = {}
    for comp in structure.components:
        path = package.resolve(comp.source)
        md, built_guid = _model_description(path, cache, package)
        if built_guid is not None and built_guid != md.guid:
            raise UserError(f"{comp.name}: {comp.source}: its model description declares GUID {md.guid}, but the "
                            f"FMU was built with GUID {built_guid}: the modelDescription.xml is not the FMU's own")
        if md.coSimulation is None:
            raise UserError(f"{comp.name}: {comp.source} is not a co-simulation FMU")
        if md.fmiVersion not in FMI_VERSIONS:
            raise UserError(f"{comp.name}: {comp.source} is FMI {md.fmiVersion}; this orchestrator runs FMI 2.0 "
                            "and FMI 3.0")
        variables = {v.name: v for v in md.modelVariables}
        element = Element(
            name=comp.name,
            fmu_path=path,
            md=md,
            outputs=[v.name for v in md.modelVariables if v.causality == "output" and v.type in _REALS],
            inputs=[v.name for v in md.modelVariables if v.causality == "input" and v.type in _REALS],
        )
        for connector in comp.connectors:
            var = variables.get(connector.name)
            if var is None:
                raise UserError(f"{comp.name}: connector '{connector.name}' matches no variable of {comp.source}")
            if connector.kind in ("input", "output") and var.causality != connector.kind:
                raise UserError(f"{comp.name}: connector '{connector.name}' is declared {connector.kind} "
                                f"but the FMU variable is {var.causality}")
            if type_kind(connector.type) != type_kind(var.type):
                raise UserError(f"{comp.name}: connector '{connector.name}' is {connector.type} "
                                f"but the FMU variable is {var.type}")
        for name, entry in comp.parameters().items():
            var = variables.get(name)
            context = f"{comp.name}: parameter binding"
            if var is None:
                warnings.append(f"{comp.name}: parameter binding '{name}' matches no variable of {comp.source} (ignored)")
                continue
            if var.causality not in SETTABLE:
                raise UserError(f"{context} sets {name}, which is a {var.causality}")
            element.parameters[name] = _binding_value(comp.name, entry, var, context)
        elements.append(element)
    names = [e.name for e in elements]
    if len(set(names)) != len(names):
        raise UserError(f"element names are not unique: {names}")
    links = _check_wiring(structure, {e.name: e for e in elements})
    return LoadedSystem(structure, elements, links, warnings)


def _end_unit(connection, element, connector, var):
    """The unit one end of ``connection`` declares (None: none), its SSD connector and FMU variable agreeing."""
    if connector.unit is not None and var.unit is not None and connector.unit != var.unit:
        raise UserError(f"connection {connection}: connector {element}.{connector.name} is declared in unit "
                        f"{connector.unit!r} but the FMU variable is in unit {var.unit!r}")
    return connector.unit if connector.unit is not None else var.unit


def _check_wiring(structure, elements):
    links = []
    fed = {}
    for c in structure.connections:
        ends = []
        for role, element_name, connector_name, kind in (
            ("start", c.start_element, c.start_connector, "output"),
            ("end", c.end_element, c.end_connector, "input"),
        ):
            element = elements.get(element_name)
            if element is None:
                raise UserError(f"connection {c}: no element '{element_name}'{_suggest(element_name, list(elements))}")
            comp = structure.component(element_name)
            connector = comp.connector(connector_name)
            if connector is None:
                raise UserError(f"connection {c}: {element_name} declares no connector '{connector_name}'")
            var = element.variables.get(connector_name)
            if var is None or var.causality != kind:
                found = "no such variable" if var is None else f"a {var.causality}"
                raise UserError(f"connection {c}: {element_name}.{connector_name} must be an {kind}, it is {found}")
            ends.append((element_name, connector_name, connector, var))
        (_, _, c_out, v_out), (_, _, c_in, v_in) = ends
        if type_kind(v_out.type) != type_kind(v_in.type):
            raise UserError(f"connection {c}: joins {v_out.type} to {v_in.type}")
        if v_out.type not in _REALS or v_in.type not in _REALS:
            raise UserError(f"connection {c}: only Real connections are supported, this one is {v_out.type}")
        unit_out = _end_unit(c, c.start_element, c_out, v_out)
        unit_in = _end_unit(c, c.end_element, c_in, v_in)
        if unit_out is not None and unit_in is not None and unit_out != unit_in:
            raise UserError(f"connection {c}: {c.start_element}.{c.start_connector} is in unit {unit_out!r}, "
                            f"{c.end_element}.{c.end_connector} in unit {unit_in!r}; declared units must agree")
        target = (c.end_element, c.end_connector)
        if target in fed:
            raise UserError(f"connection {c}: {'.'.join(target)} is already fed by {fed[target]}")
        fed[target] = f"{c.start_element}.{c.start_connector}"
        links.append(Link((c.start_element, c.start_connector), target))
    return links


def derive_order(system):
    """The Gauss-Seidel order that reproduces the sampled-data loop with no added delay.

    A discrete output is the value for the coming step, computed from inputs sampled
    at its start, so its reader steps after its writer.  A continuous output is a state
    at the communication point, which its reader must sample before the writer advances
    it, so the reader steps first.  The order is a topological sort of these
    constraints, ties broken by the order of the SSD; a cycle is a UserError.
    """
    names = [e.name for e in system.elements]
    before = {n: set() for n in names}  # before[b] = elements that must step before b
    for link in system.links:
        src, dst = link.source[0], link.target[0]
        if src == dst:
            continue
        variability = system.element(src).variables[link.source[1]].variability
        if variability == "continuous":
            before[src].add(dst)
        else:
            before[dst].add(src)
    order = []
    remaining = list(names)
    while remaining:
        ready = [n for n in remaining if not (before[n] - set(order))]
        if not ready:
            cycle = " -> ".join(remaining)
            raise UserError(f"cannot derive a Gauss-Seidel order from the connections (they constrain {cycle} "
                            "in a cycle); give the order with --order")
        order.append(ready[0])
        remaining.remove(ready[0])
    return order
