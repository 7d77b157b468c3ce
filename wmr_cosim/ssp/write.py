"""Writing SSP 1.0 system structures: ``.ssd`` and ``.ssv`` documents and ``.ssp`` archives.

:func:`ssd_bytes`, :func:`ssv_bytes` and :func:`write_ssp` produce documents that are
checked against the official SSP 1.0 schemas before they leave this module, and that
stay within what libcosim reads as well: typed connectors, parameter bindings by
``source`` or inline ``ssv:ParameterSet``, and the step size both in the orchestrator's
own annotation (``org.wmr-cosim.master``), in the Open Simulation Platform's
(``com.opensimulationplatform``, ``osp:FixedStepAlgorithm baseStepSize``) and, on the system,
in OpenModelica's (``org.openmodelica``, ``oms:FixedStepMaster stepSize``: OMSimulator's
command line reads no system without it).  Every namespace is declared once, on the root
element, with the customary prefixes (ssd, ssc, ssv, osp, oms): libcosim matches elements
by their prefixed names.
"""

import math
import operator
import shutil
import zipfile
from pathlib import Path

from lxml import etree

from .. import __version__
from ..core.errors import UserError
from ..fileio import atomic_write
from ..orchestrator.algorithms import ALGORITHMS
from .common import (
    BASE_UNITS,
    FMU_TYPE,
    MASTER_TAG,
    NAMESPACES,
    SSD_NAME,
    SSP_VERSION,
    UNIT_SCALING,
    VALUE_TYPES,
    check_ssd,
    check_ssv,
    relative_path,
    tag,
)
from .model import MASTER_ANNOTATION, MASTER_NAMESPACE, OMS_ANNOTATION, OMS_NAMESPACE, OSP_ANNOTATION, OSP_NAMESPACE

__all__ = ["SSD_NAME", "ssd_bytes", "ssv_bytes", "write_ssp"]

_MASTER_PREFIX = "wmr"
_OSP_PREFIX = "osp"
_OMS_PREFIX = "oms"


def _sub(parent, qualified, **attributes):
    """A new child element ``qualified`` (e.g. ``"ssd:System"``) with the attributes that are not None."""
    prefix, _, name = qualified.partition(":")
    return etree.SubElement(parent, tag(prefix, name), {k: v for k, v in attributes.items() if v is not None})


def _double(value):
    """``value`` in the lexical form of xs:double (shortest repr that reads back exactly)."""
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


def _lexical(entry):
    """The ``value`` attribute of a parameter entry; ValueError if it does not fit its type."""
    value = entry.value
    try:
        if entry.type == "Real" and not isinstance(value, (bool, str)):
            return _double(value)
        if entry.type == "Integer" and not isinstance(value, bool):
            return str(operator.index(value))
        if entry.type == "Boolean" and isinstance(value, bool):
            return "true" if value else "false"
        if entry.type == "String" and isinstance(value, str):
            return value
    except (TypeError, ValueError):
        pass
    raise ValueError(f"parameter {entry.name!r}: {value!r} is not a value of type {entry.type!r} "
                     f"(one of {', '.join(VALUE_TYPES)})")


def _units_element(parent, prefix, units, names):
    """``<prefix>:Units`` defining the units ``names`` (in the order of ``units``)."""
    element = _sub(parent, f"{prefix}:Units")
    for name in (n for n in units if n in names):
        definition = dict(units[name])
        unknown = set(definition) - set(BASE_UNITS) - set(UNIT_SCALING)
        if unknown:
            raise ValueError(f"unit {name!r}: {sorted(unknown)[0]!r} is not an SSP base unit "
                             f"({', '.join(BASE_UNITS)}) nor factor/offset")
        attributes = {k: str(int(definition[k])) for k in BASE_UNITS if definition.get(k, 0) != 0}
        attributes.update({k: _double(definition[k]) for k, default in UNIT_SCALING.items()
                           if definition.get(k, default) != default})
        _sub(_sub(element, "ssc:Unit", name=name), "ssc:BaseUnit", **attributes)
    return element


def _parameter_set_element(parent, name, entries, units):
    """An ``ssv:ParameterSet`` (the root of an ``.ssv`` when ``parent`` is None)."""
    attributes = {"version": SSP_VERSION, "name": name}
    if parent is None:
        nsmap = {k: NAMESPACES[k] for k in ("ssv", "ssc")}
        element = etree.Element(tag("ssv", "ParameterSet"), attributes, nsmap=nsmap)
    else:
        element = _sub(parent, "ssv:ParameterSet", **attributes)
    parameters = _sub(element, "ssv:Parameters")
    for entry in entries:
        unit = entry.unit if entry.type == "Real" else None
        _sub(_sub(parameters, "ssv:Parameter", name=entry.name), f"ssv:{entry.type}", value=_lexical(entry),
             unit=unit)
    used = {e.unit for e in entries if e.type == "Real" and e.unit is not None}
    if units is not None and used:
        _require_units(units, used, f"parameter set {name!r}")
        _units_element(element, "ssv", units, used)
    return element


def _require_units(units, used, what):
    missing = sorted(used - set(units))
    if missing:
        raise ValueError(f"{what} uses unit {missing[0]!r}, which the structure's units do not define")


def _serialized(root, what, check):
    """Pretty-printed UTF-8 bytes of ``root``, read back and checked: a writer bug fails here, loudly."""
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    check(etree.fromstring(data), f"{what} as written", ValueError)
    return data


def ssv_bytes(name, entries, units=None):
    """An ``.ssv`` document: parameter set ``name`` holding ``entries`` (:class:`ParameterValue`).

    Parameters
    ----------
    name : str
        Name of the parameter set.
    entries : iterable of ParameterValue
        In the order they are to appear.
    units : dict, optional
        Unit name -> base-unit exponents; when given, the set gets an ``ssv:Units`` section
        defining the units its Real entries use (each must be defined there).

    Returns
    -------
    bytes
        The document, valid against the SSP 1.0 SSV schema (ValueError otherwise).
    """
    root = _parameter_set_element(None, name, list(entries), units)
    return _serialized(root, f"parameter set {name!r}", check_ssv)


def _check_master(structure):
    master = structure.master
    if master.step_size is not None and not (math.isfinite(master.step_size) and master.step_size > 0):
        raise ValueError(f"master step size {master.step_size!r} is not a positive finite number")
    if master.algorithm is not None and master.algorithm not in ALGORITHMS:
        raise ValueError(f"master algorithm {master.algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    for name in master.order or ():
        if structure.component(name) is None:
            raise ValueError(f"master order names {name!r}, which is not a component")


def _check_connections(structure):
    for connection in structure.connections:
        for name, connector in ((connection.start_element, connection.start_connector),
                                (connection.end_element, connection.end_connector)):
            component = structure.component(name)
            if component is None or component.connector(connector) is None:
                raise ValueError(f"connection {connection}: {name}.{connector} is not a declared connector")


def _uses_master(master):
    """Whether any master setting is given (an empty order counts as none)."""
    return master.step_size is not None or master.algorithm is not None or bool(master.order)


def _default_experiment(root, structure):
    master = structure.master
    uses_master = _uses_master(master)
    if structure.start_time is None and structure.stop_time is None and not uses_master:
        return
    start, stop = (None if t is None else _double(t) for t in (structure.start_time, structure.stop_time))
    experiment = _sub(root, "ssd:DefaultExperiment", startTime=start, stopTime=stop)
    if not uses_master:
        return
    annotations = _sub(experiment, "ssd:Annotations")
    step = None if master.step_size is None else _double(master.step_size)
    if step is not None:
        osp = _sub(annotations, "ssc:Annotation", type=OSP_ANNOTATION)
        algorithm = etree.SubElement(osp, f"{{{OSP_NAMESPACE}}}Algorithm")
        etree.SubElement(algorithm, f"{{{OSP_NAMESPACE}}}FixedStepAlgorithm", baseStepSize=step)
    ours = _sub(annotations, "ssc:Annotation", type=MASTER_ANNOTATION)
    order = " ".join(master.order) if master.order else None
    attributes = {"stepSize": step, "algorithm": master.algorithm, "order": order}
    etree.SubElement(ours, MASTER_TAG, {k: v for k, v in attributes.items() if v is not None})


def _openmodelica_master(system, step_size):
    """OpenModelica's annotation of a fixed-step co-simulation master on ``system``, as OMSimulator writes it.

    OMSimulator's command line makes a system of an SSD only from it ("[NewSystem] internal
    error" without); its Python API and the other engines ignore it.
    """
    annotation = _sub(_sub(system, "ssd:Annotations"), "ssc:Annotation", type=OMS_ANNOTATION)
    information = etree.SubElement(etree.SubElement(annotation, f"{{{OMS_NAMESPACE}}}Annotations"),
                                   f"{{{OMS_NAMESPACE}}}SimulationInformation")
    etree.SubElement(information, f"{{{OMS_NAMESPACE}}}FixedStepMaster", description="oms-ma",
                     stepSize=_double(step_size))


def _component_element(parent, component):
    if component.type != FMU_TYPE:
        raise ValueError(f"component {component.name!r}: type {component.type!r} is not {FMU_TYPE}")
    element = _sub(parent, "ssd:Component", name=component.name, type=component.type, source=component.source,
                   description=component.description)
    if component.connectors:
        connectors = _sub(element, "ssd:Connectors")
        for c in component.connectors:
            connector = _sub(connectors, "ssd:Connector", name=c.name, kind=c.kind)
            if c.type is not None:
                if c.type not in VALUE_TYPES:
                    raise ValueError(f"connector {component.name}.{c.name}: type {c.type!r} is not one of "
                                     f"{', '.join(VALUE_TYPES)}")
                _sub(connector, f"ssc:{c.type}", unit=c.unit if c.type == "Real" else None)
    if component.parameter_sets:
        bindings = _sub(element, "ssd:ParameterBindings")
        for name, entries, source in component.parameter_sets:
            binding = _sub(bindings, "ssd:ParameterBinding", source=source)
            if source is None:
                _parameter_set_element(_sub(binding, "ssd:ParameterValues"), name, entries, None)


def _used_units(structure):
    used = set()
    for component in structure.components:
        used |= {c.unit for c in component.connectors if c.type == "Real" and c.unit is not None}
        for _, entries, _ in component.parameter_sets:
            used |= {e.unit for e in entries if e.type == "Real" and e.unit is not None}
    return used


def ssd_bytes(structure):
    """The ``SystemStructure.ssd`` document of ``structure``.

    Parameter sets with a ``source`` are bound by reference (their ``.ssv`` is written by
    :func:`write_ssp`), the others inline.  Every unit the connectors and parameters use
    must be defined in ``structure.units``; the SSD's ``ssd:Units`` section defines them.

    Returns
    -------
    bytes
        Pretty-printed UTF-8 with an XML declaration, valid against the SSP 1.0 schemas
        (ValueError otherwise, naming what is wrong).
    """
    names = [c.name for c in structure.components]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"two components are named {duplicates[0]!r}")
    _check_connections(structure)
    _check_master(structure)
    used = _used_units(structure)
    _require_units(structure.units, used, "the system structure")
    master = structure.master
    nsmap = dict(NAMESPACES)
    if _uses_master(master):
        nsmap[_MASTER_PREFIX] = MASTER_NAMESPACE
    if master.step_size is not None:
        nsmap[_OSP_PREFIX] = OSP_NAMESPACE
        nsmap[_OMS_PREFIX] = OMS_NAMESPACE
    root = etree.Element(tag("ssd", "SystemStructureDescription"),
                         {"name": structure.name, "version": SSP_VERSION, "generationTool": f"wmr-cosim {__version__}"},
                         nsmap=nsmap)
    system = _sub(root, "ssd:System", name=structure.system_name, description=structure.description)
    if structure.components:
        elements = _sub(system, "ssd:Elements")
        for component in structure.components:
            _component_element(elements, component)
    if structure.connections:
        connections = _sub(system, "ssd:Connections")
        for c in structure.connections:
            _sub(connections, "ssd:Connection", startElement=c.start_element, startConnector=c.start_connector,
                 endElement=c.end_element, endConnector=c.end_connector)
    if master.step_size is not None:
        _openmodelica_master(system, master.step_size)
    if structure.units:
        _units_element(root, "ssd", structure.units, set(structure.units))
    _default_experiment(root, structure)
    return _serialized(root, SSD_NAME, check_ssd)


def _member(name):
    """The archive member a relative reference ``name`` stands for; ValueError if it leaves the archive."""
    path = relative_path(name)
    if path is None:
        raise ValueError(f"{name!r} is not a relative path inside the archive")
    return path.as_posix()


def write_ssp(structure, path, resources=None, version=SSP_VERSION):
    """Write ``structure`` as the ``.ssp`` archive ``path``, atomically.

    Parameters
    ----------
    structure : SystemStructure
        What to write: ``SystemStructure.ssd``, and one ``.ssv`` member for each parameter
        set whose ``source`` is set (the others are written inline in the SSD).
    path : str or os.PathLike
        The archive; its folder must exist.  Replaced only once complete.
    resources : dict, optional
        Archive member name -> local file path (or the member's bytes), e.g.
        ``{"resources/wmr_plant.fmu": Path("out/wmr_plant.fmu")}``.  Every component's
        ``source`` must be among them.

    Raises
    ------
    UserError
        If a resource file cannot be read.
    ValueError
        If the structure is inconsistent (see :func:`ssd_bytes`), a component's FMU is not
        among the resources, or two members would have the same name.

    ``version`` "2.0" writes SSP 2.0 documents (:mod:`.ssp2`).
    """
    from .ssp2 import writers

    ssd_bytes, ssv_bytes = writers(version)
    path = Path(path)
    members = {SSD_NAME: ssd_bytes(structure)}
    for component in structure.components:
        for name, entries, source in component.parameter_sets:
            if source is None:
                continue
            data = ssv_bytes(name, entries, structure.units)
            if members.setdefault(_member(source), data) != data:
                raise ValueError(f"two different parameter sets would be written as {source}")
    for name, local in (resources or {}).items():
        if _member(name) in members:
            raise ValueError(f"{name} would be written twice into {path}")
        if not isinstance(local, bytes) and not Path(local).is_file():
            raise UserError(f"{local}: no such file (needed as {name} in {path})")
        members[_member(name)] = local
    for component in structure.components:
        if _member(component.source) not in members:
            raise ValueError(f"component {component.name!r} refers to {component.source}, which is not among "
                             "the resources")
    with atomic_write(path, "wb") as f, zipfile.ZipFile(f, "w") as z:
        for name, content in members.items():
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))  # reproducible archives
            # An FMU is a compressed archive itself: stored, it is read back without inflating it again.
            info.compress_type = zipfile.ZIP_STORED if name.lower().endswith(".fmu") else zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            if isinstance(content, bytes):
                z.writestr(info, content)
            else:
                with open(content, "rb") as source, z.open(info, "w") as target:
                    shutil.copyfileobj(source, target)
