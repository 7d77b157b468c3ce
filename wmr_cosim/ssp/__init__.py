"""SSP 1.0 and SSP 2.0 system structure descriptions: read, write, validate, and the paper case.

:mod:`.model` is the in-memory form the orchestrator works with; :mod:`.read` reads
and :mod:`.write` writes ``.ssd``/``.ssv`` files and ``.ssp`` archives, both validating
against the official SSP 1.0 XML schemas (:mod:`.schema`) and sharing the names,
namespaces, value types and units of :mod:`.common`; :mod:`.ssp2` is what SSP 2.0 says
differently (its version, FMI 3.0's type names, its schemas), for systems over FMI 3.0
FMUs; :mod:`.paper_case` writes the system of Fig. 3.
"""
