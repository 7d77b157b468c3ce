"""The four FMU types of the system of Fig. 3: plant, PI-fuzzy controller, planner, disturbance.

Each folder ``<name>_fmu`` holds the component's interface table (``interface.py``),
its slave class (``wmr_<name>.py``, a thin layer over :mod:`wmr_cosim.core`) and a
README.  :mod:`.fmi2` is the FMI glue they share; :mod:`.build` packs them with
pythonfmu.
"""
