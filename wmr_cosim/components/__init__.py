"""The FMU types of the system of Fig. 3: plant, PI-fuzzy controller, planner, disturbance.

Each folder ``<name>_fmu`` holds the component's declaration (``component.py``: its
variables and its block over :mod:`wmr_cosim.core`) and a README; :mod:`.registry` lists
the components once.  :mod:`.fmi2` is the FMI glue they share; :mod:`.build` packs them
with pythonfmu, writing each FMU's thin slave module from the declaration.
"""
