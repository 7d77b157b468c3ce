"""The FMUs' own binary: ``fmi2_loader.c`` (FMI 2.0) or ``fmi3_loader.c`` (FMI 3.0), compiled per FMU at build time.

Both include ``table.h`` (the generated table), ``python_host.h`` (bringing the interpreter,
opening pythonfmu's library) and ``instances.h`` (an instance's phase, refusals, the check of
value references).  What follows
says it for FMI 2.0; the FMI 3.0 loader does the same with FMI 3.0's calls, at
``binaries/x86_64-linux/<model>.so``, and also hands the start time to the slave (pythonfmu3
drops it; see its header).

pythonfmu's library calls the Python C API without being linked against libpython, so
on its own an FMU loads only into a process that already runs Python.  The loader is
what the host loads instead (``binaries/linux64/<model>.so``): it brings a shared
libpython when the process has none, forwards every FMI call to pythonfmu's library
(kept beside it as ``<model>_pythonfmu.so``), and returns ``fmi2Error`` for the calls
FMI refuses instead of letting them become ``fmi2Fatal``.  It holds the GUID of the FMU's
model description and refuses ``fmi2Instantiate`` for any other (pythonfmu's library
ignores the GUID).  See the C file's header.

Which libpython it loads, in order: the file named by the environment variable
``WMR_COSIM_LIBPYTHON``; the one of the Python that built the FMU (recorded here and in
``resources/wmr_cosim_loader.json``); a library of the same name found by the dynamic
linker; a newer ``libpython3.x.so.1.0``.

Building needs a C compiler (``$CC`` or ``cc``) and a Python built with
``--enable-shared``; without either, :func:`loader_plan` says why and the FMU keeps
pythonfmu's library alone, which runs only in Python hosts.
"""

import os
import shutil
import subprocess
import sysconfig
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SOURCE", "REFUSAL_VR", "LoaderPlan", "loader_plan", "real_library_name", "compile_loader",
           "fmi_headers", "MANIFEST_MEMBER"]

from ..fmu_slave import LOADER_MANIFEST, REFUSAL_VR, START_TIME_VR, STOP_TIME_VR

SOURCE = Path(__file__).resolve().parent / "fmi2_loader.c"
SOURCES = {2: SOURCE, 3: SOURCE.with_name("fmi3_loader.c")}
# Included by both: the interpreter and pythonfmu's library; the instance and its bookkeeping
COMMON = tuple(SOURCE.with_name(name) for name in ("table.h", "python_host.h", "instances.h"))
# binaries/<folder> of the Linux x86-64 binary: FMI 2.0's platform name, FMI 3.0's
PLATFORM_FOLDERS = {2: "linux64", 3: "x86_64-linux"}
MANIFEST_MEMBER = f"resources/{LOADER_MANIFEST}"


@dataclass(frozen=True)
class LoaderPlan:
    """How the loader would be built here: the compiler and the libpython recorded, or why not."""

    compiler: str | None
    libpython: str | None  # the full path of the building Python's shared library
    soname: str | None
    problem: str | None  # None: the loader can be built
    fmi: int = 2

    @property
    def source(self):
        return SOURCES[self.fmi]

    def fingerprint(self):
        if not self.source.exists():
            return f"loader {self.compiler} {self.libpython} {self.soname} none\n"
        source = b"".join(p.read_bytes() for p in (self.source, *COMMON)).hex()
        return f"loader {self.compiler} {self.libpython} {self.soname} {source}\n"


def loader_plan(fmi=2):
    """The :class:`LoaderPlan` of this machine and Python for FMI version ``fmi``."""
    plan = _machine_plan()
    if plan.problem is None and not SOURCES[fmi].exists():
        plan = LoaderPlan(plan.compiler, None, None, f"no loader for FMI {fmi}.0 in this version")
    return LoaderPlan(plan.compiler, plan.libpython, plan.soname, plan.problem, fmi)


def _machine_plan():
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    compiler = shutil.which(cc.split()[0]) or shutil.which("cc")
    soname = sysconfig.get_config_var("INSTSONAME")
    libdir = sysconfig.get_config_var("LIBDIR")
    shared = sysconfig.get_config_var("Py_ENABLE_SHARED")
    path = Path(libdir, soname) if (shared and libdir and soname) else None
    if compiler is None:
        return LoaderPlan(None, None, None, "no C compiler (set CC or install gcc)")
    if path is None or not path.exists():
        return LoaderPlan(compiler, None, None,
                          "this Python has no shared libpython (it was built without --enable-shared)")
    return LoaderPlan(compiler, str(path), soname, None)


def real_library_name(model_identifier):
    """The file name pythonfmu's library gets beside the loader."""
    return f"{model_identifier}_pythonfmu.so"


def _c_string(text):
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _table(model_identifier, variables, plan, guid):
    """The generated header: names, the GUID and the variables by value reference."""
    codes = {"input": "i", "output": "o", "parameter": "p", "calculatedParameter": "c", "independent": "t"}
    types = {"Real": "R", "Integer": "I"}
    by_vr = sorted(variables, key=lambda v: v[0])
    if [v[0] for v in by_vr] != list(range(len(by_vr))):
        raise ValueError(f"{model_identifier}: value references are not 0..{len(by_vr) - 1}")
    rows = ",\n".join(f"    {{{_c_string(name)}, '{types.get(t, '?')}', '{codes.get(c, 'l')}'}}"
                       for _, name, t, c in by_vr)
    return (
        f"#define WMR_MODEL_NAME {_c_string(model_identifier)}\n"
        f"#define WMR_GUID {_c_string(guid)}\n"
        f"#define WMR_REAL_LIBRARY {_c_string(real_library_name(model_identifier))}\n"
        f"#define WMR_LIBPYTHON {_c_string(plan.libpython)}\n"
        f"#define WMR_LIBPYTHON_SONAME {_c_string(plan.soname)}\n"
        f"#define WMR_REFUSAL_VR {REFUSAL_VR}u\n"
        f"#define WMR_START_TIME_VR {START_TIME_VR}u\n"
        f"#define WMR_STOP_TIME_VR {STOP_TIME_VR}u\n"
        f"static const wmr_variable WMR_VARIABLES[] = {{\n{rows}\n}};\n"
    )


def fmi_headers():
    """The folder of the FMI 2.0 C headers (fmpy ships them)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


_FLAGS = ("-shared", "-fPIC", "-O2", "-std=c11", "-Wall", "-Wextra", "-Wno-format-truncation",
          "-Wno-unused-parameter", "-fvisibility=hidden", "-Wl,-z,nodelete")


def compile_loader(model_identifier, variables, out_path, plan, work_dir, guid):
    """Compile the loader of one FMU into ``out_path``.

    ``variables`` holds ``(valueReference, name, type, causality)`` of every model variable;
    ``guid`` is the ``guid`` of its model description, the only one ``fmi2Instantiate`` accepts.
    A loader compiled before from the same sources, table and compiler is taken from the user's
    cache (``loaders/``, named by their digest) instead: a build of unchanged FMUs in another folder,
    or by another process, costs no compiler run (a quarter of a second per FMU).
    Raises :class:`RuntimeError` with the compiler's message when compiling fails.
    """
    import hashlib

    from ...cache import cache_dir, prune

    work_dir = Path(work_dir)
    table = work_dir / "wmr_table.h"
    if not guid or any(ord(c) < 0x20 or ord(c) > 0x7E for c in guid):
        raise ValueError(f"{model_identifier}: the GUID {guid!r} is not printable ASCII")
    text = _table(model_identifier, variables, plan, guid)
    headers = sorted(fmi_headers().glob("*.h"))
    digest = hashlib.sha256("\0".join([plan.fingerprint(), text, *_FLAGS]).encode()
                            + b"".join(h.read_bytes() for h in headers)).hexdigest()[:32]
    cached = cache_dir("loaders", f"{digest}.so")
    if cached.is_file():
        shutil.copyfile(cached, out_path)
        os.utime(cached)  # used: kept by prune
        return out_path
    table.write_text(text)
    command = [plan.compiler, *_FLAGS, f"-I{fmi_headers()}", f"-I{work_dir}", '-DWMR_TABLE="wmr_table.h"',
               "-o", str(out_path), str(plan.source), "-ldl", "-lpthread", "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"compiling the FMU loader failed: {result.stderr.strip() or result.stdout.strip()}")
    try:  # written whole under a temporary name, then renamed: processes side by side share the cache
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = cached.with_name(f".{cached.name}.{os.getpid()}.part")
        shutil.copyfile(out_path, partial)
        os.replace(partial, cached)
        prune(cached.parent)
    except OSError:
        pass  # no cache: the next build compiles again
    return out_path
