"""SSP 1.0 system structure descriptions: read, write, validate, and the paper case.

:mod:`.model` is the in-memory form the orchestrator works with; :mod:`.ssd` reads
and writes ``.ssd``/``.ssv`` files and ``.ssp`` archives, validating against the
official SSP 1.0 XML schemas; :mod:`.paper_case` writes the system of Fig. 3.
"""
