"""wmr-cosim: PI-fuzzy tracking control of a wheeled mobile robot as FMI co-simulation components.

Layout: :mod:`wmr_cosim.core` holds the math of the paper (standard library only,
it travels inside the FMUs); :mod:`wmr_cosim.components` the four FMU types;
:mod:`wmr_cosim.ssp` the system description; :mod:`wmr_cosim.orchestrator` the
master algorithms on fmpy; :mod:`wmr_cosim.design` the design tools.
"""

import os

__version__ = "0.1.0"

# One BLAS thread unless the user chose otherwise (before numpy is imported, which starts
# OpenBLAS's pool). Nothing here does linear algebra large enough to gain from a pool.  (A
# process that had run pythonfmu FMUs aborted at exit now and then while OpenBLAS joined its
# threads: the heap had been corrupted before, by pythonfmu's library releasing its state twice
# at exit, which the FMUs' loader now prevents; README, "Aborts at exit".)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
