"""Reading and writing SSP 1.0 system structures: ``.ssd`` and ``.ssv`` documents and ``.ssp`` archives.

Reading (:func:`open_ssp`) checks each document against the official SSP 1.0 schemas
first, then turns it into the in-memory :class:`~wmr_cosim.ssp.model.SystemStructure`.
What the orchestrator cannot run is refused with one clear line rather than ignored:
nested systems, signal dictionaries, connections to system connectors, transformations
on connections, parameter mappings, prefixed bindings, components other than FMUs.

Writing (:func:`ssd_bytes`, :func:`ssv_bytes`, :func:`write_ssp`) produces documents
that are checked against the same schemas before they leave this module, and that
stay within what libcosim reads as well: typed connectors, parameter bindings by
``source`` or inline ``ssv:ParameterSet``, and the step size both in the orchestrator's
own annotation (``org.wmr-cosim.master``) and in the Open Simulation Platform's
(``com.opensimulationplatform``, ``osp:FixedStepAlgorithm baseStepSize``).  Every
namespace is declared once, on the root element, with the customary prefixes
(ssd, ssc, ssv, osp): libcosim matches elements by their prefixed names.
"""

import contextlib
import math
import operator
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from lxml import etree

from .. import __version__
from ..archive import ZipArchive, require_regular_file
from ..core.errors import ParameterError, UserError, require_positive
from ..fileio import atomic_write
from . import schema
from .model import (
    MASTER_ANNOTATION,
    MASTER_NAMESPACE,
    OSP_ANNOTATION,
    OSP_NAMESPACE,
    Component,
    Connection,
    Connector,
    MasterSettings,
    SSP2_TYPES,
    ParameterValue,
    SystemStructure,
)

__all__ = [
    "SSD_NAME",
    "FMU_TYPE",
    "NAMESPACES",
    "ALGORITHMS",
    "SspPackage",
    "open_ssp",
    "read_structure",
    "ssd_bytes",
    "ssv_bytes",
    "write_ssp",
]

SSD_NAME = "SystemStructure.ssd"  # the default SSD of an SSP archive
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
SSP_VERSION = "1.0"
ALGORITHMS = ("gauss-seidel", "jacobi")
NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
_MASTER_PREFIX = "wmr"
_OSP_PREFIX = "osp"
_MASTER_TAG = f"{{{MASTER_NAMESPACE}}}Master"
_MASTER_ATTRIBUTES = ("stepSize", "algorithm", "order")
# Exponents of ssc:BaseUnit, in the schema's order, then its factor and offset.
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_UNIT_SCALING = {"factor": 1.0, "offset": 0.0}
# Value types the orchestrator passes to FMUs, and how their xs: lexical forms read.
_VALUE_TYPES = {
    "Real": float,
    "Integer": int,
    "Boolean": lambda text: text.strip() in ("true", "1"),
    "String": str,
}


def _tag(prefix, name):
    return f"{{{NAMESPACES[prefix]}}}{name}"


def _local(element):
    return etree.QName(element).localname


def _children(element):
    """The child elements of ``element`` (no comments or processing instructions)."""
    return list(element.iterchildren(etree.Element))


def _error(where, element, message):
    return UserError(f"{where} line {element.sourceline}: {message}")


def _relative_path(source):
    """``source`` (a URI relative to the SSD) as a relative POSIX path, or None if it leaves the SSD's folder."""
    parts = urlsplit(source)
    if parts.scheme or parts.netloc or parts.query or parts.fragment:
        return None
    path = PurePosixPath(unquote(parts.path).replace("\\", "/"))
    if not path.parts or path.is_absolute() or ".." in path.parts or ":" in path.parts[0]:
        return None
    return path


# -- reading ------------------------------------------------------------------------------------


class SspPackage:
    """An opened system structure: the parsed :attr:`structure` and the files next to it.

    Attributes
    ----------
    structure : SystemStructure
        What the SSD describes, parameter sets included.
    root : pathlib.Path
        Absolute path of the folder holding the SSD (for an archive, where it was unpacked;
        that folder exists only inside the ``with open_ssp(...)`` block).
    path : pathlib.Path
        The archive, folder or ``.ssd`` file as given to :func:`open_ssp` (``kind`` says which:
        'archive', 'folder' or 'ssd').
    """

    def __init__(self, path, root, kind, archive=None, limits=None):
        self.path = Path(path)
        self.root = Path(root).resolve()
        self.structure = None
        self._archive = kind == "archive"
        self._zip = archive  # the open ZipArchive: members are unpacked when referred to
        #: The bounds on unpacking (the archive's, and the FMUs' it holds); None for the defaults.
        self.limits = limits
        self._base = self.path.parent if kind == "ssd" else self.path  # for naming files in messages
        #: How messages name the SSD, e.g. ``"paper.ssp: SystemStructure.ssd"``.
        self.ssd_label = str(self.path) if kind == "ssd" else self.label(SSD_NAME)
        self._origin = str(self.path) if self._archive else self.ssd_label

    def label(self, relative):
        """How messages name the file ``relative`` to the SSD, e.g. ``"paper.ssp: resources/plant.ssv"``."""
        return f"{self.path}: {relative}" if self._archive else str(self._base / relative)

    def resolve(self, source):
        """Absolute path of the file ``source`` refers to (relative to the SSD), e.g. an FMU.

        Raises
        ------
        UserError
            If ``source`` is not a relative path inside the SSD's folder or names no file.
        """
        users = [f"'{c.name}'" for c in (self.structure.components if self.structure else ()) if c.source == source]
        referrer = f"component{'s' if len(users) > 1 else ''} {', '.join(users)}" if users else "the system structure"
        return self._resolve(source, referrer)

    def _resolve(self, source, referrer):
        relative = _relative_path(source)
        if relative is None:
            raise UserError(f"{self._origin}: {referrer} refers to {source!r}: only relative paths "
                            "inside the folder of the SSD are supported")
        path = self.root / relative
        if self._zip is not None:
            member = relative.as_posix()
            if not self._zip.is_file(member):
                raise UserError(f"{self._origin}: {referrer} refers to {source}, which is not in the archive")
            if not path.is_file():
                self._zip.extract(member, self.root)  # only what the system refers to is unpacked
            return path
        if not path.is_file():
            kind = "which is not a regular file" if path.exists() else "which does not exist"
            raise UserError(f"{self._origin}: {referrer} refers to {source}, {kind}")
        return path


def _check_ssv(root, where, error=UserError):
    """Check an SSV document against the SSV schema."""
    schema.check(root, schema.SSV_SCHEMA, where, error)


def _check_ssd(root, where, error=UserError):
    """Check an SSD against the SSD schema, and its inline parameter sets against the SSV schema."""
    schema.check(root, schema.SSD_SCHEMA, where, error)
    for parameter_set in root.iterfind("ssd:System//ssd:ParameterValues/ssv:ParameterSet", NAMESPACES):
        _check_ssv(parameter_set, where, error)


class _Reader:
    """Turns a checked SSD element tree into a :class:`SystemStructure`."""

    def __init__(self, package):
        self.package = package
        self.where = package.ssd_label
        self.units = {}

    def fail(self, element, message):
        return _error(self.where, element, message)

    def read(self, root):
        _check_ssd(root, self.where)
        self.units = self._units(root.find("ssd:Units", NAMESPACES))
        system = root.find("ssd:System", NAMESPACES)
        structure = SystemStructure(name=root.get("name"), system_name=system.get("name"),
                                    description=system.get("description"), units=self.units,
                                    version=root.get("version"))
        if system.find("ssd:ParameterBindings", NAMESPACES) is not None:
            raise self.fail(system, f"system '{structure.system_name}' has parameter bindings, which are not "
                            "supported: bind the parameters on its components")
        elements = system.find("ssd:Elements", NAMESPACES)
        for element in [] if elements is None else _children(elements):
            component = self._component(element)
            if structure.component(component.name) is not None:
                raise self.fail(element, f"two elements are named '{component.name}'")
            structure.components.append(component)
        for connection in system.iterfind("ssd:Connections/ssd:Connection", NAMESPACES):
            structure.connections.append(self._connection(connection, structure))
        experiment = root.find("ssd:DefaultExperiment", NAMESPACES)
        if experiment is not None:
            self._default_experiment(experiment, structure)
        return structure

    def _units(self, units, into=None):
        into = {} if into is None else into
        for unit in () if units is None else units.iterfind("ssc:Unit", NAMESPACES):
            base = unit.find("ssc:BaseUnit", NAMESPACES)
            definition = {k: int(base.get(k)) for k in _BASE_UNITS if int(base.get(k, 0)) != 0}
            definition.update({k: float(base.get(k)) for k, default in _UNIT_SCALING.items()
                               if float(base.get(k, default)) != default})
            into.setdefault(unit.get("name"), definition)
        return into

    def _component(self, element):
        kind = _local(element)
        name = element.get("name")
        if kind == "System":
            raise self.fail(element, f"nested system '{name}' is not supported: only flat systems of FMUs")
        if kind != "Component":
            raise self.fail(element, f"{kind} '{name}' is not supported: only FMU components")
        type_ = element.get("type", FMU_TYPE)
        if type_ != FMU_TYPE:
            raise self.fail(element, f"component '{name}' is of type {type_}, which is not supported: "
                            f"only FMUs ({FMU_TYPE})")
        if element.get("implementation") == "ModelExchange":
            raise self.fail(element, f"component '{name}' asks for the ModelExchange implementation, "
                            "which is not supported: only co-simulation")
        component = Component(name=name, source=element.get("source"), type=type_,
                              description=element.get("description"))
        for connector in element.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES):
            if component.connector(connector.get("name")) is not None:
                raise self.fail(connector, f"component '{name}' has two connectors '{connector.get('name')}'")
            component.connectors.append(self._connector(connector, name))
        for binding in element.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES):
            component.parameter_sets.append(self._binding(binding, name))
        return component

    def _connector(self, element, component):
        name = element.get("name")
        typed = [t for t in _children(element) if t.tag.startswith(f"{{{NAMESPACES['ssc']}}}")]
        if not typed:
            return Connector(name, element.get("kind"), type=None)
        type_ = SSP2_TYPES.get(_local(typed[0]), _local(typed[0]))  # SSP 2.0's Float64 is a Real (ssp2)
        if type_ not in _VALUE_TYPES:
            raise self.fail(typed[0], f"connector '{name}' of component '{component}' is of type {type_}, "
                            "which is not supported")
        return Connector(name, element.get("kind"), type=type_, unit=typed[0].get("unit"))

    def _binding(self, element, component):
        what = f"parameter binding of component '{component}'"
        if element.get("prefix"):
            raise self.fail(element, f"{what} has prefix {element.get('prefix')!r}, which is not supported")
        for attribute, default in (("type", PARAMETER_SET_TYPE), ("sourceBase", "SSD")):
            if element.get(attribute, default) != default:
                raise self.fail(element, f"{what} has {attribute}={element.get(attribute)!r}, which is not "
                                f"supported (only {default})")
        if element.find("ssd:ParameterMapping", NAMESPACES) is not None:
            raise self.fail(element, f"{what} has a ParameterMapping, which is not supported")
        values = element.find("ssd:ParameterValues", NAMESPACES)
        source = element.get("source")
        if source is not None:
            if values is not None:
                raise self.fail(element, f"{what} has both a source and inline ParameterValues")
            where = self.package.label(source)
            parameter_set = schema.parse(self.package._resolve(source, f"the {what}"), where)
            _check_ssv(parameter_set, where)
            return self._parameter_set(parameter_set, where) + (source,)
        content = [] if values is None else _children(values)
        if len(content) != 1 or content[0].tag != _tag("ssv", "ParameterSet"):
            raise self.fail(element, f"{what} has neither a source nor one inline ssv:ParameterSet")
        return self._parameter_set(content[0], self.where) + (None,)

    def _parameter_set(self, element, where):
        entries = []
        for parameter in element.iterfind("ssv:Parameters/ssv:Parameter", NAMESPACES):
            name = parameter.get("name")
            value = _children(parameter)[0]
            type_ = SSP2_TYPES.get(_local(value), _local(value))
            if type_ not in _VALUE_TYPES:
                raise _error(where, value, f"parameter '{name}' is of type {type_}, which is not supported")
            if any(e.name == name for e in entries):
                raise _error(where, parameter, f"parameter '{name}' is set twice in parameter set "
                             f"'{element.get('name')}'")
            unit = value.get("unit") if type_ == "Real" else None
            entries.append(ParameterValue(name, type_, _VALUE_TYPES[type_](value.get("value")), unit))
        self._units(element.find("ssv:Units", NAMESPACES), into=self.units)
        return element.get("name"), entries

    def _connection(self, element, structure):
        ends = [(element.get(f"{end}Element"), element.get(f"{end}Connector")) for end in ("start", "end")]
        text = " -> ".join(f"{e}.{c}" if e is not None else c for e, c in ends)
        if any(e is None for e, _ in ends):
            raise self.fail(element, f"connection {text} involves a connector of the system, which is not "
                            "supported: connect component connectors only")
        for child in _children(element):
            if _local(child).endswith("Transformation"):
                raise self.fail(child, f"connection {text} has a {_local(child)}, which is not supported")
        for name, connector in ends:
            component = structure.component(name)
            if component is None:
                raise self.fail(element, f"connection {text}: there is no component '{name}'")
            if component.connector(connector) is None:
                raise self.fail(element, f"connection {text}: component '{name}' declares no connector "
                                f"'{connector}'")
        return Connection(ends[0][0], ends[0][1], ends[1][0], ends[1][1])

    def _default_experiment(self, element, structure):
        start, stop = element.get("startTime"), element.get("stopTime")
        structure.start_time = None if start is None else float(start)
        structure.stop_time = None if stop is None else float(stop)
        for name, text, value in (("startTime", start, structure.start_time), ("stopTime", stop, structure.stop_time)):
            if value is not None and not math.isfinite(value):
                raise self.fail(element, f"DefaultExperiment: {name} {text} is not a finite number")
        if None not in (structure.start_time, structure.stop_time) and structure.stop_time < structure.start_time:
            raise self.fail(element, f"DefaultExperiment: stopTime {stop} is before startTime {start}")
        osp_step = None
        master = None
        for annotation in element.iterfind("ssd:Annotations/ssc:Annotation", NAMESPACES):
            if annotation.get("type") == MASTER_ANNOTATION:
                if master is not None:
                    raise self.fail(annotation, f"two {MASTER_ANNOTATION} annotations")
                master = self._master(annotation, structure)
            elif annotation.get("type") == OSP_ANNOTATION:
                osp_step = self._osp_step(annotation)
        structure.master = master or MasterSettings()
        if structure.master.step_size is None:
            structure.master.step_size = osp_step

    def _positive(self, element, name, text, what):
        try:
            value = float(text)
        except ValueError:
            raise self.fail(element, f"{what}: {name} = {text!r} is not a number") from None
        try:
            return require_positive(name, value)
        except ParameterError as e:
            raise self.fail(element, f"{what}: {e}") from None

    def _master(self, annotation, structure):
        what = f"annotation {MASTER_ANNOTATION}"
        content = _children(annotation)
        if len(content) != 1 or content[0].tag != _MASTER_TAG:
            raise self.fail(annotation, f"{what} must hold one element {_MASTER_TAG}")
        element = content[0]
        unknown = sorted(set(element.attrib) - set(_MASTER_ATTRIBUTES))
        if unknown:
            raise self.fail(element, f"{what}: unknown attribute {unknown[0]!r} (known: "
                            f"{', '.join(_MASTER_ATTRIBUTES)})")
        master = MasterSettings()
        if element.get("stepSize") is not None:
            master.step_size = self._positive(element, "stepSize", element.get("stepSize"), what)
        master.algorithm = element.get("algorithm")
        if master.algorithm is not None and master.algorithm not in ALGORITHMS:
            raise self.fail(element, f"{what}: algorithm {master.algorithm!r} is not one of "
                            f"{', '.join(ALGORITHMS)}")
        if element.get("order") is not None:
            master.order = element.get("order").split()
            names = [c.name for c in structure.components]
            if not master.order:
                raise self.fail(element, f"{what}: order is empty (leave it out to let the orchestrator "
                                "choose)")
            for name in master.order:
                if name not in names:
                    raise self.fail(element, f"{what}: order names '{name}', which is not a component")
                if master.order.count(name) > 1:
                    raise self.fail(element, f"{what}: order names '{name}' twice")
        return master

    def _osp_step(self, annotation):
        for algorithm in annotation.iterfind(f"{{{OSP_NAMESPACE}}}Algorithm/{{{OSP_NAMESPACE}}}FixedStepAlgorithm"):
            text = algorithm.get("baseStepSize")
            if text is None:
                raise self.fail(algorithm, f"annotation {OSP_ANNOTATION}: FixedStepAlgorithm has no baseStepSize")
            return self._positive(algorithm, "baseStepSize", text, f"annotation {OSP_ANNOTATION}")
        return None


def _read(package, ssd_file):
    package.structure = _Reader(package).read(schema.parse(ssd_file, package.ssd_label))
    return package


@contextlib.contextmanager
def open_ssp(path, limits=None):
    """Open a system structure for reading; a context manager giving an :class:`SspPackage`.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.ssp`` archive (unpacked into a temporary folder, removed on exit), a folder
        holding ``SystemStructure.ssd``, or an ``.ssd`` file.  Of an archive only the SSD
        and the files it refers to are unpacked, when :meth:`SspPackage.resolve` is asked for them.
    limits : wmr_cosim.archive.UnpackLimits, optional
        Bounds on what unpacking the archive may write (default :data:`wmr_cosim.archive.DEFAULT_LIMITS`).

    Raises
    ------
    UserError
        One line naming the file and the problem: a missing file, not a zip archive, no
        ``SystemStructure.ssd``, a member path leaving the archive, a special file, a member
        beyond the unpack limits, malformed XML, a schema
        violation, a missing ``.ssv``, or a feature the orchestrator does not support.
    """
    path = Path(path)
    if path.is_dir():
        ssd_file = path / SSD_NAME
        if not ssd_file.is_file():
            raise UserError(f"{path}: the folder has no {SSD_NAME}")
        yield _read(SspPackage(path, path, "folder", limits=limits), ssd_file)
    elif not path.exists():
        raise UserError(f"{path}: no such file or folder")
    elif path.suffix.lower() == ".ssd":
        require_regular_file(path, "SSD")
        yield _read(SspPackage(path, path.parent, "ssd", limits=limits), path)
    else:
        with ZipArchive(path, limits=limits, kind="SSP archive") as archive, \
                tempfile.TemporaryDirectory(prefix="wmr_ssp_") as folder:
            if not archive.is_file(SSD_NAME):
                raise UserError(f"{path}: the archive has no {SSD_NAME}")
            package = SspPackage(path, folder, "archive", archive, limits)
            yield _read(package, archive.extract(SSD_NAME, folder))


def read_structure(path):
    """The :class:`SystemStructure` of an ``.ssp`` archive, folder or ``.ssd`` file (see :func:`open_ssp`)."""
    with open_ssp(path) as package:
        return package.structure


# -- writing ------------------------------------------------------------------------------------


def _sub(parent, qualified, **attributes):
    """A new child element ``qualified`` (e.g. ``"ssd:System"``) with the attributes that are not None."""
    prefix, _, name = qualified.partition(":")
    return etree.SubElement(parent, _tag(prefix, name), {k: v for k, v in attributes.items() if v is not None})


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
                     f"(one of {', '.join(_VALUE_TYPES)})")


def _units_element(parent, prefix, units, names):
    """``<prefix>:Units`` defining the units ``names`` (in the order of ``units``)."""
    element = _sub(parent, f"{prefix}:Units")
    for name in (n for n in units if n in names):
        definition = dict(units[name])
        unknown = set(definition) - set(_BASE_UNITS) - set(_UNIT_SCALING)
        if unknown:
            raise ValueError(f"unit {name!r}: {sorted(unknown)[0]!r} is not an SSP base unit "
                             f"({', '.join(_BASE_UNITS)}) nor factor/offset")
        attributes = {k: str(int(definition[k])) for k in _BASE_UNITS if definition.get(k, 0) != 0}
        attributes.update({k: _double(definition[k]) for k, default in _UNIT_SCALING.items()
                           if definition.get(k, default) != default})
        _sub(_sub(element, "ssc:Unit", name=name), "ssc:BaseUnit", **attributes)
    return element


def _parameter_set_element(parent, name, entries, units):
    """An ``ssv:ParameterSet`` (the root of an ``.ssv`` when ``parent`` is None)."""
    attributes = {"version": SSP_VERSION, "name": name}
    if parent is None:
        nsmap = {k: NAMESPACES[k] for k in ("ssv", "ssc")}
        element = etree.Element(_tag("ssv", "ParameterSet"), attributes, nsmap=nsmap)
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
    return _serialized(root, f"parameter set {name!r}", _check_ssv)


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
    etree.SubElement(ours, _MASTER_TAG, {k: v for k, v in attributes.items() if v is not None})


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
                if c.type not in _VALUE_TYPES:
                    raise ValueError(f"connector {component.name}.{c.name}: type {c.type!r} is not one of "
                                     f"{', '.join(_VALUE_TYPES)}")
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
    root = etree.Element(_tag("ssd", "SystemStructureDescription"),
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
    if structure.units:
        _units_element(root, "ssd", structure.units, set(structure.units))
    _default_experiment(root, structure)
    return _serialized(root, SSD_NAME, _check_ssd)


def _member(name):
    """The archive member a relative reference ``name`` stands for; ValueError if it leaves the archive."""
    path = _relative_path(name)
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
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            if isinstance(content, bytes):
                z.writestr(info, content)
            else:
                with open(content, "rb") as source, z.open(info, "w") as target:
                    shutil.copyfileobj(source, target)
