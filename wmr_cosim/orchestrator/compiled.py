"""The master's stepping loop compiled: :file:`compiled_loop.c`, built once per user and source.

The loop makes the same FMI calls in the same order on the same arrays as the Python loop
of :mod:`.master`, so its results are the same to the bit; what it saves is the interpreter
between the calls (about 40 % of a macro step of the paper case, benchmarks/notes).

It is compiled with the system's C compiler (``$CC`` or ``cc``) the first time it is needed,
into the user's cache (:mod:`wmr_cosim.cache`) under a name that holds the digest of the source, and loaded from
there by every later process.  Without a compiler, or if compiling fails, the master runs
its Python loop, which gives the same results.  ``WMR_COSIM_LOOP=python`` asks for the
Python loop; ``WMR_COSIM_LOOP=compiled`` makes a missing compiled loop an error.
"""

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from ..cache import cache_dir
from ..core.errors import UserError

__all__ = ["SOURCE", "loop_library", "CompiledLoop", "loop_choice", "compilable"]

SOURCE = Path(__file__).resolve().parent / "compiled_loop.c"
_FLAGS = ["-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-fvisibility=hidden"]


class _Element(ctypes.Structure):
    _fields_ = [
        ("set_real", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
        ("component", ctypes.c_void_p), ("in_vr", ctypes.c_void_p), ("n_in", ctypes.c_size_t),
        ("in_buf", ctypes.c_void_p), ("gather", ctypes.c_void_p), ("out_vr", ctypes.c_void_p),
        ("n_out", ctypes.c_size_t), ("out", ctypes.c_void_p),
    ]


class _Failure(ctypes.Structure):
    _fields_ = [("k", ctypes.c_long), ("element", ctypes.c_long), ("call", ctypes.c_int)]


CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")


def _compiler():
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    return shutil.which(cc.split()[0]) or shutil.which("cc")


def _library_path():
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(_FLAGS).encode()).hexdigest()[:16]
    return cache_dir() / f"loop-{digest}-{sys.implementation.cache_tag}-{os.uname().machine}.so"


_LOADED = {}


def loop_library():
    """``(library, None)`` with the compiled loop loaded, or ``(None, why not)``; once per process."""
    if "result" in _LOADED:
        return _LOADED["result"]
    path = _library_path()
    problem = None
    if not path.is_file():
        compiler = _compiler()
        if compiler is None:
            problem = "no C compiler (set CC or install gcc)"
        else:
            problem = _compile(compiler, path)
    library = None
    if problem is None:
        try:
            library = ctypes.PyDLL(str(path))  # keeps the interpreter lock: the FMUs run Python
            function = library.wmr_loop
            function.restype = ctypes.c_int
            function.argtypes = [ctypes.POINTER(_Element), ctypes.c_long, ctypes.c_int, ctypes.c_double,
                                 ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                 ctypes.c_void_p, ctypes.c_long, ctypes.POINTER(_Failure)]
        except (OSError, AttributeError) as e:
            library, problem = None, f"the compiled loop {path} does not load: {e}"
    _LOADED["result"] = (library, problem)
    return _LOADED["result"]


def _compile(compiler, path):
    """Compile the loop into ``path`` (written whole, then renamed); None, or why it failed."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=path.parent, prefix=".loop-") as tmp:
            partial = Path(tmp) / path.name
            result = subprocess.run([compiler, *_FLAGS, "-o", str(partial), str(SOURCE)], capture_output=True,
                                    text=True)
            if result.returncode != 0:
                return f"compiling the loop failed: {(result.stderr or result.stdout).strip()}"
            os.replace(partial, path)
    except OSError as e:
        return f"the compiled loop cannot be written to {path.parent}: {e}"
    return None


def loop_choice():
    """'compiled' or 'python': which loop the master runs here, from ``WMR_COSIM_LOOP`` and the compiler.

    Raises UserError for another value of ``WMR_COSIM_LOOP``, and when it asks for the compiled
    loop and that cannot be had.
    """
    wanted = os.environ.get("WMR_COSIM_LOOP", "").strip().lower()
    if wanted not in ("", "python", "compiled"):
        raise UserError(f"WMR_COSIM_LOOP={os.environ['WMR_COSIM_LOOP']!r} is not a loop: use 'compiled' or 'python'")
    if wanted == "python":
        return "python"
    library, problem = loop_library()
    if library is not None:
        return "compiled"
    if wanted == "compiled":
        raise UserError(f"WMR_COSIM_LOOP=compiled, but {problem}")
    return "python"


def _address(function):
    return ctypes.cast(function, ctypes.c_void_p).value


def compilable(elements):
    """Whether the compiled loop can make the calls of ``elements`` (per element ``(Inputs, Step, Outputs)``):
    every one a C function of an FMI 2.0 library (the C loop calls them with FMI 2.0's signatures), or the
    same shape exported by this project's FMI 3.0 loader (``wmr_set_float64``, ``wmr_do_step``,
    ``wmr_get_float64``), not a Python callable standing in for one (another FMI 3.0 slave's, say)."""
    for inputs, step, outputs in elements:
        for function, names in ((inputs.set_real, ("fmi2SetReal", "wmr_set_float64")),
                                (step.do_step, ("fmi2DoStep", "wmr_do_step")),
                                (outputs.get_real, ("fmi2GetReal", "wmr_get_float64"))):
            if not isinstance(function, ctypes._CFuncPtr) or getattr(function, "__name__", None) not in names:
                return False
    return True


class CompiledLoop:
    """The compiled loop over one execution's plans.

    ``elements`` holds per element, in stepping order, ``(Inputs, Step, Outputs)`` as
    :class:`.master.Execution` prepares them; ``values`` is the flat ctypes array of outputs and
    ``data`` the result array (rows of ``len(values)`` doubles, ``data.strides[0]`` bytes apart).
    """

    def __init__(self, elements, values, n_values, data, jacobi):
        library, problem = loop_library()
        if library is None:
            raise RuntimeError(problem)
        self._function = library.wmr_loop
        self._keep = []
        self._array = (_Element * len(elements))()
        for slot, (inputs, step, outputs) in zip(self._array, elements):
            gather = (ctypes.c_long * max(1, inputs.n))(*[j for _, j in sorted(inputs.gather)])
            self._keep.append(gather)
            slot.set_real = _address(inputs.set_real)
            slot.do_step = _address(step.do_step)
            slot.get_real = _address(outputs.get_real)
            slot.component = step.comp.value if isinstance(step.comp, ctypes.c_void_p) else step.comp
            slot.in_vr = ctypes.addressof(inputs.vr)
            slot.n_in = inputs.n
            slot.in_buf = ctypes.addressof(inputs.buf)
            slot.gather = ctypes.addressof(gather)
            slot.out_vr = ctypes.addressof(outputs.vr)
            slot.n_out = outputs.n
            slot.out = ctypes.cast(outputs.ptr, ctypes.c_void_p).value
        self._slaves = [step.slave for _, step, _ in elements]
        self._n = len(elements)
        self._jacobi = 1 if jacobi else 0
        self._values = ctypes.addressof(values)
        self._n_values = n_values
        self._data = data.ctypes.data
        self._stride = data.strides[0] // data.itemsize
        self._failure = _Failure()

    def run(self, k0, k1, t0, h):
        """Steps ``k0 .. k1 - 1``; returns None, or ``(k, slave, call, status)`` of the call that failed."""
        status = self._function(self._array, self._n, self._jacobi, t0, h, k0, k1, self._values, self._n_values,
                                self._data, self._stride,
                                ctypes.byref(self._failure))
        if status == 0:
            return None
        f = self._failure
        return f.k, self._slaves[f.element], CALLS[f.call], status
