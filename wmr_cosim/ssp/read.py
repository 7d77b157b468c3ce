"""Reading SSP 1.0 system structures: ``.ssd`` and ``.ssv`` documents and ``.ssp`` archives.

:func:`open_ssp` checks each document against the official SSP 1.0 schemas first, then
turns it into the in-memory :class:`~wmr_cosim.ssp.model.SystemStructure`.  What the
orchestrator cannot run is refused with one clear line rather than ignored: nested
systems, signal dictionaries, connections to system connectors, transformations on
connections, parameter mappings, prefixed bindings, components other than FMUs.
"""

import contextlib
import math
import tempfile
from pathlib import Path

from lxml import etree

from ..archive import ZipArchive, require_regular_file
from ..core.errors import ParameterError, UserError, require_positive
from ..orchestrator.algorithms import ALGORITHMS
from . import schema
from .common import (
    BASE_UNITS,
    FMU_TYPE,
    MASTER_TAG,
    NAMESPACES,
    PARAMETER_SET_TYPE,
    SSD_NAME,
    UNIT_SCALING,
    VALUE_TYPES,
    check_ssd,
    check_ssv,
    relative_path,
    tag,
)
from .model import (
    MASTER_ANNOTATION,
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

__all__ = ["SspPackage", "open_ssp", "read_structure"]

_MASTER_ATTRIBUTES = ("stepSize", "algorithm", "order")


def _local(element):
    return etree.QName(element).localname


def _children(element):
    """The child elements of ``element`` (no comments or processing instructions)."""
    return list(element.iterchildren(etree.Element))


def _error(where, element, message):
    return UserError(f"{where} line {element.sourceline}: {message}")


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
        relative = relative_path(source)
        if relative is None:
            raise UserError(f"{self._origin}: {referrer} refers to {source!r}: only relative paths "
                            "inside the folder of the SSD are supported")
        path = self.root / relative
        if self._zip is not None:
            member = relative.as_posix()
            if not self._zip.is_file(member):
                raise UserError(f"{self._origin}: {referrer} refers to {source}, which is not in the archive")
            if member.lower().endswith(".fmu"):
                return _kept_fmu(self._zip, member, self.path)
            if not path.is_file():
                self._zip.extract(member, self.root)  # only what the system refers to is unpacked
            return path
        if not path.is_file():
            kind = "which is not a regular file" if path.exists() else "which does not exist"
            raise UserError(f"{self._origin}: {referrer} refers to {source}, {kind}")
        return path

# The FMUs of archives this process read, unpacked once per archive as it stands: a self-contained FMU is
# 3 MB, and a sweep reads its archive for every run. (ssp path, inode, size, mtime, ctime, member) -> file.
_KEPT_FMUS = {}
_KEPT_MOST = 64


def _kept_fmu(archive, member, ssp):
    """The FMU ``member`` of the open SSP ``archive`` (the file ``ssp``), unpacked into a folder of this process's."""
    import atexit
    import os
    import shutil

    stat = os.stat(ssp)
    key = (os.path.realpath(ssp), stat.st_ino, stat.st_size, stat.st_mtime_ns, stat.st_ctime_ns, member)
    path = _KEPT_FMUS.get(key)
    if path is not None and path.is_file():
        archive.check(member)  # the limits hold as for an unpacking
        return path
    if "root" not in _KEPT_FMUS:
        root = _KEPT_FMUS["root"] = Path(tempfile.mkdtemp(prefix="wmr_ssp_fmus_"))
        atexit.register(shutil.rmtree, root, True)
    path = archive.extract(member, tempfile.mkdtemp(dir=_KEPT_FMUS["root"]))
    _KEPT_FMUS[key] = path
    while len(_KEPT_FMUS) > _KEPT_MOST + 1:  # the oldest archives' go first
        oldest = next(k for k in _KEPT_FMUS if k != "root")
        shutil.rmtree(_KEPT_FMUS.pop(oldest).parent, ignore_errors=True)
    return path


class _Reader:
    """Turns a checked SSD element tree into a :class:`SystemStructure`."""

    def __init__(self, package):
        self.package = package
        self.where = package.ssd_label
        self.units = {}

    def fail(self, element, message):
        return _error(self.where, element, message)

    def read(self, root):
        check_ssd(root, self.where)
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
            definition = {k: int(base.get(k)) for k in BASE_UNITS if int(base.get(k, 0)) != 0}
            definition.update({k: float(base.get(k)) for k, default in UNIT_SCALING.items()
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
        if type_ not in VALUE_TYPES:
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
            check_ssv(parameter_set, where)
            return self._parameter_set(parameter_set, where) + (source,)
        content = [] if values is None else _children(values)
        if len(content) != 1 or content[0].tag != tag("ssv", "ParameterSet"):
            raise self.fail(element, f"{what} has neither a source nor one inline ssv:ParameterSet")
        return self._parameter_set(content[0], self.where) + (None,)

    def _parameter_set(self, element, where):
        entries = []
        for parameter in element.iterfind("ssv:Parameters/ssv:Parameter", NAMESPACES):
            name = parameter.get("name")
            value = _children(parameter)[0]
            type_ = SSP2_TYPES.get(_local(value), _local(value))
            if type_ not in VALUE_TYPES:
                raise _error(where, value, f"parameter '{name}' is of type {type_}, which is not supported")
            if any(e.name == name for e in entries):
                raise _error(where, parameter, f"parameter '{name}' is set twice in parameter set "
                             f"'{element.get('name')}'")
            unit = value.get("unit") if type_ == "Real" else None
            entries.append(ParameterValue(name, type_, VALUE_TYPES[type_](value.get("value")), unit))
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
        if len(content) != 1 or content[0].tag != MASTER_TAG:
            raise self.fail(annotation, f"{what} must hold one element {MASTER_TAG}")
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
