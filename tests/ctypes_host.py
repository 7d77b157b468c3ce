"""A minimal FMI 2.0 host in Python with ctypes alone, for interpreters that have no fmpy: it instantiates an
unpacked FMU, steps it once, and prints what the FMU's code ran on as JSON: the interpreter's version and
the entries of sys.path that the FMU's bundle added.

    python ctypes_host.py DIR MODEL
"""

import ctypes
import json
import re
import sys

folder, model = sys.argv[1], sys.argv[2]
guid = re.search(r'guid="([^"]+)"', open(f"{folder}/modelDescription.xml").read()).group(1)
library = ctypes.CDLL(f"{folder}/binaries/linux64/{model}.so")
Logger = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
logger = Logger(lambda env, name, status, category, message: print(message.decode(), file=sys.stderr))
libc = ctypes.CDLL(None)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", Logger), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("environment", ctypes.c_void_p)]


callbacks = Callbacks(logger, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p),
                      None, None)
library.fmi2Instantiate.restype = ctypes.c_void_p
instance = ctypes.c_void_p(library.fmi2Instantiate(model.encode(), 1, guid.encode(),
                                                   f"file://{folder}/resources".encode(), ctypes.byref(callbacks), 0, 0))
zero = ctypes.c_double(0.0)
statuses = [library.fmi2SetupExperiment(instance, 0, zero, zero, 0, zero), library.fmi2EnterInitializationMode(instance),
            library.fmi2ExitInitializationMode(instance), library.fmi2DoStep(instance, zero, ctypes.c_double(0.1), 1)]
print(json.dumps({"statuses": statuses, "version": list(sys.version_info[:2]),
                  "bundle_entries": [p for p in sys.path if p.startswith(f"{folder}/binaries/")], "path": sys.path}))
