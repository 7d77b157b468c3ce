"""wmr-cosim: PI-fuzzy tracking control of a wheeled mobile robot as FMI co-simulation components.

Layout: :mod:`wmr_cosim.core` holds the math of the paper (standard library only,
it travels inside the FMUs); :mod:`wmr_cosim.components` the four FMU types;
:mod:`wmr_cosim.ssp` the system description; :mod:`wmr_cosim.orchestrator` the
master algorithms on fmpy; :mod:`wmr_cosim.design` the design tools.
"""

__version__ = "0.1.0"
