"""One FMU instance of the system, on fmpy's ``FMU2Slave`` or ``FMU3Slave``, with its FMI log and prepared calls.

Besides fmpy's convenience methods (used for setup and initialization), a slave hands
the master the raw FMI functions of its shared library: the stepping loop calls them
with value-reference and value arrays prepared once, so a macro step allocates nothing.
The master calls them in FMI 2.0's shape, ``set_real(c, vr, n, values)``,
``do_step(c, t, h, flag)``, ``get_real(c, vr, n, values)``: for an FMI 2.0 FMU they are
``fmi2SetReal``, ``fmi2DoStep`` and ``fmi2GetReal`` themselves; for an FMI 3.0 FMU of this
project, the three functions its loader exports in that shape (``wmr_set_float64``,
``wmr_do_step``, ``wmr_get_float64``: fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64 with the
arguments FMI 3.0 has more); for any other FMI 3.0 FMU, those FMI 3.0 functions behind a Python
closure that adds the arguments (the number of values; the step's output flags, in buffers made
once).  So one master runs FMI 2.0, FMI 3.0, and systems mixing them; the compiled stepping loop
calls the C functions (orchestrator.compiled.compilable).

After a call returns ``fmi2Fatal`` the instance is abandoned: FMI 2.0 allows no call
but ``fmi2FreeInstance`` then, and pythonfmu 0.7 has already released the instance's
Python objects at the fatal error and would release them a second time in
``fmi2FreeInstance``, crashing the process.  The instance's memory is left to the
end of the process.

FMU shared libraries are loaded once per process and never unloaded.  Unloading a
pythonfmu library (``dlclose``, which fmpy's ``freeInstance`` does) corrupts the heap
of the process, which then aborts at exit ("corrupted double-linked list", in glibc's
thread cleanup).  So each FMU is unpacked once, by content, into the user's cache (kept for
later processes), and an instance is freed with ``fmi2FreeInstance`` alone; loading the
same FMU again reuses the library.
"""

import atexit
import compileall
import ctypes
import hashlib
import itertools
import os
import shutil
import tempfile
import threading
import weakref
from collections import deque
from pathlib import Path

import fmpy
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import (FMU3Slave, fmi3Boolean, fmi3Float64, fmi3InstanceEnvironment, fmi3IntermediateUpdateCallback,
                       fmi3LogMessageCallback, fmi3ValueReference)
from fmpy.fmi3 import printLogMessage as print_fmi3_message

from ..archive import safe_unpack
from ..cache import cache_dir, prune
from ..components.loader.bundle import FOLDER as BUNDLE
from ..components.loader.elf import cut_short
from ..core.errors import UserError

__all__ = ["FmuSlave", "FmiLog", "extracted_fmu", "STATUS_NAMES", "FMI_OK", "FMI_WARNING", "FMI_DISCARD", "FMI_FATAL"]

FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR, FMI_FATAL = range(5)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


def _dispatch(env, instance, status, category, message):
    """The one Python logger behind fmpy's native formatting proxy, for the whole process.

    fmpy's proxy (``addLoggerProxy``) formats printf-style messages natively and then
    calls a single process-wide Python logger: the one registered last.  A logger that
    belonged to one run would dangle once that run is gone, and every later message
    (of any fmpy user) would call freed memory.  So this function is registered once and
    lives as long as the process; it routes each message by the FMU's component
    environment to the :class:`FmiLog` that instantiated it, and hands messages of other
    hosts (fmpy's own callbacks pass no environment) to fmpy's default printer.
    """
    log = _LOGS.get(env or 0)
    if log is None:
        printLogMessage(env, instance, status, category, message)
    else:
        log.record(instance, status, message)


def _dispatch3(env, status, category, message):
    """:func:`_dispatch` for FMI 3.0, whose logger is told no instance name: the instance
    environment names the instance (:data:`_FMI3_INSTANCES`)."""
    entry = _FMI3_INSTANCES.get(env or 0)
    log = entry[0]() if entry else None
    if log is None:
        print_fmi3_message(env, status, category, message)
    else:
        log.record(entry[1], status, message)


_FMI3_INSTANCES = {}  # instance environment -> (weak reference to its FmiLog, instance name as bytes)
_FMI3_LOGGER = fmi3LogMessageCallback(_dispatch3)  # referenced for the life of the process
_LOGS = weakref.WeakValueDictionary()  # component environment -> FmiLog
_LOG_IDS = itertools.count(1)
_PYTHON_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)  # referenced for the life of the process
_PROXY = []  # the native formatting logger, once registered


def _process_logger():
    """The logger function pointer FMUs get: fmpy's formatting proxy in front of :func:`_dispatch`."""
    if not _PROXY:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _PYTHON_LOGGER
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))  # now callbacks.logger is the proxy
        except Exception:  # pragma: no cover - no proxy library on this platform: unformatted messages
            pass
        _PROXY.append(callbacks.logger)
    return _PROXY[0]


class FmiLog:
    """The FMI callbacks of one system's instances, and the latest messages by instance name.

    Only the last ``keep`` messages of each instance are kept: an FMU that logs at every
    step must not fill the memory of a long run.  Several FmiLogs may live in one process
    (runs side by side in a notebook or a sweep); messages find theirs by the component
    environment, so element names may repeat across them.
    """

    def __init__(self, keep=200):
        self.messages = {}
        self._keep = keep
        self._id = next(_LOG_IDS)
        _LOGS[self._id] = self
        self.callbacks = fmi2CallbackFunctions()
        with _LOAD_LOCK:
            self.callbacks.logger = _process_logger()
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks.componentEnvironment = self._id

    def record(self, instance, status, message):
        """Keep one message (the logger callback calls this)."""
        name = instance.decode("utf-8", "replace") if instance else ""
        text = message.decode("utf-8", "replace") if message else ""
        queue = self.messages.get(name)
        if queue is None:
            queue = self.messages[name] = deque(maxlen=self._keep)
        queue.append((status, text))

    def take(self, instance):
        """Remove and return the messages of ``instance``."""
        return list(self.messages.pop(instance, ()))


_EXTRACTED = {}  # SHA-256 of an FMU file -> the folder it is unpacked in
_ROOT = []
_EXTRACT_LOCK = threading.Lock()  # the cache and the unpacking, for runs in several threads
# Loading a library and instantiating: pythonfmu's first instantiation in a process starts the
# embedded interpreter's state for it, and fmpy's library loading is not safe to race either.
_LOAD_LOCK = threading.RLock()


class _FunctionsReadOnce:
    """fmpy's slave with its reading of the FMI functions' signatures done once per class.

    fmpy's ``_loadFunctions`` works out every function's argument and result types from the
    annotations of its Python methods (``inspect.signature``, 34 functions of FMI 2.0) for each instance:
    2.3 ms an FMU, half of a short run's set-up. The types are the class's, so the first instance
    keeps what fmpy's own reading set, and the others take it over onto their library's functions.
    """

    _signatures = None  # per class: {function name: (argnames, argtypes, restype)}

    def _loadFunctions(self):
        cls = type(self)
        if cls._signatures is None:
            super()._loadFunctions()
            cls._signatures = {name: (f.argnames, f.argtypes, f.restype) for name, f in self._functions.items()}
            return
        for name, (argnames, argtypes, restype) in cls._signatures.items():
            function = getattr(self.dll, name)
            function.argnames, function.argtypes, function.restype = argnames, argtypes, restype
            self._functions[name] = function


_RELEASED = set()  # the handles of the pythonfmu libraries whose state is released at exit


def _release_pythonfmu_state_at_exit(library):
    """Release the interpreter state of a pythonfmu library that is itself the FMU's binary, from Python's exit.

    pythonfmu's library (0.7, and pythonfmu3's) destroys its static ``std::shared_ptr`` state in an
    exit handler and then assigns nullptr to the destroyed pointer from its destructor function: a
    second release of freed memory, an abort now and then at exit (README, "Aborts at exit"). This
    project's FMUs have a loader that releases the state first; an FMU without one (built where
    there was no C compiler, or another tool's pythonfmu FMU) exports ``finalizePythonInterpreter``
    itself. Called from Python's exit functions, it empties the pointer before both of the
    library's releases, which then find nothing to release. (The ``wmr-cosim`` command runs the
    exit functions and then ends with ``os._exit``: this release runs there, the library's do not.)
    """
    try:
        release = library.finalizePythonInterpreter  # a loader's library hides it: it does this itself
    except AttributeError:
        return
    if library._handle not in _RELEASED:
        _RELEASED.add(library._handle)
        release.argtypes, release.restype = [], None
        atexit.register(release)


# fmpy tells the FMI version by the class name's prefix
class FMU2SlaveReadOnce(_FunctionsReadOnce, FMU2Slave):
    pass


class FMU3SlaveReadOnce(_FunctionsReadOnce, FMU3Slave):
    pass


def _one_line(text):
    """``text`` on one line: its non-empty lines joined by ': '."""
    return ": ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _fmu_member(name):
    """Whether an FMU member is needed to run it here: the model description, the resources and
    this platform's binaries, by FMI 2.0's or FMI 3.0's name of the platform (not the documentation,
    the sources or other platforms' binaries, nor the interpreter a self-contained FMU carries: this
    process runs Python, which the FMU's loader uses)."""
    return (name == "modelDescription.xml" or name.startswith("resources/")
            or any(name.startswith(f"binaries/{platform}/") and not name.startswith(f"binaries/{platform}/{BUNDLE}/")
                   for platform in (fmpy.platform, fmpy.platform_tuple)))


def _unpack_root():
    """Where FMUs are unpacked: the user's cache (shared by all processes), else a folder of this process;
    made again if it was removed since."""
    if _ROOT and not _ROOT[0].is_dir():
        _ROOT.clear()
    if not _ROOT:
        root = cache_dir("fmus")
        try:
            root.mkdir(parents=True, exist_ok=True)
            probe = tempfile.mkdtemp(dir=root, prefix=".probe-")
            os.rmdir(probe)
            prune(root)
        except OSError:  # not writable: unpack for this process alone
            root = Path(tempfile.mkdtemp(prefix="wmr_cosim_fmus_"))
            atexit.register(shutil.rmtree, root, True)
        _ROOT.append(root)
    return _ROOT[0]


_DIGESTS = {}  # (path, inode, size, mtime, ctime) -> SHA-256 of the file's bytes, this process's


def _content_digest(path):
    """The SHA-256 of the file at ``path``, read once per file as it stands (a self-contained FMU is 3 MB,
    and a run asks for each of its FMUs' twice)."""
    stat = os.stat(path)
    key = (os.path.realpath(path), stat.st_ino, stat.st_size, stat.st_mtime_ns, stat.st_ctime_ns)
    digest = _DIGESTS.get(key)
    if digest is None:
        with open(path, "rb") as f:
            digest = _DIGESTS[key] = hashlib.file_digest(f, "sha256").hexdigest()
        if len(_DIGESTS) > 4096:  # a long sweep over files written anew: keep the table small
            _DIGESTS.clear()
            _DIGESTS[key] = digest
    return digest


def extracted_fmu(fmu_path, limits=None, label=None):
    """The folder holding the FMU at ``fmu_path`` unpacked: once per user and content.

    Unpacked by :func:`wmr_cosim.archive.safe_unpack` within ``limits`` (messages name the
    FMU as ``label``, default its path) into the user's cache (:mod:`wmr_cosim.cache`),
    under the digest of the FMU's bytes, its Python compiled there: later processes reuse the
    folder and the bytecode, and later runs of this process too while the folder is there (it
    is unpacked again if the cache was removed meanwhile).  A failed unpacking leaves nothing behind.
    """
    digest = _content_digest(fmu_path)
    with _EXTRACT_LOCK:
        folder = _EXTRACTED.get(digest)
        if folder is None or not os.path.isdir(folder):  # the cache may be cleared while a process lives
            root = _unpack_root()
            target = root / digest[:32]
            if not target.is_dir():
                partial = tempfile.mkdtemp(dir=root, prefix=".part-")
                try:
                    safe_unpack(fmu_path, partial, _fmu_member, label or str(fmu_path), limits, "FMU")
                    # Its Python compiled once here, for every later process (also with PYTHONDONTWRITEBYTECODE).
                    compileall.compile_dir(os.path.join(partial, "resources"), quiet=2)
                    try:
                        os.replace(partial, target)
                    except OSError:
                        if not target.is_dir():  # another process renamed its copy first: use that one
                            raise
                finally:
                    shutil.rmtree(partial, ignore_errors=True)
            else:
                os.utime(target)  # in use: kept by prune
            folder = _EXTRACTED[digest] = str(target)
    return folder


class FmuSlave:
    """One instance ``name`` of the FMU at ``fmu_path``.

    Parameters
    ----------
    name : str
        Instance (SSP element) name.
    fmu_path : path
    model_description : fmpy.model_description.ModelDescription
    log : FmiLog
    """

    def __init__(self, name, fmu_path, model_description, log):
        self.name = name
        self.fmu_path = Path(fmu_path)
        self.md = model_description
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.log = log
        self.fatal = False
        self.instantiated = False
        self.fmi = 3 if model_description.fmiVersion.startswith("3.") else 2
        unzipdir = extracted_fmu(fmu_path)
        platform = fmpy.platform if self.fmi == 2 else fmpy.platform_tuple
        binary = Path(unzipdir, "binaries", platform, f"{model_description.coSimulation.modelIdentifier}.so")
        try:
            cut = cut_short(binary.read_bytes()) if binary.is_file() else None
        except OSError:
            cut = None  # fmpy says why it cannot be read
        if cut:  # loading it would be a SIGBUS of this process, not an error
            raise UserError(f"{name}: cannot load the binary of {self.fmu_path.name}: "
                            f"binaries/{platform}/{binary.name} is {cut}")
        try:
            with _LOAD_LOCK:
                self.fmu = (FMU2SlaveReadOnce if self.fmi == 2 else FMU3SlaveReadOnce)(
                    guid=model_description.guid,
                    unzipDirectory=unzipdir,
                    modelIdentifier=model_description.coSimulation.modelIdentifier,
                    instanceName=name,
                )
        except Exception as e:  # fmpy raises plain Exceptions and OSErrors for a library it cannot load
            raise UserError(f"{name}: cannot load the binary of {self.fmu_path.name}: {_one_line(str(e))}") from None
        _release_pythonfmu_state_at_exit(self.fmu.dll)

    # -- calls through fmpy, with the FMU's own words on failure ----------------------

    def call(self, what, function, *args):
        """Call an fmpy method; on failure raise FmiCallFailed with the FMU's log messages."""
        try:
            return function(*args)
        except FMICallException as e:
            if e.status >= FMI_FATAL:
                self.fatal = True
            raise FmiCallFailed(self, what, e.status, self.log.take(self.name)) from None

    def call_name(self, name):
        """The name of the FMI call ``name`` (FMI 2.0's) in this FMU's version."""
        return name if self.fmi == 2 else _FMI3_NAMES.get(name, name)

    def setup_experiment(self, start_time, stop_time):
        """fmi2SetupExperiment; FMI 3.0 has none: the times go with fmi3EnterInitializationMode."""
        self.times = (start_time, stop_time)
        if self.fmi == 2:
            self.call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start_time, stop_time)

    def enter_initialization_mode(self):
        if self.fmi == 2:
            return self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        start, stop = self.times
        return self.call("fmi3EnterInitializationMode", self.fmu.enterInitializationMode, None, start, stop)

    def exit_initialization_mode(self):
        return self.call(self.call_name("fmi2ExitInitializationMode"), self.fmu.exitInitializationMode)

    def _instantiate3(self):
        """fmi3InstantiateCoSimulation, with the process-wide logger and an environment naming this instance."""
        self._environment = next(_LOG_IDS)
        _FMI3_INSTANCES[self._environment] = (weakref.ref(self.log), self.name.encode("utf-8"))
        fmu = self.fmu
        none = (fmi3ValueReference * 0)()
        fmu.component = fmu.fmi3InstantiateCoSimulation(
            self.name.encode("utf-8"), self.md.guid.encode("utf-8"),
            (os.path.join(fmu.unzipDirectory, "resources") + os.path.sep).encode("utf-8"),
            fmi3Boolean(False), fmi3Boolean(True), fmi3Boolean(False), fmi3Boolean(False), none, 0,
            fmi3InstanceEnvironment(self._environment), _FMI3_LOGGER, fmi3IntermediateUpdateCallback())
        if not fmu.component:
            raise Exception("Failed to instantiate FMU")

    def instantiate(self):
        """fmi2Instantiate (fmi3InstantiateCoSimulation); an FMU that cannot be instantiated (its Python
        fails, say) is a UserError with the FMU's own words."""
        try:
            with _LOAD_LOCK:
                if self.fmi == 2:
                    self.fmu.instantiate(False, self.log.callbacks, True)
                else:
                    self._instantiate3()
        except Exception as e:  # fmpy: "Failed to instantiate model" when fmi2Instantiate returns NULL
            reason = "; ".join(_one_line(text) for level, text in self.log.take(self.name) if level >= FMI_WARNING)
            raise UserError(f"{self.name}: {self.fmu_path.name} cannot be instantiated: "
                            f"{reason or _one_line(str(e))}") from None
        self.instantiated = True
        self.component = self.fmu.component
        dll = self.fmu.dll
        # The raw functions, with the argument types fmpy set on them, in FMI 2.0's shape (module docstring).
        if self.fmi == 2:
            self.set_real, self.get_real, self.do_step = dll.fmi2SetReal, dll.fmi2GetReal, dll.fmi2DoStep
            return
        try:  # this project's loader
            shaped = dll.wmr_set_float64, dll.wmr_get_float64, dll.wmr_do_step
        except AttributeError:
            shaped = None
        if shaped is not None:
            values = (ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ctypes.c_double))
            for function, argtypes in zip(shaped, (values, values,
                                                   (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int))):
                function.argtypes, function.restype = argtypes, ctypes.c_int
            self.set_real, self.get_real, self.do_step = shaped
            return
        set_float64, get_float64, do_step = dll.fmi3SetFloat64, dll.fmi3GetFloat64, dll.fmi3DoStep
        # eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime (none is used here)
        self._step_flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        event, terminate, early, last = map(ctypes.byref, self._step_flags)
        self.set_real = lambda c, vr, n, values: set_float64(c, vr, n, values, n)
        self.get_real = lambda c, vr, n, values: get_float64(c, vr, n, values, n)
        self.do_step = lambda c, t, h, no_set: do_step(c, t, h, no_set, event, terminate, early, last)

    def set_values(self, values):
        """Set variables by name: ``values`` maps name -> Python value of the variable's type."""
        by_type = {}
        for name, value in values.items():
            v = self.variables[name]
            by_type.setdefault(v.type, ([], []))
            by_type[v.type][0].append(v.valueReference)
            by_type[v.type][1].append(value)
        for type_name, (vrs, vals) in by_type.items():
            self.call(f"fmi{self.fmi}Set{type_name}", getattr(self.fmu, f"set{_CALL_TYPES[type_name]}"), vrs, vals)

    def get_values(self, names):
        """Get variables by name; returns a dict name -> value."""
        out = {}
        by_type = {}
        for name in names:
            by_type.setdefault(self.variables[name].type, []).append(name)
        for type_name, group in by_type.items():
            vals = self.call(f"fmi{self.fmi}Get{type_name}", getattr(self.fmu, f"get{_CALL_TYPES[type_name]}"),
                             [self.variables[n].valueReference for n in group])
            out.update(zip(group, vals))
        return out

    def messages(self):
        """The FMU's log messages so far (and forget them)."""
        return self.log.take(self.name)

    def close(self):
        """Terminate and free the instance; after a fatal error leave it alone (module docstring)."""
        if not self.instantiated or self.fatal:
            _FMI3_INSTANCES.pop(getattr(self, "_environment", None), None)
            return
        try:
            try:
                self.fmu.terminate()  # its messages (one refusing it in initialization mode) go to this log
            except FMICallException:
                pass
            free = self.fmu.fmi2FreeInstance if self.fmi == 2 else self.fmu.fmi3FreeInstance
            free(self.component)  # the library stays loaded (module docstring)
        finally:
            self.instantiated = False
            _FMI3_INSTANCES.pop(getattr(self, "_environment", None), None)


# A variable's type -> the type in the name of fmpy's get/set method for it (FMI 2.0 and 3.0)
_CALL_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
               "String": "String", "Float64": "Float64", "Int32": "Int32"}
# FMI 2.0's names of the calls the master makes -> FMI 3.0's
_FMI3_NAMES = {"fmi2SetReal": "fmi3SetFloat64", "fmi2GetReal": "fmi3GetFloat64", "fmi2DoStep": "fmi3DoStep",
               "fmi2ExitInitializationMode": "fmi3ExitInitializationMode"}


class FmiCallFailed(Exception):
    """An FMI call of ``slave`` returned ``status``; ``messages`` is what the FMU logged."""

    def __init__(self, slave, what, status, messages):
        self.slave = slave
        self.what = what
        self.status = status
        self.messages = messages
        reason = "; ".join(text for level, text in messages if level >= FMI_WARNING and "PyObject_CallMethod" not in text)
        status_name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        super().__init__(f"{slave.name}: {what} failed ({status_name})" + (f": {reason}" if reason else ""))
        self.reason = reason
