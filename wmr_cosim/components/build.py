"""Packing the components as FMI 2.0 co-simulation FMUs with pythonfmu.

An FMU carries its own copy of the code it runs, so that it loads in any host with a
Python 3 interpreter and nothing else installed: the slave module, the core math and
the FMI glue (standard library and the pythonfmu files pythonfmu embeds itself).
That copy travels as a package of its own name, ``_wmr_<component>``, not as
``wmr_cosim``: a host that has wmr-cosim installed (our own orchestrator, a notebook)
then still runs the FMU's code, and FMUs built by different versions do not mix.
The shipped modules import each other relatively; only the slave module's imports of
``wmr_cosim`` are renamed when it is staged.

A build is skipped when the FMU on disk was built from exactly the same files (a
fingerprint of the staged sources, the pythonfmu version and the options is kept
inside the FMU as ``resources/wmr_cosim_build.json``).  FMUs are written to a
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
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..fileio import atomic_write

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


def fingerprint_of(stage_dir, component):
    """SHA-256 over the staged files, the pythonfmu version and the build options."""
    import pythonfmu

    digest = hashlib.sha256()
    digest.update(f"pythonfmu {pythonfmu.__version__}\n{sorted(component.options.items())}\n".encode())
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
            html.escape(v.name), v.causality, html.escape(v.unit or f"Integer {v.min}..{v.max}"),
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
        fingerprint = fingerprint_of(stage_dir, component)
        if not force and target.exists() and fingerprint_in(target) == fingerprint:
            return BuildResult(target, built=False)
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
        with zipfile.ZipFile(partial, "a") as z:
            z.writestr(FINGERPRINT_MEMBER, json.dumps({"fingerprint": fingerprint}) + "\n")
        out_dir.mkdir(parents=True, exist_ok=True)
        with atomic_write(target, "wb") as f, open(partial, "rb") as source:
            shutil.copyfileobj(source, f)
    return BuildResult(target, built=True)


def build_all(out_dir, force=False):
    """Build all four FMUs; returns a list of :class:`BuildResult`."""
    return [build_fmu(name, out_dir, force=force) for name in COMPONENTS]
