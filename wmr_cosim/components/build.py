"""Packing the components as FMI 2.0 co-simulation FMUs with pythonfmu.

An FMU carries its own copy of the code it runs, so that it loads in any host with a
Python 3 interpreter and nothing else installed: the slave module, the core math and
the FMI glue (standard library and the pythonfmu files pythonfmu embeds itself).
That copy travels as a package of its own name, ``_wmr_<component>``, not as
``wmr_cosim``: a host that has wmr-cosim installed (our own orchestrator, a notebook)
then still runs the FMU's code, and FMUs built by different versions do not mix.
The shipped modules import each other relatively; only the slave module's imports of
``wmr_cosim`` are renamed when it is staged.

The host does not load pythonfmu's library directly: the FMU's binary
``binaries/linux64/<model>.so`` is the loader of :mod:`.loader`, compiled here for each
FMU, which brings a Python interpreter into hosts that have none and turns refused
calls into ``fmi2Error``; pythonfmu's library sits beside it as ``<model>_pythonfmu.so``.
Without a C compiler (or a shared libpython) the FMU keeps pythonfmu's library alone,
which runs only in Python hosts, and :func:`build_fmu` says so.

A build is skipped when the FMU on disk was built from exactly the same files (a
fingerprint of the staged sources, the loader, the pythonfmu version and the options
is kept inside the FMU as ``resources/wmr_cosim_build.json``).  FMUs are written to a
temporary name and renamed when complete.
"""

import contextlib
import hashlib
import html
import json
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..fileio import atomic_write
from . import loader
from .interface import unit_label

__all__ = ["COMPONENTS", "Component", "BuildResult", "build_fmu", "build_all", "fmu_path", "fingerprint_of", "fingerprint_in",
           "FINGERPRINT_MEMBER"]

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # wmr_cosim/
FINGERPRINT_MEMBER = "resources/wmr_cosim_build.json"


@dataclass(frozen=True)
class Component:
    """One FMU type: its folder ``<name>_fmu``, slave module ``wmr_<name>`` and pythonfmu options."""

    name: str
    variable_step: bool

    @property
    def module(self):
        return f"wmr_{self.name}"

    @property
    def folder(self):
        return PACKAGE_DIR / "components" / f"{self.name}_fmu"

    @property
    def runtime_package(self):
        return f"_wmr_{self.name}"

    @property
    def options(self):
        return {"canHandleVariableCommunicationStepSize": self.variable_step,
                "canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


# Sampled components accept only their sampling period as communication step.
COMPONENTS = {
    "plant": Component("plant", variable_step=True),
    "pifc": Component("pifc", variable_step=False),
    "planner": Component("planner", variable_step=False),
    "disturbance": Component("disturbance", variable_step=True),
}


@dataclass(frozen=True)
class BuildResult:
    path: Path
    built: bool  # False: the FMU on disk was already up to date
    warning: str | None = None  # set when the FMU lacks the interpreter loader, and why


def fmu_path(out_dir, name):
    """Where ``build`` puts the FMU of component ``name``."""
    return Path(out_dir) / f"{COMPONENTS[name].module}.fmu"


def _shipped_files(component):
    """(source path, path inside the runtime package) of every module the FMU needs."""
    files = [(PACKAGE_DIR / "core" / f.name, f"core/{f.name}") for f in sorted((PACKAGE_DIR / "core").glob("*.py"))]
    files += [
        (PACKAGE_DIR / "components" / "__init__.py", "components/__init__.py"),
        (PACKAGE_DIR / "components" / "interface.py", "components/interface.py"),
        (PACKAGE_DIR / "components" / "fmi2.py", "components/fmi2.py"),
        (component.folder / "__init__.py", f"components/{component.folder.name}/__init__.py"),
        (component.folder / "interface.py", f"components/{component.folder.name}/interface.py"),
    ]
    return files


def _stage(component, stage_dir):
    """Write the slave module and its runtime package into ``stage_dir``; return the slave path."""
    package = stage_dir / component.runtime_package
    (package / "components").mkdir(parents=True)
    (package / "__init__.py").write_text(f'"""Code of the {component.module} FMU (a copy of wmr_cosim)."""\n')
    for source, target in _shipped_files(component):
        destination = package / target
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, destination)
    slave_source = (component.folder / f"{component.module}.py").read_text()
    slave = stage_dir / f"{component.module}.py"
    slave.write_text(re.sub(r"\bwmr_cosim\b", component.runtime_package, slave_source))
    return slave


def fingerprint_of(stage_dir, component, plan):
    """SHA-256 over the staged files, the loader, the pythonfmu version and the build options."""
    import pythonfmu

    digest = hashlib.sha256()
    digest.update(f"pythonfmu {pythonfmu.__version__}\n{sorted(component.options.items())}\n".encode())
    digest.update(plan.fingerprint().encode())
    for path in sorted(p for p in stage_dir.rglob("*.py")):
        digest.update(path.relative_to(stage_dir).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update((component.folder / "README.md").read_bytes())  # shipped as documentation
    return digest.hexdigest()


def fingerprint_in(fmu):
    try:
        with zipfile.ZipFile(fmu) as z:
            return json.loads(z.read(FINGERPRINT_MEMBER))["fingerprint"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def _documentation(component, doc_dir):
    """documentation/index.html: the component README and its interface table."""
    import importlib

    interface = importlib.import_module(f"wmr_cosim.components.{component.folder.name}.interface")
    rows = "\n".join(
        "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>".format(
            html.escape(v.name), v.causality, html.escape(unit_label(v)),
            "calculated" if v.start is None else f"{v.start:.10g}", html.escape(v.description))
        for v in interface.VARIABLES
    )
    readme = (component.folder / "README.md").read_text()
    doc_dir.mkdir()
    (doc_dir / "index.html").write_text(
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{component.module}</title></head><body>\n"
        f"<h1>{component.module}</h1>\n<p>{html.escape(interface.DESCRIPTION)}</p>\n"
        "<table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>default</th>"
        f"<th>description</th></tr>\n{rows}\n</table>\n<h2>README</h2>\n<pre>{html.escape(readme)}</pre>\n"
        "</body></html>\n"
    )


@contextlib.contextmanager
def _isolated_imports(stage_dir, component):
    """pythonfmu imports the staged slave to describe it: undo its traces afterwards."""
    before_path = list(sys.path)
    try:
        yield
    finally:
        sys.path[:] = before_path
        for name in list(sys.modules):
            if name == component.module or name.split(".")[0] == component.runtime_package:
                del sys.modules[name]


def build_fmu(name, out_dir, force=False):
    """Build the FMU of component ``name`` into ``out_dir`` unless it is up to date.

    Returns a :class:`BuildResult`.
    """
    from pythonfmu.builder import FmuBuilder

    component = COMPONENTS[name]
    out_dir = Path(out_dir)
    target = fmu_path(out_dir, name)
    with tempfile.TemporaryDirectory(prefix=f"{component.module}_") as tmp:
        tmp = Path(tmp)
        stage_dir = tmp / "stage"
        stage_dir.mkdir()
        slave = _stage(component, stage_dir)
        plan = loader.loader_plan()
        warning = None if plan.problem is None else (
            f"{target.name} runs only in hosts with a Python interpreter: {plan.problem}")
        fingerprint = fingerprint_of(stage_dir, component, plan)
        if not force and target.exists() and fingerprint_in(target) == fingerprint:
            return BuildResult(target, built=False, warning=warning)
        doc_dir = tmp / "documentation"
        _documentation(component, doc_dir)
        partial = tmp / target.name
        with _isolated_imports(stage_dir, component):
            FmuBuilder.build_FMU(
                slave,
                dest=partial,
                project_files=[stage_dir / component.runtime_package],
                documentation_folder=doc_dir,
                **component.options,
            )
        if plan.problem is None:
            partial = _install_loader(partial, plan, tmp)
        with zipfile.ZipFile(partial, "a") as z:
            z.writestr(FINGERPRINT_MEMBER, json.dumps({"fingerprint": fingerprint}) + "\n")
        out_dir.mkdir(parents=True, exist_ok=True)
        with atomic_write(target, "wb") as f, open(partial, "rb") as source:
            shutil.copyfileobj(source, f)
    return BuildResult(target, built=True, warning=warning)


def _install_loader(fmu, plan, tmp):
    """A copy of ``fmu`` whose linux64 binary is the loader, pythonfmu's library beside it."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        identifier = root.find("CoSimulation").get("modelIdentifier")
        variables = [
            (int(sv.get("valueReference")), sv.get("name"), next(iter(sv)).tag, sv.get("causality", "local"))
            for sv in root.find("ModelVariables")
        ]
        binary = f"binaries/linux64/{identifier}.so"
        compiled = loader.compile_loader(identifier, variables, tmp / f"{identifier}.so", plan, tmp)
        manifest = {"libpython": plan.libpython, "python": f"{sys.version_info[0]}.{sys.version_info[1]}",
                    "library": f"binaries/linux64/{loader.real_library_name(identifier)}",
                    "environment": "WMR_COSIM_LIBPYTHON"}
        result = tmp / f"with_loader_{fmu.name}"
        with zipfile.ZipFile(result, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                data = z.read(info)
                if info.filename == binary:
                    out.writestr(f"binaries/linux64/{loader.real_library_name(identifier)}", data)
                    out.write(compiled, binary)
                else:
                    out.writestr(info, data)
            out.writestr(loader.MANIFEST_MEMBER, json.dumps(manifest, indent=1) + "\n")
    return result


def build_all(out_dir, force=False):
    """Build all four FMUs; returns a list of :class:`BuildResult`."""
    return [build_fmu(name, out_dir, force=force) for name in COMPONENTS]
