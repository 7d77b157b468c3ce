"""Checking FMUs and SSP archives without running any FMU code (``wmr-cosim validate``).

Every check reads files only: the archives' member lists, ``modelDescription.xml`` (with
fmpy's reader) and the SSP documents; no FMU library is loaded. Each check returns the
problems it finds as one-line texts, all of them rather than the first.

An FMU:

* fmpy's validation (:func:`fmpy.validate_fmu`: the FMI schema, variable names, the model
  structure, start values, causality and variability, units defined);
* an FMI 2.0 or FMI 3.0 co-simulation FMU with a binary for Linux x86-64
  (``binaries/linux64/<id>.so``, FMI 3.0: ``binaries/x86_64-linux/<id>.so``);
* every unit defined in ``UnitDefinitions`` whose name is an SI unit this project uses has
  the base-unit exponents of that name (``m/s`` is m s^-1);
* for this project's FMUs (those holding ``resources/wmr_cosim_build.json``): the interpreter
  loader is there (:func:`loader_problems`); a self-contained one carries the files of its
  interpreter and every module its code imports as it loads (:func:`bundle_problems`, reading
  the code's import statements from its entry module on); the summary says whether it is
  self-contained and the oldest glibc its binaries load on (from their symbol versions).

An SSP archive:

* ``SystemStructure.ssd``, every ``.ssv`` and every inline parameter set valid against the
  schemas of the SSP version each declares (SSP 1.0 or SSP 2.0);
* every ``source`` (FMUs, parameter files) present in the archive;
* every FMU in it checked as above;
* every connector of a component matching a variable of its FMU (causality, type, unit; types
  compare by kind, :func:`~wmr_cosim.ssp.model.type_kind`: SSP 2.0's Float64 is FMI 2.0's Real);
* every connection resolved: both elements and connectors exist, it goes from an output to an
  input, the types are equal, and the units are equal where both ends declare one; every input
  fed at most once;
* every parameter binding resolved: each value names a variable of the FMU that a binding
  may set (a parameter or an input), of a matching type and, where both declare one, unit.
"""

import ast
import io
import json
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from fmpy import read_model_description
from fmpy.model_description import ValidationError
from fmpy.validation import validate_fmu as fmpy_validate_fmu
from lxml import etree

from .components.loader import MANIFEST_MEMBER, real_library_name
from .components.loader.bundle import FOLDER as BUNDLE_FOLDER
from .components.loader.bundle import MANIFEST as BUNDLE_MANIFEST
from .components.loader.elf import cut_short, oldest_glibc
from .components.record import FINGERPRINT_MEMBER
from .components.interface import UNITS
from .archive import checked_members
from .core.errors import UserError
from .ssp import schema
from .ssp.common import NAMESPACES, SSD_NAME, relative_path
from .ssp.model import type_kind

__all__ = ["Report", "artefacts", "validate", "validate_fmu", "validate_ssp", "loader_problems", "bundle_problems",
           "imported_modules",
           "LINUX64", "LOADER_CONFIG", "LOADER_KEYS"]

LINUX64 = "binaries/linux64"
BINARIES = {"2.0": LINUX64, "3.0": "binaries/x86_64-linux"}  # FMI version -> the folder of the Linux x86-64 binary
LOADER_CONFIG = MANIFEST_MEMBER  # written by the builder beside the loader
LOADER_KEYS = ("libpython", "python")
KINDS = {".fmu": "FMU", ".ssp": "SSP"}

_BASE_UNIT_FIELDS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# Types a binding value may have for each FMU variable type (SSP 1.0: an Integer value fits a Real).
_BINDABLE = {"Real": ("Real", "Integer"), "Integer": ("Integer",), "Enumeration": ("Integer", "Enumeration"),
             "Boolean": ("Boolean",), "String": ("String",)}
_VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Float64", "Int32")


@dataclass
class Report:
    """What :func:`validate` found in one file: its problems, and a summary when there are none."""

    path: Path
    problems: list = field(default_factory=list)
    summary: str = ""


def artefacts(path):
    """The FMU and SSP files ``path`` names: itself, or the ``*.fmu`` and ``*.ssp`` files of a folder.

    Raises
    ------
    UserError
        If ``path`` does not exist, is not an ``.fmu`` or ``.ssp`` file, or is a folder holding none.
    """
    path = Path(path)
    if path.is_dir():
        found = sorted(p for p in path.iterdir() if p.suffix.lower() in KINDS and p.is_file())
        if not found:
            raise UserError(f"{path}: the folder holds no .fmu or .ssp file")
        return found
    if not path.exists():
        raise UserError(f"{path}: no such file or folder")
    if path.suffix.lower() not in KINDS:
        raise UserError(f"{path}: not an FMU or SSP archive (the name must end in .fmu or .ssp)")
    return [path]


def validate(path):
    """Check one FMU or SSP archive (by its suffix); a :class:`Report`."""
    path = Path(path)
    if KINDS.get(path.suffix.lower()) == "SSP":
        return validate_ssp(path)
    return validate_fmu(path)


# -- FMUs -----------------------------------------------------------------------------------------


def _zip_members(data, what):
    """``(ZipFile, set of member names)``, or raise ValueError with the problem: not a zip archive, or one
    that ``run`` refuses to unpack (:func:`wmr_cosim.archive.checked_members`: absolute or '..' paths,
    links and devices, a name twice)."""
    try:
        archive = zipfile.ZipFile(data)
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise ValueError(f"not a zip archive, so not an {what} ({e})") from None
    try:
        checked_members(archive, "-")
    except UserError as e:
        archive.close()
        raise ValueError(str(e).split(": ", 1)[1]) from None
    return archive, set(archive.namelist())


def loader_problems(names, model_identifier, read, binaries=LINUX64):
    """Problems of the interpreter loader in an FMU of this project.

    The FMU's ``binaries/linux64/<id>.so`` is the loader, which finds a shared libpython and
    opens pythonfmu's library ``binaries/linux64/<id>_pythonfmu.so``; what it found at build
    time is in ``resources/wmr_cosim_loader.json``, with the keys of :data:`LOADER_KEYS`.

    Parameters
    ----------
    names : set of str
        The members of the FMU archive.
    model_identifier : str
    read : callable
        ``read(member)`` gives the bytes of a member.
    binaries : str
        The folder of the binaries (:data:`BINARIES` of the FMU's FMI version).
    """
    library = f"{binaries}/{real_library_name(model_identifier)}"
    if library not in names and LOADER_CONFIG not in names:
        return [f"no interpreter loader (neither {library} nor {LOADER_CONFIG}): the FMU runs only in a host "
                "process that has already loaded libpython"]
    problems = []
    if library not in names:
        problems.append(f"interpreter loader: no {library} (pythonfmu's library, which the loader opens)")
    if LOADER_CONFIG not in names:
        problems.append(f"interpreter loader: no {LOADER_CONFIG} (where the loader finds libpython)")
        return problems
    try:
        config = json.loads(read(LOADER_CONFIG))
    except ValueError as e:
        return problems + [f"{LOADER_CONFIG}: not JSON ({e})"]
    if not isinstance(config, dict):
        return problems + [f"{LOADER_CONFIG}: not a JSON object"]
    problems += [f"{LOADER_CONFIG}: no key '{key}'" for key in LOADER_KEYS if key not in config]
    return problems


def _bundle_manifest(names, read, binaries):
    """The manifest of the interpreter the FMU carries (loader/bundle.py), or None for an FMU without one."""
    member = f"{binaries}/{BUNDLE_FOLDER}/{BUNDLE_MANIFEST}"
    if member not in names:
        return None
    try:
        manifest = json.loads(read(member))
    except ValueError:
        return {}
    return manifest if isinstance(manifest, dict) else {}


def _module_imports(tree):
    """The modules a module's top level imports (not in functions, nor in ``try`` blocks that catch ImportError):
    ``(level, module, names)`` for each import statement."""
    found = []

    def visit(statements):
        for node in statements:
            if isinstance(node, ast.Import):
                found.extend((0, alias.name, ()) for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                found.append((node.level, node.module or "", tuple(a.name for a in node.names)))
            elif isinstance(node, ast.Try):
                optional = any(isinstance(h.type, ast.Name) and h.type.id in ("ImportError", "ModuleNotFoundError")
                               for h in node.handlers)
                if not optional:
                    visit(node.body)
                visit(node.orelse)
                visit(node.finalbody)
            elif isinstance(node, (ast.If, ast.With)):
                visit(node.body)
                visit(getattr(node, "orelse", []))
    visit(tree.body)
    return found


def imported_modules(names, read):
    """The modules outside the FMU that its code imports as it loads: from its entry module
    (``resources/slavemodule.txt``), following the FMU's own modules in ``resources/``; sorted names."""
    own = {}
    for name in names:
        if name.startswith("resources/") and name.endswith(".py"):
            parts = PurePosixPath(name[len("resources/"):]).with_suffix("").parts
            if parts[-1] == "__init__":
                own[".".join(parts[:-1])] = (name, True)
            else:
                own[".".join(parts)] = (name, False)
    try:
        entry = read("resources/slavemodule.txt").decode().strip()
    except KeyError:
        return []
    seen, outside, queue = set(), set(), [entry]
    while queue:
        module = queue.pop()
        if module in seen or module not in own:
            continue
        seen.add(module)
        member, package = own[module]
        try:
            tree = ast.parse(read(member))
        except SyntaxError:
            continue
        base = module if package else module.rpartition(".")[0]
        for level, target, items in _module_imports(tree):
            if level:
                anchor = base
                for _ in range(level - 1):
                    anchor = anchor.rpartition(".")[0]
                target = f"{anchor}.{target}" if target else anchor
            candidates = [target] + [f"{target}.{item}" for item in items]
            for candidate in candidates:
                if candidate in own:
                    queue.append(candidate)
            parents = [".".join(target.split(".")[:i]) for i in range(1, target.count(".") + 2)]
            for name in parents:
                if name in own:
                    queue.append(name)
                elif name and name.split(".")[0] not in {m.split(".")[0] for m in own}:
                    outside.add(name)
    return sorted(outside)


def bundle_problems(names, read, binaries):
    """Problems of the interpreter a self-contained FMU carries: its files, and every module its code imports."""
    manifest = _bundle_manifest(names, read, binaries)
    if manifest is None:
        return []
    folder = f"{binaries}/{BUNDLE_FOLDER}"
    if not manifest or not all(key in manifest for key in ("python", "libpython", "path", "modules")):
        return [f"{folder}/{BUNDLE_MANIFEST}: not the manifest of an interpreter (keys python, libpython, path, "
                "modules)"]
    problems = [f"the interpreter it carries: no {folder}/{member}"
                for member in [manifest["libpython"], *manifest.get("preload", ()), manifest["path"][0]]
                if f"{folder}/{member}" not in names]
    carried = set(manifest.get("frozen", ())) | set(manifest.get("builtin", ()))
    archive = f"{folder}/{manifest['path'][0]}"
    if archive in names:
        try:
            inner = set(zipfile.ZipFile(io.BytesIO(read(archive))).namelist())
        except zipfile.BadZipFile:
            return problems + [f"{archive}: not a zip archive"]
        for module in manifest["modules"]:
            stem = module.replace(".", "/")
            if f"{stem}.pyc" in inner or f"{stem}/__init__.pyc" in inner or any(
                    n.startswith(f"{folder}/lib-dynload/{module}.") for n in names):
                carried.add(module)
            else:
                problems.append(f"the interpreter it carries: module {module} is in its manifest but not in it")
    missing = [m for m in imported_modules(names, read) if m not in carried]
    if missing:
        problems.append(f"its code imports {', '.join(missing)}, which the interpreter it carries does not hold")
    return problems


def _unit_problems(md):
    problems = []
    for unit in md.unitDefinitions:
        expected = UNITS.get(unit.name)
        if expected is None or unit.baseUnit is None:
            continue
        declared = {k: getattr(unit.baseUnit, k) for k in _BASE_UNIT_FIELDS if getattr(unit.baseUnit, k)}
        if declared != expected or unit.baseUnit.factor != 1.0 or unit.baseUnit.offset != 0.0:
            problems.append(f"unit '{unit.name}': BaseUnit {declared or 'dimensionless'} does not match its name "
                            f"({expected or 'dimensionless'})")
    return problems


# A structured variable name (FMI 2.0 section 2.2.9, FMI 3.0 section 2.4.7.5) of plain identifiers:
# the grammar fmpy checks names against less its quoted identifiers, a regular language. fmpy
# parses every name with an Earley parser, a millisecond each.
_PLAIN = r"[A-Za-z_][A-Za-z_0-9]*(?:\[[0-9]+(?:,[0-9]+)*\])?"
_PLAIN_IDENTIFIER = rf"{_PLAIN}(?:\.{_PLAIN})*"
PLAIN_STRUCTURED_NAME = re.compile(rf"{_PLAIN_IDENTIFIER}|der\({_PLAIN_IDENTIFIER}(?:,[0-9]+)?\)")


def _fmpy_problems(fmu, archive, md):
    """What :func:`fmpy.validate_fmu` finds in ``fmu`` (its path as a string, or a file object).

    Where the names are structured and every one is plain (:data:`PLAIN_STRUCTURED_NAME`), fmpy's
    grammar accepts them all, and this is fmpy's ``validate_fmu`` without its check of the names:
    the same list, 90 ms sooner for the planner's 84 names. Any other name is fmpy's to judge.
    """
    if md is None or md.variableNamingConvention == "flat" or not all(
            PLAIN_STRUCTURED_NAME.fullmatch(v.name) for v in md.modelVariables):
        return fmpy_validate_fmu(fmu)
    problems = []
    if isinstance(fmu, str):  # fmpy checks the member paths of a file, as here
        problems += [f'The file path "{info.orig_filename}" contains a backslash.'
                     for info in archive.filelist if "\\" in info.orig_filename]
    try:
        read_model_description(fmu, validate=True, validate_variable_names=False, validate_model_structure=True)
    except ValidationError as e:
        problems = e.problems  # fmpy's list replaced, as fmpy's is
    except Exception as e:
        problems = [str(e)]
    return problems


def _fmu_problems(fmu):
    """``(problems, model description or None)`` of an FMU: a path, or the bytes of one (inside an SSP)."""
    fresh = (lambda: io.BytesIO(fmu)) if isinstance(fmu, bytes) else (lambda: str(fmu))
    try:
        archive, names = _zip_members(fresh(), "FMU")
    except ValueError as e:
        return [str(e)], None
    with archive:
        if "modelDescription.xml" not in names:
            return ["no modelDescription.xml"], None
        try:
            md, unread = read_model_description(fresh(), validate=False), None
        except Exception as e:  # an XML that fmpy cannot read at all: fmpy's validation says why
            md, unread = None, e
        problems = [f"modelDescription.xml: {p}" for p in _fmpy_problems(fresh(), archive, md)]
        if md is None:
            return problems or [f"modelDescription.xml: {unread}"], None
        if md.fmiVersion not in BINARIES:
            return problems + [f"FMI {md.fmiVersion}: wmr-cosim checks and runs FMI 2.0 and FMI 3.0 FMUs"], md
        if md.coSimulation is None:
            return problems + ["no co-simulation interface: wmr-cosim runs co-simulation FMUs"], md
        identifier = md.coSimulation.modelIdentifier
        folder = BINARIES[md.fmiVersion]
        binary = f"{folder}/{identifier}.so"
        if binary not in names:
            problems.append(f"no binary for {folder.split('/')[1]} ({binary})")
        for member in sorted(n for n in names if n.startswith(f"{folder}/") and (n.endswith(".so") or ".so." in n)):
            data = archive.read(member)
            cut = cut_short(data) if data[:4] == b"\x7fELF" or member == binary else None
            if cut:  # a host that loads it dies of a SIGBUS
                problems.append(f"{member} is {cut}")
        problems += _unit_problems(md)
        if FINGERPRINT_MEMBER in names:  # this project's FMU
            problems += loader_problems(names, identifier, archive.read, folder)
            problems += bundle_problems(names, archive.read, folder)
            problems += _guid_problems(md, archive.read)
    return problems, md


def _guid_problems(md, read):
    """The GUID the model description declares against the one the FMU was built with (its loader's)."""
    try:
        record = json.loads(read(FINGERPRINT_MEMBER))
    except (KeyError, ValueError):
        return [f"{FINGERPRINT_MEMBER}: not JSON"]
    built = record.get("guid") if isinstance(record, dict) else None
    if built is not None and built != md.guid:
        instantiate = "fmi2Instantiate" if md.fmiVersion == "2.0" else "fmi3InstantiateCoSimulation"
        return [f"modelDescription.xml declares GUID {md.guid}, but the FMU was built with GUID {built}: "
                f"its binary refuses {instantiate}"]
    return []


def _fmu_summary(md):
    count = lambda causality: sum(v.causality == causality for v in md.modelVariables)  # noqa: E731
    return (f"FMI {md.fmiVersion} co-simulation FMU {md.coSimulation.modelIdentifier}, {count('input')} inputs, "
            f"{count('output')} outputs, {count('parameter')} parameters")


def _elf_files(archive, names, folder):
    """The bytes of the whole ELF shared libraries in ``folder`` of the FMU ``archive`` (others are skipped:
    :func:`_fmu_problems` names them)."""
    for name in sorted(names):
        if name.startswith(f"{folder}/") and (name.endswith(".so") or ".so." in name):
            data = archive.read(name)
            if cut_short(data) is None:
                yield data


def loader_note(path):
    """Which interpreter the FMU's loader takes in a host without Python, and the oldest glibc its binaries load
    on; "" for an FMU without a loader."""
    try:
        with zipfile.ZipFile(path) as z:
            config = json.loads(z.read(LOADER_CONFIG))
            names = set(z.namelist())
            folder = PurePosixPath(config.get("library", f"{LINUX64}/x")).parent.as_posix()
            manifest = _bundle_manifest(names, z.read, folder)
            glibc = oldest_glibc(_elf_files(z, names, folder))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return ""
    needs = f"; its binaries need glibc {glibc} or newer" if glibc else ""
    if manifest:
        return (f"; self-contained: it carries Python {manifest.get('python')} with the {len(manifest.get('modules', ()))} "
                f"modules its code imports, for hosts without Python{needs}")
    recorded = str(config.get("libpython", ""))
    here = "present here" if recorded and Path(recorded).is_file() else "not on this machine"
    return (f"; in a host without Python it loads $WMR_COSIM_LIBPYTHON, else {recorded} ({here}), "
            f"else {Path(recorded).name} from the dynamic linker's path{needs}")


def validate_fmu(path):
    """Check the FMU at ``path``; a :class:`Report`."""
    path = Path(path)
    problems, md = _fmu_problems(path)
    return Report(path, problems, "" if problems else _fmu_summary(md) + loader_note(path))


# -- SSP archives ---------------------------------------------------------------------------------


def _parser():
    return etree.XMLParser(resolve_entities=False, load_dtd=False, no_network=True)  # untrusted input


def _q(qualified):
    prefix, _, name = qualified.partition(":")
    return f"{{{NAMESPACES[prefix]}}}{name}"


def _a(word):
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def _local(element):
    return etree.QName(element).localname


class _SspCheck:
    """The checks of one SSP archive; ``problems`` collects their findings."""

    def __init__(self, archive, names):
        self.archive = archive
        self.names = names
        self.problems = []
        self.fmus = {}  # member -> model description (None if unreadable)
        self.counts = (0, 0)  # components, connections
        self.version = None  # of the SSD

    def problem(self, where, element, text):
        line = f" line {element.sourceline}" if element is not None and element.sourceline else ""
        self.problems.append(f"{where}{line}: {text}")

    def parse(self, member):
        try:
            return etree.fromstring(self.archive.read(member), _parser())
        except etree.XMLSyntaxError as e:
            self.problems.append(f"{member} line {e.lineno}: not well-formed XML: {' '.join(str(e.msg).split())}")
            return None

    def schema(self, document, name, where):
        for line, message in schema.errors(document, name):
            self.problems.append(f"{where} line {line}: {message}")

    def member(self, source, element, who):
        """The archive member ``source`` (relative to the SSD) refers to, or None with a problem."""
        relative = relative_path(source)
        if relative is None:
            self.problem(SSD_NAME, element, f"{who} refers to {source!r}, which is not a relative path inside "
                         "the archive")
            return None
        member = relative.as_posix()
        if member not in self.names:
            self.problem(SSD_NAME, element, f"{who} refers to {source}, which is not in the archive")
            return None
        return member

    def model_description(self, member):
        if member not in self.fmus:
            problems, md = _fmu_problems(self.archive.read(member))
            self.problems += [f"{member}: {p}" for p in problems]
            self.fmus[member] = md
        return self.fmus[member]

    def run(self):
        root = self.parse(SSD_NAME)
        if root is None:
            return
        self.version = root.get("version")
        self.schema(root, schema.SSD_SCHEMA, SSD_NAME)
        checked_elsewhere = (_q("ssd:Component"), _q("ssd:ParameterBinding"))
        for element in root.iter():
            if isinstance(element.tag, str) and element.get("source") is not None and element.tag not in checked_elsewhere:
                name = element.get("name")
                self.member(element.get("source"), element, f"{_local(element)} '{name}'" if name else _local(element))
        system = root.find("ssd:System", NAMESPACES)
        if system is None:
            return
        components = {}
        for component in system.iterfind("ssd:Elements/ssd:Component", NAMESPACES):
            components[component.get("name")] = (component, self.component(component))
        self.connections(system, components)
        self.counts = (len(components), len(system.findall("ssd:Connections/ssd:Connection", NAMESPACES)))

    def component(self, element):
        """Check one component; its FMU's variables by name (None if the FMU cannot be read)."""
        name = element.get("name")
        who = f"component '{name}'"
        member = self.member(element.get("source", ""), element, who)
        md = self.model_description(member) if member and member.lower().endswith(".fmu") else None
        variables = None if md is None else {v.name: v for v in md.modelVariables}
        for connector in element.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES):
            self.connector(connector, who, variables)
        for binding in element.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES):
            self.binding(binding, who, variables)
        return variables

    def connector(self, connector, who, variables):
        if variables is None:
            return
        name, kind = connector.get("name"), connector.get("kind")
        var = variables.get(name)
        if var is None:
            self.problem(SSD_NAME, connector, f"{who}: connector '{name}' matches no variable of its FMU")
            return
        if kind in ("input", "output", "parameter", "calculatedParameter") and var.causality != kind:
            self.problem(SSD_NAME, connector, f"{who}: connector '{name}' is declared {kind} but the FMU variable "
                         f"is {var.causality}")
        typed = next((c for c in connector if isinstance(c.tag, str) and c.tag.startswith(f"{{{NAMESPACES['ssc']}}}")),
                     None)
        if typed is not None:
            if type_kind(_local(typed)) != type_kind(var.type):
                self.problem(SSD_NAME, connector, f"{who}: connector '{name}' is {_local(typed)} but the FMU variable "
                             f"is {var.type}")
            unit = typed.get("unit")
            if unit and var.unit and unit != var.unit:
                self.problem(SSD_NAME, connector, f"{who}: connector '{name}' has unit {unit} but the FMU variable "
                             f"has unit {var.unit}")

    def binding(self, binding, who, variables):
        source = binding.get("source")
        if source is not None:
            member = self.member(source, binding, f"parameter binding of {who}")
            if member is None:
                return
            where, parameter_set = member, self.parse(member)
            if parameter_set is None:
                return
            self.schema(parameter_set, schema.SSV_SCHEMA, member)
        else:
            where = SSD_NAME
            parameter_set = binding.find("ssd:ParameterValues/ssv:ParameterSet", NAMESPACES)
            if parameter_set is None:
                return  # the SSD schema check has reported what is there instead
            self.schema(parameter_set, schema.SSV_SCHEMA, SSD_NAME)
        if variables is None or binding.find("ssd:ParameterMapping", NAMESPACES) is not None:
            return  # names through a mapping are not resolved here
        prefix = binding.get("prefix", "")
        for parameter in parameter_set.iterfind("ssv:Parameters/ssv:Parameter", NAMESPACES):
            name = prefix + (parameter.get("name") or "")
            value = next((c for c in parameter if isinstance(c.tag, str) and _local(c) in _VALUE_TYPES), None)
            var = variables.get(name)
            text = f"{who}: parameter '{name}'"
            if var is None:
                self.problem(where, parameter, f"{text} matches no variable of its FMU")
            elif var.causality not in ("parameter", "input"):
                self.problem(where, parameter, f"{text} sets {_a(var.causality)}, which a binding cannot set")
            elif value is not None and type_kind(_local(value)) not in _BINDABLE.get(type_kind(var.type),
                                                                                   (var.type,)):
                self.problem(where, parameter, f"{text} is given as {_local(value)} but the FMU variable is {var.type}")
            elif value is not None and value.get("unit") and var.unit and value.get("unit") != var.unit:
                self.problem(where, parameter, f"{text} has unit {value.get('unit')} but the FMU variable has unit "
                             f"{var.unit}")

    def connections(self, system, components):
        system_connectors = {c.get("name") for c in system.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES)}
        fed = {}
        for connection in system.iterfind("ssd:Connections/ssd:Connection", NAMESPACES):
            ends = [(connection.get(f"{end}Element"), connection.get(f"{end}Connector")) for end in ("start", "end")]
            text = "connection " + " -> ".join(f"{e}.{c}" if e else f"{c}" for e, c in ends)
            resolved = []
            for (element_name, connector_name), causality in zip(ends, ("output", "input")):
                resolved.append(self.end(connection, text, element_name, connector_name, causality, components,
                                         system_connectors))
            target = ends[1]
            if target in fed:
                self.problem(SSD_NAME, connection, f"{text}: {'.'.join(filter(None, target))} is already fed by "
                             f"{fed[target]}")
            fed[target] = ".".join(filter(None, ends[0]))
            if None in resolved:
                continue
            (start_var, start_unit), (end_var, end_unit) = resolved
            if type_kind(start_var.type) != type_kind(end_var.type):
                self.problem(SSD_NAME, connection, f"{text}: joins {start_var.type} to {end_var.type}")
            elif start_unit and end_unit and start_unit != end_unit:
                self.problem(SSD_NAME, connection, f"{text}: joins unit {start_unit} to unit {end_unit}")

    def end(self, connection, text, element_name, connector_name, causality, components, system_connectors):
        """``(FMU variable, declared unit)`` of one end, or None (a system connector, or a problem reported)."""
        if element_name is None:
            if connector_name not in system_connectors:
                self.problem(SSD_NAME, connection, f"{text}: the system declares no connector '{connector_name}'")
            return None
        if element_name not in components:
            self.problem(SSD_NAME, connection, f"{text}: there is no component '{element_name}'")
            return None
        element, variables = components[element_name]
        connector = next((c for c in element.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES)
                          if c.get("name") == connector_name), None)
        if connector is None:
            self.problem(SSD_NAME, connection, f"{text}: component '{element_name}' declares no connector "
                         f"'{connector_name}'")
            return None
        if variables is None:
            return None
        var = variables.get(connector_name)
        if var is None:
            return None  # reported with the connector
        if var.causality != causality:
            self.problem(SSD_NAME, connection, f"{text}: {element_name}.{connector_name} must be an {causality}, "
                         f"it is {_a(var.causality)}")
            return None
        typed = next((c for c in connector if isinstance(c.tag, str) and c.get("unit")), None)
        return var, (typed.get("unit") if typed is not None else None) or var.unit


def validate_ssp(path):
    """Check the SSP archive at ``path``; a :class:`Report`."""
    path = Path(path)
    try:
        archive, names = _zip_members(path, "SSP archive")
    except ValueError as e:
        return Report(path, [str(e)])
    with archive:
        if SSD_NAME not in names:
            return Report(path, [f"no {SSD_NAME}"])
        check = _SspCheck(archive, names)
        check.run()
    if check.problems:
        return Report(path, check.problems)
    components, connections = check.counts
    return Report(path, [], f"SSP {check.version}, {components} components of {len(check.fmus)} FMUs, "
                            f"{connections} connections")
