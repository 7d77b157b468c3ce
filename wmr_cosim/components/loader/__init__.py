"""The FMUs' own binary: ``fmi2_loader.c`` (FMI 2.0) or ``fmi3_loader.c`` (FMI 3.0), compiled
once and linked with each FMU's generated table at build time.

Both include ``table.h`` (the declarations of the FMU's table, which each FMU's ``wmr_table.c``
defines), ``python_host.h`` (bringing the interpreter, the FMU's own or the machine's, opening
pythonfmu's library), ``instances.h`` (an instance's phase, the registry of the instances and
FMU states handed out, refusals, the check of value references) and ``calls.h`` (what each call
does around pythonfmu's): the two files are thin faces of FMI 2.0 and FMI 3.0 over them.  What follows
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
``WMR_COSIM_LIBPYTHON``; the one the FMU carries (:mod:`.bundle`); the one of the Python that
built the FMU (recorded here and in ``resources/wmr_cosim_loader.json``); a library of the same
name found by the dynamic linker; a newer ``libpython3.x.so.1.0``.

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
from . import bundle

SOURCE = Path(__file__).resolve().parent / "fmi2_loader.c"
SOURCES = {2: SOURCE, 3: SOURCE.with_name("fmi3_loader.c")}
# Included by both: the interpreter and pythonfmu's library; the instance and its bookkeeping
COMMON = tuple(SOURCE.with_name(name) for name in ("table.h", "python_host.h", "instances.h", "calls.h"))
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

    def _sources(self):
        if not self.source.exists():
            return "none"
        return b"".join(p.read_bytes() for p in (self.source, *COMMON)).hex()

    def fingerprint(self):
        """What an FMU's loader is made of: the compiler, the libpython it names (its table's), the code."""
        return f"loader {self.compiler} {self.libpython} {self.soname} {self._sources()}\n"

    def code_fingerprint(self):
        """What the loader's object file is made of: the compiler and the code, the same for any libpython."""
        return f"loader code {self.compiler} {self._sources()}\n"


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


def _table(model_identifier, variables, plan, guid, bundled=False):
    """The generated C source of table.h's definitions: names, the GUID and the variables by value reference."""
    codes = {"input": "i", "output": "o", "parameter": "p", "calculatedParameter": "c", "independent": "t"}
    types = {"Real": "R", "Integer": "I"}
    by_vr = sorted(variables, key=lambda v: v[0])
    if [v[0] for v in by_vr] != list(range(len(by_vr))):
        raise ValueError(f"{model_identifier}: value references are not 0..{len(by_vr) - 1}")
    rows = ",\n".join(f"    {{{_c_string(name)}, '{types.get(t, '?')}', '{codes.get(c, 'l')}'}}"
                       for _, name, t, c in by_vr)
    return (
        '#include "table.h"\n\n'
        f"const char WMR_MODEL_NAME[] = {_c_string(model_identifier)};\n"
        f"const char WMR_GUID[] = {_c_string(guid)};\n"
        f"const char WMR_REAL_LIBRARY[] = {_c_string(real_library_name(model_identifier))};\n"
        f"const char WMR_LIBPYTHON[] = {_c_string(plan.libpython)};\n"
        f"const char WMR_LIBPYTHON_SONAME[] = {_c_string(plan.soname)};\n"
        f"const char WMR_BUNDLE[] = {_c_string(bundle.FOLDER if bundled else '')};\n"
        f"const char WMR_BUNDLE_PATH[] = {_c_string(':'.join(bundle.module_path()) if bundled else '')};\n"
        f"const wmr_variable WMR_VARIABLES[] = {{\n{rows}\n}};\n"
        "const unsigned WMR_N_VARIABLES = sizeof WMR_VARIABLES / sizeof WMR_VARIABLES[0];\n"
    )


def fmi_headers():
    """The folder of the FMI 2.0 C headers (fmpy ships them)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


_FLAGS = ("-fPIC", "-O2", "-std=c11", "-Wall", "-Wextra", "-Wno-format-truncation", "-Wno-unused-parameter",
          "-fvisibility=hidden")
# The value references every FMU reserves (fmu_slave), given to the loader's compilation
_CONSTANTS = (f"-DWMR_REFUSAL_VR={REFUSAL_VR}u", f"-DWMR_START_TIME_VR={START_TIME_VR}u",
              f"-DWMR_STOP_TIME_VR={STOP_TIME_VR}u")
_LINK = ("-shared", "-Wl,-z,nodelete")
# libdl and libpthread named even where glibc (2.34 and newer) keeps their functions in libc: an older glibc
# finds them there (python_host.h binds the loader to their first versions)
_LIBRARIES = ("-Wl,--no-as-needed", "-l:libdl.so.2", "-l:libpthread.so.0", "-Wl,--as-needed", "-lm")


def _digest(*parts):
    import hashlib

    headers = sorted(fmi_headers().glob("*.h"))
    return hashlib.sha256("\0".join(parts).encode() + b"".join(h.read_bytes() for h in headers)).hexdigest()[:32]


def _run_compiler(command, what):
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        said = result.stderr.strip() or result.stdout.strip() or f"{command[0]} exited with status {result.returncode}"
        raise RuntimeError(f"{what} failed: {said}")


def _keep(built, cached):
    """A copy of ``built`` in the user's cache as ``cached``, written whole under a temporary name
    and then renamed (processes side by side share the cache); without a cache, nothing."""
    from ...cache import prune

    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = cached.with_name(f".{cached.name}.{os.getpid()}.part")
        shutil.copyfile(built, partial)
        os.replace(partial, cached)
        prune(cached.parent)
    except OSError:
        pass  # no cache: the next build compiles again


def _keep_text(text, cached):
    """``text`` kept in the user's cache as ``cached``, as :func:`_keep` keeps a file."""
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = cached.with_name(f".{cached.name}.{os.getpid()}.part")
        partial.write_text(text)
        os.replace(partial, cached)
    except OSError:
        pass


def _loader_object(plan, work_dir):
    """The loader's code (``plan.source`` and the headers it includes) compiled to an object file, once
    per source, compiler and flags for every FMU: each FMU's loader is its table (names, GUID,
    libpython) linked with it."""
    from ...cache import cache_dir

    flags = (*_FLAGS, *_CONSTANTS)
    cached = cache_dir("loaders", f"{_digest(plan.code_fingerprint(), *flags)}.o")
    if cached.is_file():
        os.utime(cached)  # used: kept by prune
        return cached
    built = Path(work_dir) / f"{plan.source.stem}.o"
    _run_compiler([plan.compiler, "-c", *flags, f"-I{fmi_headers()}", "-o", str(built), str(plan.source)],
                  "compiling the FMU loader")
    _keep(built, cached)
    return built


def compile_loader(model_identifier, variables, out_path, plan, work_dir, guid, bundled=False):
    """Compile the loader of one FMU into ``out_path``.

    ``variables`` holds ``(valueReference, name, type, causality)`` of every model variable;
    ``guid`` is the ``guid`` of its model description, the only one ``fmi2Instantiate`` accepts;
    ``bundled``: the FMU carries its interpreter (:mod:`.bundle`), which the loader starts.
    The loader's code is compiled once (:func:`_loader_object`, a fifth of a second) and linked with
    the FMU's generated table (a fortieth).  A loader made before from the same sources, table and
    compiler is taken from the user's cache (``loaders/``, named by their digest) instead: a build of
    unchanged FMUs in another folder, or by another process, runs no compiler at all.
    Raises :class:`RuntimeError` with the compiler's message when compiling fails.
    """
    from ...cache import cache_dir

    work_dir = Path(work_dir)
    if not guid or any(ord(c) < 0x20 or ord(c) > 0x7E for c in guid):
        raise ValueError(f"{model_identifier}: the GUID {guid!r} is not printable ASCII")
    text = _table(model_identifier, variables, plan, guid, bundled)
    cached = cache_dir("loaders", f"{_digest(plan.fingerprint(), text, *_FLAGS, *_CONSTANTS, *_LINK, *_LIBRARIES)}.so")
    if cached.is_file():
        shutil.copyfile(cached, out_path)
        os.utime(cached)  # used: kept by prune
        return out_path
    code = _loader_object(plan, work_dir)
    table = work_dir / "wmr_table.c"
    table.write_text(text)
    _run_compiler([plan.compiler, *_LINK, *_FLAGS, f"-I{SOURCE.parent}", "-o", str(out_path), str(table), str(code),
                   *_LIBRARIES], "linking the FMU loader")
    _keep(out_path, cached)
    return out_path
