"""The Python interpreter an FMU carries, so that it runs on a machine with no Python at all.

A self-contained FMU holds, in ``binaries/<platform>/python/`` beside its loader:

* ``libpython3.X.so.1.0``: the building interpreter's shared library, stripped;
* ``python3X.zip``: the standard-library modules the FMU's code imports, as bytecode (so
  nothing is compiled, or written, where the FMU runs);
* ``lib-dynload/``: the extension modules among them, stripped;
* ``lib/``: the shared libraries those link beyond the C and C++ runtime (``libffi.so.8`` for
  ``_ctypes``, which pythonfmu3 imports), which the loader loads before the interpreter;
* ``wmr_python.json``: what the loader and ``wmr-cosim validate`` read of it.

Which modules: those a real run of the FMU's code imports (:func:`record_imports`: a fresh
interpreter, isolated and without ``site``, imports the FMU's entry module from its resources
folder as pythonfmu does and drives the slave through every call a host makes, refused ones
included), not a list kept by hand.  The bundle is made once per interpreter and set of modules
and kept in the user's cache (``bundles/``); the record of a run once per FMU content
(``imports/``).  CPython's license goes into the FMU's documentation.
"""

import hashlib
import json
import os
import py_compile
import shutil
import struct
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from . import elf

__all__ = ["FOLDER", "MANIFEST", "Bundle", "record_imports", "make_bundle", "bundle_problem", "module_path",
           "RUNTIME_LIBRARIES"]

FOLDER = "python"  # binaries/<platform>/python
MANIFEST = "wmr_python.json"
# What every host process has (the C and C++ runtime): never carried.
RUNTIME_LIBRARIES = ("linux-vdso.so.1", "libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "librt.so.1",
                     "libutil.so.1", "ld-linux-x86-64.so.2", "libstdc++.so.6", "libgcc_s.so.1")

# A run of the FMU's code as a host drives it, in an interpreter started as the loader starts one
# (-I: no PYTHON* variables, no user site; -S: no site; -B: no bytecode written; UTF-8 mode).  argv: the resources
# folder, the FMI version.  Prints every module then imported with how it was loaded.
_DRIVER = r'''
import sys
# hashlib takes OpenSSL's hashes when _hashlib imports (libcrypto, 4.7 MB) and its own built-in ones
# otherwise, with the same digests: the run takes the built-in ones, which link nothing.
sys.modules["_hashlib"] = None
resources, fmi = sys.argv[1], int(sys.argv[2])
sys.path.insert(0, resources)
with open(resources + "/slavemodule.txt") as f:
    entry = __import__(f.read().strip())
if fmi == 2:
    slave_class = vars(entry)[""]
else:
    slave_class = next(v for v in vars(entry).values() if isinstance(v, type) and v.__name__ != "Fmi3Slave"
                       and any(b.__name__ == "Fmi3Slave" for b in v.__mro__[1:]))


def values(s, kind):
    return [vr for vr, var in s.vars.items() if s._specs[var.name].type == kind]


def run(refuse):
    s = slave_class(instance_name="record", resources=resources, visible=False, logger=None)
    s.setup_experiment(0.0, 10.0, None)
    s.enter_initialization_mode()
    reals, integers = values(s, "Real"), values(s, "Integer")
    s.get_reals(reals)
    s.get_integers(integers)
    settable = [vr for vr in reals if s._specs[s.vars[vr].name].causality in ("parameter", "input")]
    s.set_reals(settable, s.get_reals(settable))
    if refuse:  # a refused parameter: logged, initialization goes on after it is put right
        s.set_reals(settable[:1], [float("nan")])
        try:
            s.exit_initialization_mode()
        except Exception:
            pass
        s.set_reals(settable[:1], [float(s._specs[s.vars[settable[0]].name].start)])
    s.exit_initialization_mode()
    h = getattr(s, "_h", None) or 0.1
    for k in range(3):
        s.do_step(k * h, h)
    if refuse:
        s.do_step(3 * h, 0.37 * h)  # refused (a sampled block) or taken
        inputs = [vr for vr in reals if s._specs[s.vars[vr].name].causality == "input"]
        if inputs:
            s.set_reals(inputs[:1], [float("inf")])
            s.do_step(3 * h, h)  # refused: not finite
    state = s._get_fmu_state()
    data = s._fmu_state_to_bytes(state)
    s._set_fmu_state(s._fmu_state_from_bytes(data))
    s._set_fmu_state(s._fmu_state_from_bytes(b"not a state"))  # refused, logged
    s._get_log_queue()
    s.terminate()


run(False)
run(True)
import json
modules = {}
for name, module in list(sys.modules.items()):
    if module is None:
        continue
    spec = getattr(module, "__spec__", None)
    origin = getattr(spec, "origin", None)
    modules[name] = {"origin": origin, "package": bool(getattr(module, "__path__", None))}
print(json.dumps({"modules": modules, "builtin": sorted(sys.builtin_module_names), "version": list(sys.version_info[:2])}))
'''


def module_path():
    """The bundle's module path, relative to its folder: the bytecode archive, then the extension modules."""
    return [f"python{sys.version_info[0]}{sys.version_info[1]}.zip", "lib-dynload"]


def bundle_problem(plan):
    """Why no interpreter can be carried with this build (a str), or None; ``plan`` is the loader's."""
    if plan.problem is not None:
        return plan.problem
    if not (_stdlib() / "os.py").is_file():
        return f"the standard library of this Python is not at {_stdlib()}"
    return None


def _stdlib():
    return Path(sysconfig.get_paths()["stdlib"])


def _dynload():
    return Path(sysconfig.get_config_var("DESTSHARED") or _stdlib() / "lib-dynload")


def record_imports(resources_dir, fmi):
    """The modules a run of the FMU's code imports (its resources folder unpacked at ``resources_dir``):
    ``{name: {"origin", "package"}}`` for every module but those of the FMU itself."""
    done = subprocess.run([sys.executable, "-I", "-S", "-B", "-X", "utf8", "-c", _DRIVER, str(resources_dir), str(fmi)],
                          capture_output=True, text=True, timeout=300, cwd=resources_dir)
    if done.returncode != 0:
        raise RuntimeError(f"the run that finds the modules the FMU imports failed: {done.stderr.strip()[-2000:]}")
    record = json.loads(done.stdout.splitlines()[-1])
    resources = str(Path(resources_dir).resolve())
    return {name: info for name, info in record["modules"].items()
            if not (info["origin"] or "").startswith(resources)}


_PACKED = "members.zip"  # beside the bundle's folder: its files compressed once, for every FMU


@dataclass(frozen=True)
class Bundle:
    """A made bundle: its folder (in the cache or a work folder) and its manifest."""

    folder: Path
    manifest: dict

    def members(self):
        """(path in the folder, relative name) of every file, the manifest last."""
        files = sorted(p for p in self.folder.rglob("*") if p.is_file() and p.name != MANIFEST)
        return [(p, p.relative_to(self.folder).as_posix()) for p in files] + [
            (self.folder / MANIFEST, MANIFEST)]

    def add_to(self, fmu, prefix):
        """Add the bundle's files to the zip archive ``fmu`` under ``prefix``, as compressed once.

        Deflating 8 MB takes a third of a second; every FMU of a build would pay it.  The members are
        copied from :data:`_PACKED` as they stand, compressed data, CRC and sizes, under their new names."""
        packed = self.folder.parent / _PACKED
        if not packed.is_file():
            with zipfile.ZipFile(packed, "w", zipfile.ZIP_DEFLATED) as z:
                for path, name in self.members():
                    z.write(path, name)
        with zipfile.ZipFile(packed) as source, open(packed, "rb") as raw, zipfile.ZipFile(fmu, "a") as out:
            for info in source.infolist():
                raw.seek(info.header_offset)
                header = raw.read(30)
                if header[:4] != b"PK\x03\x04":
                    raise RuntimeError(f"{packed}: not a zip archive made by this module")
                name_length, extra_length = struct.unpack("<HH", header[26:30])
                raw.seek(info.header_offset + 30 + name_length + extra_length)
                data = raw.read(info.compress_size)
                copy = zipfile.ZipInfo(prefix + info.filename, info.date_time)
                copy.compress_type, copy.CRC = info.compress_type, info.CRC
                copy.compress_size, copy.file_size = info.compress_size, info.file_size
                copy.external_attr = info.external_attr
                copy.header_offset = out.fp.tell()
                out.fp.write(copy.FileHeader())
                out.fp.write(data)
                out.filelist.append(copy)
                out.NameToInfo[copy.filename] = copy
                out.start_dir = out.fp.tell()  # where zipfile writes the central directory at close
                out._didModify = True


def _classify(modules):
    """Source modules (name, file, package), extension modules (name, file), frozen and built-in names."""
    stdlib, dynload = _stdlib().resolve(), _dynload().resolve()
    sources, extensions, frozen, builtin = [], [], [], []
    for name, info in sorted(modules.items()):
        if info is None:  # blocked in the run (_DRIVER)
            continue
        origin = info["origin"]
        if origin == "built-in":
            builtin.append(name)
        elif origin == "frozen":
            frozen.append(name)
        elif origin and origin.endswith(".py"):
            path = Path(origin).resolve()
            if stdlib not in path.parents:
                raise RuntimeError(f"the FMU's code imports {name} from {path}, outside the standard library: "
                                   "an FMU carries the standard library only")
            sources.append((name, path, info["package"]))
        elif origin and origin.endswith(".so"):
            extensions.append((name, Path(origin).resolve()))
        elif origin is None and name in sys.builtin_module_names:
            builtin.append(name)
        # a namespace package or a module without an origin: nothing to carry
    return sources, extensions, frozen, builtin


def _linked(files):
    """The shared libraries ``files`` (ELF) link beyond the runtime, with all of theirs: {soname: path}."""
    found, queue = {}, list(files)
    while queue:
        path = queue.pop()
        done = subprocess.run(["ldd", str(path)], capture_output=True, text=True)
        for line in done.stdout.splitlines():
            parts = line.split()
            if len(parts) >= 3 and parts[1] == "=>" and parts[0] not in RUNTIME_LIBRARIES and parts[0] not in found:
                if parts[2] == "not":
                    raise RuntimeError(f"{path} links {parts[0]}, which this machine does not have")
                found[parts[0]] = Path(parts[2]).resolve()
                queue.append(found[parts[0]])
    return found


def _stripped(source, target):
    """``source`` copied to ``target``, its symbols and debugging information stripped where ``strip`` exists."""
    strip = shutil.which("strip")
    if strip:
        done = subprocess.run([strip, "--strip-unneeded", "-o", str(target), str(source)], capture_output=True)
        if done.returncode == 0:
            return target
    shutil.copyfile(source, target)
    return target


def _licenses(linked):
    """CPython's license, and the Debian copyright files of the libraries carried, by name."""
    texts = {"CPython": (_stdlib() / "LICENSE.txt").read_text(errors="replace")}
    for soname, path in linked.items():
        package = soname.split(".so")[0]
        for candidate in Path("/usr/share/doc").glob(f"{package}*/copyright"):
            texts[package] = candidate.read_text(errors="replace")
            break
    return texts


def make_bundle(modules):
    """The bundle of this interpreter with ``modules`` (from :func:`record_imports`), from the cache or made."""
    from ...cache import cache_dir, prune
    from . import loader_plan

    plan = loader_plan()
    libpython = Path(plan.libpython).resolve()
    sources, extensions, frozen, builtin = _classify(modules)
    key = hashlib.sha256(json.dumps([
        sys.version, str(libpython), libpython.stat().st_size, libpython.stat().st_mtime_ns,
        [(n, str(p), p.stat().st_mtime_ns) for n, p, _ in sources], [(n, str(p)) for n, p in extensions],
    ]).encode()).hexdigest()[:32]
    cached = cache_dir("bundles", key)
    if (cached / "bundle" / MANIFEST).is_file():
        os.utime(cached)
        return Bundle(cached / "bundle", json.loads((cached / "bundle" / MANIFEST).read_text()))
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    work = Path(tempfile.mkdtemp(prefix="wmr_bundle_"))
    try:
        folder = work / "bundle"
        (folder / "lib-dynload").mkdir(parents=True)
        (folder / "lib").mkdir()
        _stripped(libpython, folder / plan.soname)
        archive = module_path()[0]
        stdlib = _stdlib().resolve()
        with zipfile.ZipFile(folder / archive, "w", zipfile.ZIP_STORED) as z:  # the FMU's zip compresses it
            for name, path, package in sources:
                compiled = work / "module.pyc"
                relative = path.relative_to(stdlib).as_posix()
                py_compile.compile(str(path), cfile=str(compiled), dfile=relative, doraise=True,
                                   invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
                z.write(compiled, relative[:-3] + ".pyc")
        for name, path in extensions:
            _stripped(path, folder / "lib-dynload" / path.name)
        linked = _linked([p for _, p in extensions])
        for soname, path in linked.items():
            _stripped(path, folder / "lib" / soname)
        binaries = [folder / plan.soname, *(folder / "lib-dynload").iterdir(), *(folder / "lib").iterdir()]
        manifest = {
            "python": version,
            "libpython": plan.soname,
            "path": module_path(),
            "preload": [f"lib/{soname}" for soname in linked],
            "modules": sorted([n for n, _, _ in sources] + [n for n, _ in extensions]),
            "frozen": frozen,
            "builtin": builtin,
            "glibc": elf.oldest_glibc(p.read_bytes() for p in binaries),
            "licenses": _licenses(linked),
        }
        (folder / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = cached.with_name(f".{cached.name}.{os.getpid()}.part")
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(folder, partial / "bundle")
        try:
            os.replace(partial, cached)
        except OSError:  # made by another process meanwhile
            shutil.rmtree(partial, ignore_errors=True)
        prune(cached.parent)
        if (cached / "bundle" / MANIFEST).is_file():
            return Bundle(cached / "bundle", manifest)
        kept = Path(tempfile.mkdtemp(prefix="wmr_bundle_"))  # no cache: this build's own copy
        shutil.copytree(folder, kept / "bundle")
        return Bundle(kept / "bundle", manifest)
    finally:
        shutil.rmtree(work, ignore_errors=True)
