"""Packing the components as FMI 2.0 co-simulation FMUs with pythonfmu, and as FMI 3.0 ones with pythonfmu3.

Both are made from the same declarations and blocks: an FMU of either version carries the
core, the declaration, :mod:`.interface`, :mod:`.fmu_slave` and its version's glue
(:mod:`.fmi2` or :mod:`.fmi3`).  The FMI 3.0 FMUs have the same file names as the FMI 2.0
ones; ``wmr-cosim build`` puts them in the subfolder ``fmi3`` of its output folder.

An FMU carries its own copy of the code it runs, so that it loads in any host with a
Python 3 interpreter and nothing else installed: the slave module, the core math and
the FMI glue (standard library and the pythonfmu files pythonfmu embeds itself).
That copy travels as a package whose name is unique to its content,
``_wmr_<component>_<first 12 hex digits of the fingerprint>``, not as ``wmr_cosim``:
every FMU in a process shares Python's table of modules, so a host that has wmr-cosim
installed (our own orchestrator, a notebook) still runs the FMU's code, and two builds
of one component (other versions, other defaults) loaded into one process each run
their own.  The shipped modules import each other relatively; the slave module,
``components/<name>_fmu/wmr_<name>.py``, is written here from the component's declaration.

pythonfmu's entry module (``resources/<slavemodule.txt>.py``) is named the same way,
``wmr_<component>_<12 hex digits>``: pythonfmu imports it by that name, so a shared name
would hand the second build the first one's module.  It only imports the slave class
(see :func:`_entry_module` for why it must hold nothing more).

The host does not load pythonfmu's library directly: the FMU's binary
``binaries/linux64/<model>.so`` is the loader of :mod:`.loader`, compiled here for each
FMU, which brings a Python interpreter into hosts that have none and turns refused
calls into ``fmi2Error``; pythonfmu's library sits beside it as ``<model>_pythonfmu.so``.
Without a C compiler (or a shared libpython) the FMU keeps pythonfmu's library alone,
which runs only in Python hosts, and :func:`build_fmu` says so.

A build is skipped when the FMU on disk was built from exactly the same files (a
fingerprint of the staged sources, the loader, the pythonfmu version and the options
is kept inside the FMU as ``resources/wmr_cosim_build.json``, with the GUID its model
description declares, which the loader also holds and checks at ``fmi2Instantiate``).
FMUs are written to a temporary name and renamed when complete.
"""

import contextlib
import hashlib
import html
import json
import os
import shutil
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..fileio import atomic_write
from . import loader
from .interface import unit_label
from .loader import bundle
from .record import FINGERPRINT_MEMBER, build_record
from .registry import COMPONENTS

__all__ = ["COMPONENTS", "BuildResult", "build_fmu", "build_all", "fmu_path", "fingerprint_of", "fingerprint_in",
           "build_record", "FINGERPRINT_MEMBER"]

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # wmr_cosim/


def _folder(component):
    return PACKAGE_DIR / "components" / f"{component.name}_fmu"


def _runtime_package(component, fingerprint):
    """The package the FMU's code travels in: unique to the FMU's content (module docstring)."""
    return f"_wmr_{component.name}_{fingerprint[:12]}"


def _entry_module_name(component, fingerprint):
    """pythonfmu's slave module (``resources/slavemodule.txt``), unique like the package."""
    return f"{component.model_name}_{fingerprint[:12]}"


FMI_VERSIONS = (2, 3)
FMI3_FOLDER = "fmi3"  # of an output folder: where the FMI 3.0 FMUs and their SSP go


def _options(component, fmi=2):
    # A sampled component accepts only whole multiples of its sampling period as communication step.
    state = "FMUstate" if fmi == 2 else "FMUState"
    return {"canHandleVariableCommunicationStepSize": not component.sampled,
            f"canGetAndSet{state}": True, f"canSerialize{state}": True}


def _library(fmi):
    """The pythonfmu of FMI version ``fmi`` as installed, the one that builds: (module, name).

    A process that ran pythonfmu FMUs may hold, under the same name, the copy of the package that
    one of them carries in its resources folder (pythonfmu's library puts that folder first in
    ``sys.path`` when it instantiates the FMU).  That copy has no binaries to put into an FMU, and
    its folder may be gone: it is set aside for the installed package, which every FMU loaded
    after it runs on too (FMUs share one module table per process).
    """
    import importlib

    name = "pythonfmu" if fmi == 2 else "pythonfmu3"
    module = sys.modules.get(name) or importlib.import_module(name)
    if not _builds(module):
        module = _import_installed(name)
    return module, name


def _builds(module):
    """Whether the pythonfmu package ``module`` has the binaries its builder copies into an FMU."""
    file = getattr(module, "__file__", None)
    return bool(file) and (Path(file).parent / "resources" / "binaries").is_dir()


def _import_installed(name):
    """Import the installed distribution of the package ``name`` in place of the one in ``sys.modules``."""
    from importlib import machinery, metadata, util

    try:
        location = metadata.distribution(name).locate_file("")
    except metadata.PackageNotFoundError:
        raise ImportError(f"{name} is not installed: it builds the FMUs") from None
    spec = machinery.PathFinder.find_spec(name, [str(location)])
    if spec is None:
        raise ImportError(f"{name} is not installed in {location}: it builds the FMUs")
    for key in [k for k in sys.modules if k == name or k.startswith(f"{name}.")]:
        del sys.modules[key]
    module = util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not _builds(module):
        raise ImportError(f"{name} in {location} has no binaries to build FMUs with")
    return module


@dataclass(frozen=True)
class BuildResult:
    path: Path
    built: bool  # False: the FMU on disk was already up to date
    warning: str | None = None  # set when the FMU lacks the interpreter loader, and why
    self_contained: bool = False  # it carries its interpreter (loader/bundle.py)
    note: str | None = None  # why an FMU asked to carry its interpreter uses the machine's instead

    def kind(self):
        """What the FMU needs of a host's machine, in a few words."""
        if self.self_contained:
            return "self-contained: carries its Python"
        if self.warning:
            return "runs only in hosts that run Python"
        return "uses the machine's Python"


def fmu_path(out_dir, name):
    """Where ``build`` puts the FMU of component ``name``."""
    return Path(out_dir) / f"{COMPONENTS[name].model_name}.fmu"


def _shipped_files(component, fmi=2):
    """(source path, path inside the runtime package) of every module the FMU needs."""
    files = [(PACKAGE_DIR / "core" / f.name, f"core/{f.name}") for f in sorted((PACKAGE_DIR / "core").glob("*.py"))]
    files += [
        (PACKAGE_DIR / "components" / "__init__.py", "components/__init__.py"),
        (PACKAGE_DIR / "components" / "interface.py", "components/interface.py"),
        (PACKAGE_DIR / "components" / f"fmi{fmi}.py", f"components/fmi{fmi}.py"),
        (PACKAGE_DIR / "components" / "fmu_slave.py", "components/fmu_slave.py"),
        (_folder(component) / "__init__.py", f"components/{_folder(component).name}/__init__.py"),
        (_folder(component) / "component.py", f"components/{_folder(component).name}/component.py"),
    ]
    return files


# Names staged before the fingerprint is known; the fingerprint is taken over that stage.
_UNNAMED = "0" * 64


def _bundle_path_lines(fmi):
    """What an entry module of a self-contained FMU runs first: the bundle's modules at the end of ``sys.path``.

    The first FMU in a process without Python starts its interpreter on its own bundle; every later one
    runs on that interpreter (never a second one) and adds its bundle's modules after the others, where
    the interpreter is of its version (the bytecode and extension modules are of one version only).
    In a host that runs Python they come after the host's own, which win."""
    folder = f"binaries/{loader.PLATFORM_FOLDERS[fmi]}/{bundle.FOLDER}"
    version = tuple(sys.version_info[:2])
    return ("import os as _os, sys as _sys\n"
            f"if _sys.version_info[:2] == {version!r}:  # the bundle's version\n"
            f"    for _entry in {bundle.module_path()!r}:\n"
            f"        _entry = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), '..', {folder!r}, _entry)\n"
            "        if _os.path.normpath(_entry) not in _sys.path:\n"
            "            _sys.path.append(_os.path.normpath(_entry))\n")


def _entry_module(component, package, bundled=False):
    """The text of pythonfmu's slave module: it imports the slave class and binds nothing else.

    pythonfmu 0.7 (``findClass`` in PySlaveInstance.cpp) imports this module once per process
    and then, at every ``fmi2Instantiate``, runs its text again with the module's globals and
    fresh locals; it looks for a class with a base named ``Fmi2Slave`` among those locals and
    fetches the class of that name (of the name ``""`` if there is none) from the module.  For
    every class in those locals it keeps, never released, a list of the class's bases and their
    names (about 1 kB); a class defined in this text is moreover made anew for every instance
    and kept alive by that list: about 10 kB per instance, 50 kB per run of the paper case
    (benchmarks/notes/memory.md).  So
    the text binds the class as a global (``global`` makes the import do that also when it runs
    with separate locals), leaves the locals without a class, and files the class under ``""``.
    pythonfmu also releases, at every instantiation, one reference to this module's globals
    that it never took; ``hold_namespace`` keeps one in its place.
    """
    slave = f"{package}.components.{_folder(component).name}.{component.model_name}"
    name = component.slave_class_name
    return (f'"""pythonfmu\'s entry to the {component.model_name} FMU: the slave class {name} of {slave}.\n\n'
            "pythonfmu runs this text again at every fmi2Instantiate: it must leave no class in its\n"
            'locals (wmr_cosim.components.build._entry_module says why).\n"""\n\n'
            + (_bundle_path_lines(2) + "\n" if bundled else "") +
            f"global {name}\nfrom {slave} import {name}\n\n"
            f'globals()[""] = {name}  # where pythonfmu looks when the locals hold no class\n'
            f"{name}.hold_namespace(globals())\n")


def _entry_module_fmi3(component, package, bundled=False):
    """The text of pythonfmu3's entry module: the component's slave class.

    pythonfmu3 imports it once per process and finds the class by its text, a ``class`` line
    with a base named ``Fmi3Slave`` (``findClassName`` in its PySlaveInstance.cpp)."""
    name = component.slave_class_name
    folder = _folder(component).name
    return (f'"""Slave of the {component.model_name} FMU: the declaration in component.py behind FMI 3.0."""\n\n'
            + (_bundle_path_lines(3) + "\n" if bundled else "") +
            f"from {package}.components.fmi3 import Fmi3Slave\n"
            f"from {package}.components.{folder}.component import COMPONENT\n\n\n"
            f"class {name}(Fmi3Slave):\n"
            "    COMPONENT = COMPONENT\n")


def _slave_module(component):
    """The text of the FMU's slave module: the slave class of the component's declaration."""
    name = component.slave_class_name
    return (f'"""Slave of the {component.model_name} FMU: the declaration in component.py behind FMI 2.0."""\n\n'
            "from ..fmi2 import ComponentSlave\n"
            "from .component import COMPONENT\n\n\n"
            f"class {name}(ComponentSlave):\n"
            "    COMPONENT = COMPONENT\n")


def _stage(component, stage_dir, fingerprint=_UNNAMED, fmi=2, bundled=False):
    """Write pythonfmu's slave module and the runtime package into ``stage_dir``; return the slave path.

    FMI 2.0: the slave class's module goes inside the package, as ``components/<folder>/<model>.py``;
    FMI 3.0: the entry module defines it."""
    package_name = _runtime_package(component, fingerprint)
    package = stage_dir / package_name
    (package / "components").mkdir(parents=True)
    (package / "__init__.py").write_text(f'"""Code of the {component.model_name} FMU (a copy of wmr_cosim)."""\n')
    for source, target in _shipped_files(component, fmi):
        destination = package / target
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, destination)
    entry = stage_dir / f"{_entry_module_name(component, fingerprint)}.py"
    if fmi == 3:
        entry.write_text(_entry_module_fmi3(component, package_name, bundled))
        return entry
    (package / "components" / _folder(component).name / f"{component.model_name}.py").write_text(
        _slave_module(component))
    entry.write_text(_entry_module(component, package_name, bundled))
    return entry


def fingerprint_of(stage_dir, component, plan, fmi=2, bundled=False):
    """SHA-256 over the staged files, the loader, the pythonfmu version and the build options.

    Taken over a stage made with the names of :data:`_UNNAMED`: the names derive from it."""
    library, name = _library(fmi)
    digest = hashlib.sha256()
    digest.update(f"{name} {library.__version__}\n{sorted(_options(component, fmi).items())}\n".encode())
    lazy = _LAZY_INITS[_PYTHONFMU_INIT_MEMBER if fmi == 2 else _PYTHONFMU3_INIT_MEMBER][1]
    digest.update(plan.fingerprint().encode() + lazy.encode())
    if bundled:  # the interpreter it carries: this one's library and standard library
        libpython = Path(plan.libpython)
        digest.update(f"bundled {sys.version} {libpython.stat().st_size} {libpython.stat().st_mtime_ns}\n".encode()
                      + Path(bundle.__file__).read_bytes())
    for path in sorted(p for p in stage_dir.rglob("*.py")):
        digest.update(path.relative_to(stage_dir).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update((_folder(component) / "README.md").read_bytes())  # shipped as documentation
    return digest.hexdigest()


def fingerprint_in(fmu):
    return (build_record(fmu) or {}).get("fingerprint")


def _documentation(component, doc_dir):
    """documentation/index.html: the component README and its interface table."""
    rows = "\n".join(
        "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>".format(
            html.escape(v.name), v.causality, html.escape(unit_label(v)),
            "calculated" if v.start is None else f"{v.start:.10g}", html.escape(v.description))
        for v in component.variables
    )
    readme = (_folder(component) / "README.md").read_text()
    model = component.model_name
    doc_dir.mkdir()
    (doc_dir / "index.html").write_text(
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{model}</title></head><body>\n"
        f"<h1>{model}</h1>\n<p>{html.escape(component.description)}</p>\n"
        "<table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>default</th>"
        f"<th>description</th></tr>\n{rows}\n</table>\n<h2>README</h2>\n<pre>{html.escape(readme)}</pre>\n"
        "</body></html>\n"
    )


@contextlib.contextmanager
def _isolated_imports(component, fingerprint):
    """pythonfmu imports the staged slave to describe it: undo its traces afterwards.

    An FMU of the same content that runs in this process holds the same module names: its modules
    are set aside while the staged ones are imported, and put back afterwards (its later instances
    import them by name)."""
    before_path = list(sys.path)
    entry, package = _entry_module_name(component, fingerprint), _runtime_package(component, fingerprint)

    def ours():
        return [name for name in sys.modules if name == entry or name.split(".")[0] == package]

    running = {name: sys.modules.pop(name) for name in ours()}
    try:
        yield
    finally:
        sys.path[:] = before_path
        for name in ours():
            del sys.modules[name]
        sys.modules.update(running)


def build_fmu(name, out_dir, force=False, fmi=2, self_contained=True):
    """Build the FMI ``fmi`` (2 or 3) FMU of component ``name`` into ``out_dir`` unless it is up to date.

    ``self_contained``: the FMU carries its interpreter (:mod:`.loader.bundle`) where this Python
    can give one (a shared libpython, a C compiler); else, or with False, it uses the Python of
    the machine that runs it.  Returns a :class:`BuildResult`.
    """
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi!r}: only 2 and 3 are built")
    FmuBuilder = _library(fmi)[0].FmuBuilder
    component = COMPONENTS[name]
    out_dir = Path(out_dir)
    target = fmu_path(out_dir, name)
    with tempfile.TemporaryDirectory(prefix=f"{component.model_name}_") as tmp:
        tmp = Path(tmp)
        unnamed = tmp / "unnamed"
        unnamed.mkdir()
        plan = loader.loader_plan(fmi)
        warning = None if plan.problem is None else (
            f"{target.name} runs only in hosts with a Python interpreter: {plan.problem}")
        problem = bundle.bundle_problem(plan) if self_contained else None
        bundled = self_contained and problem is None
        note = None if problem is None else f"{target.name} uses the machine's Python: {problem}"
        _stage(component, unnamed, fmi=fmi, bundled=bundled)
        fingerprint = fingerprint_of(unnamed, component, plan, fmi, bundled)
        done = dict(warning=warning, self_contained=bundled, note=note)
        if not force and target.exists() and fingerprint_in(target) == fingerprint:
            return BuildResult(target, built=False, **done)
        stage_dir = tmp / "stage"
        stage_dir.mkdir()
        slave = _stage(component, stage_dir, fingerprint, fmi, bundled)
        doc_dir = tmp / "documentation"
        _documentation(component, doc_dir)
        partial = tmp / target.name
        dest = partial if fmi == 2 else tmp / "pythonfmu3"  # pythonfmu3 takes a folder
        with _isolated_imports(component, fingerprint):
            FmuBuilder.build_FMU(
                slave,
                dest=dest,
                project_files=[stage_dir / _runtime_package(component, fingerprint)],
                documentation_folder=doc_dir,
                **_options(component, fmi),
            )
        if fmi == 3:
            partial = dest / target.name
        with zipfile.ZipFile(partial) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
            binary = f"binaries/{loader.PLATFORM_FOLDERS[fmi]}/{root.find('CoSimulation').get('modelIdentifier')}.so"
            if binary not in z.namelist():
                raise RuntimeError(f"{target.name}: {FmuBuilder.__module__} built it without {binary}")
        guid = root.get("guid" if fmi == 2 else "instantiationToken")
        if plan.problem is None:
            # pythonfmu draws a new GUID at every build; the loader's copy takes one named by the content
            # (a UUID 5 of the fingerprint): a build of the same sources anywhere gives the same FMU
            # identity, and its loader is the one compiled before (loader.compile_loader's cache).
            built_guid, guid = guid, str(uuid.uuid5(uuid.NAMESPACE_URL, f"wmr-cosim:{target.name}:{fingerprint}"))
            partial = _install_loader(partial, plan, tmp, guid, fmi, replaces=built_guid, bundled=bundled)
            if bundled:
                _install_bundle(partial, fingerprint, fmi, tmp)
        with zipfile.ZipFile(partial, "a") as z:
            z.writestr(FINGERPRINT_MEMBER, json.dumps({"fingerprint": fingerprint, "guid": guid}) + "\n")
        out_dir.mkdir(parents=True, exist_ok=True)
        with atomic_write(target, "wb") as f, open(partial, "rb") as source:
            shutil.copyfileobj(source, f)
    return BuildResult(target, built=True, **done)


# pythonfmu's own package in the FMU's resources (pythonfmu3's in an FMI 3.0 FMU) imports its builder
# (argparse, logging, xml.dom) in every process that runs the FMU; the slave needs none of it.  Its
# __init__ as shipped, and what replaces it (:func:`_lazy_init`), by member.
_BUILDER_IMPORT = "from .builder import FmuBuilder\n"
_PYTHONFMU_INIT_MEMBER = "resources/pythonfmu/__init__.py"
_PYTHONFMU_INIT = (
    "from ._version import __version__\n"
    "from .builder import FmuBuilder\n"
    "from .enums import Fmi2Causality, Fmi2Initial, Fmi2Variability\n"
    "from .fmi2slave import Fmi2Slave\n"
    "from .variables import Boolean, Integer, Real, String\n"
    "from .default_experiment import DefaultExperiment\n"
)
_PYTHONFMU3_INIT_MEMBER = "resources/pythonfmu3/__init__.py"
_PYTHONFMU3_INIT = (
    "from ._version import __version__\n"
    "from .builder import FmuBuilder\n"
    "from .cosimulation import CoSimulation\n"
    "from .modelexchange import ModelExchange, Fmi3UpdateDiscreteStatesResult\n"
    "from .enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability\n"
    "from .fmi3slave import Fmi3Slave, Fmi3SlaveBase, Fmi3StepResult\n"
    "from .variables import Boolean, Enumeration, Int32, Int64, UInt64, Float64, String, Dimension\n"
    "from .default_experiment import DefaultExperiment\n"
    "from .variable_types import Float64Type, EnumerationType\n"
    "from .unit import BaseUnit, Unit\n"
)


def _lazy_init(shipped, library):
    """``shipped`` (a pythonfmu package's __init__) without its builder import, which it gives when asked for."""
    return (f'"""{library} in this FMU: what the slave needs; the builder only when asked for (by wmr-cosim\'s '
            'build)."""\n\n' + shipped.replace(_BUILDER_IMPORT, "") + "\n\n"
            "def __getattr__(name):\n"
            '    if name == "FmuBuilder":\n'
            "        from .builder import FmuBuilder\n\n"
            "        return FmuBuilder\n"
            "    raise AttributeError(f\"module {__name__!r} has no attribute {name!r}\")\n")


_LAZY_INITS = {  # member -> (as shipped, its replacement)
    _PYTHONFMU_INIT_MEMBER: (_PYTHONFMU_INIT, _lazy_init(_PYTHONFMU_INIT, "pythonfmu")),
    _PYTHONFMU3_INIT_MEMBER: (_PYTHONFMU3_INIT, _lazy_init(_PYTHONFMU3_INIT, "pythonfmu3")),
}


_TABLE_TYPES = {"Float64": "Real", "Int32": "Integer"}  # FMI 3.0 element -> the declaration's type


def _recorded_imports(fmu, fingerprint, fmi, tmp):
    """The modules a run of ``fmu``'s code imports (:func:`.loader.bundle.record_imports`), once per content."""
    from ..cache import cache_dir

    cached = cache_dir("imports", f"{fingerprint}.json")
    if cached.is_file():
        os.utime(cached)
        return json.loads(cached.read_text())
    resources = tmp / "record"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(resources, [n for n in z.namelist() if n.startswith("resources/")])
    modules = bundle.record_imports(resources / "resources", fmi)
    loader._keep_text(json.dumps(modules), cached)
    return modules


def _install_bundle(fmu, fingerprint, fmi, tmp):
    """Add to ``fmu`` the interpreter it carries: the bundle of the modules its code imports, and the
    licenses of what the bundle holds in its documentation."""
    made = bundle.make_bundle(_recorded_imports(fmu, fingerprint, fmi, tmp))
    folder = f"binaries/{loader.PLATFORM_FOLDERS[fmi]}/{bundle.FOLDER}"
    made.add_to(fmu, f"{folder}/")
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as z:
        for name, text in made.manifest["licenses"].items():
            z.writestr(f"documentation/licenses/{name}.txt", text)


def _install_loader(fmu, plan, tmp, guid, fmi=2, replaces=None, bundled=False):
    """A copy of ``fmu`` whose linux64 binary is the loader (checking ``guid``), pythonfmu's library beside it;
    in its model description ``guid`` replaces the GUID ``replaces`` (FMI 3.0: the instantiation token)."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        identifier = root.find("CoSimulation").get("modelIdentifier")
        # (valueReference, name, the table's type, causality); FMI 3.0 names the type by the element
        type_of = (lambda sv: next(iter(sv)).tag) if fmi == 2 else (lambda sv: _TABLE_TYPES[sv.tag])
        variables = [
            (int(sv.get("valueReference")), sv.get("name"), type_of(sv), sv.get("causality", "local"))
            for sv in root.find("ModelVariables")
        ]
        folder = f"binaries/{loader.PLATFORM_FOLDERS[fmi]}"
        binary = f"{folder}/{identifier}.so"
        compiled = loader.compile_loader(identifier, variables, tmp / f"{identifier}.so", plan, tmp, guid, bundled)
        manifest = {"libpython": plan.libpython, "python": f"{sys.version_info[0]}.{sys.version_info[1]}",
                    "library": f"{folder}/{loader.real_library_name(identifier)}",
                    "environment": "WMR_COSIM_LIBPYTHON",
                    "bundle": f"{folder}/{bundle.FOLDER}" if bundled else None}
        result = tmp / f"with_loader_{fmu.name}"
        with zipfile.ZipFile(result, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                data = z.read(info)
                if info.filename == binary:
                    out.writestr(f"{folder}/{loader.real_library_name(identifier)}", data)
                    out.write(compiled, binary)
                else:
                    if info.filename == "modelDescription.xml" and replaces is not None:
                        attribute = "guid" if fmi == 2 else "instantiationToken"
                        data = data.replace(f'{attribute}="{replaces}"'.encode(), f'{attribute}="{guid}"'.encode())
                        if ET.fromstring(data).get(attribute) != guid:
                            raise RuntimeError(f"{fmu.name}: the model description's {attribute} was not replaced")
                    shipped, lazy = _LAZY_INITS.get(info.filename, (None, None))
                    if shipped is not None and data.decode() == shipped:
                        data = lazy.encode()
                    info.compress_type = zipfile.ZIP_DEFLATED  # pythonfmu stores its members uncompressed
                    out.writestr(info, data)
                    if info.filename.startswith("resources/") and info.filename.endswith(".py"):
                        out.writestr(_bytecode_member(info.filename), _bytecode(data, info.filename, tmp),
                                     zipfile.ZIP_DEFLATED)
            out.writestr(loader.MANIFEST_MEMBER, json.dumps(manifest, indent=1) + "\n")
    return result


def _bytecode_member(member):
    """Where the interpreter looks for the bytecode of the module ``member`` (its ``__pycache__``)."""
    folder, _, name = member.rpartition("/")
    return f"{folder}/__pycache__/{name[:-3]}.{sys.implementation.cache_tag}.pyc"


def _bytecode(source, member, tmp):
    """The bytecode of ``source`` for this interpreter, checked against the source's hash when imported: the
    FMU's code is not compiled where it runs (whose interpreter writes no bytecode), nor is an edited module
    taken for its bytecode.  An interpreter of another version passes it by (its cache tag differs)."""
    import py_compile

    path, compiled = tmp / "module.py", tmp / "module.pyc"
    path.write_bytes(source)
    py_compile.compile(str(path), cfile=str(compiled), dfile=member, doraise=True,
                       invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
    return compiled.read_bytes()


def build_all(out_dir, force=False, fmi=2, self_contained=True):
    """Build the FMI ``fmi`` FMUs of all components into ``out_dir``; returns a list of :class:`BuildResult`."""
    return [build_fmu(name, out_dir, force=force, fmi=fmi, self_contained=self_contained) for name in COMPONENTS]
