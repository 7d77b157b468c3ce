"""wmr-cosim: PI-fuzzy tracking control of a wheeled mobile robot as FMI co-simulation components.

Layout: :mod:`wmr_cosim.core` holds the math of the paper (standard library only,
it travels inside the FMUs); :mod:`wmr_cosim.components` the four FMU types;
:mod:`wmr_cosim.ssp` the system description; :mod:`wmr_cosim.orchestrator` the
master algorithms on fmpy; :mod:`wmr_cosim.design` the design tools.
"""

import os

__version__ = "0.1.0"

# One BLAS thread unless the user chose otherwise (before numpy is imported, which starts
# OpenBLAS's pool). Nothing here does linear algebra large enough to gain from a pool, and
# a Python process that had run pythonfmu FMUs aborted at exit in about one run in ten
# ("corrupted double-linked list", "corrupted unsorted chunks") while OpenBLAS joined its
# threads and glibc freed their cached stacks; with no pool: none in 45 runs.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
