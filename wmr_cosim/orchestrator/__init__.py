"""The orchestrator: SSP systems of FMUs co-simulated on fmpy.

* :mod:`.system` joins an SSP structure with its FMUs and checks wiring and parameters;
* :mod:`.master` is the fixed-step master (Gauss-Seidel, Jacobi);
* :mod:`.simulate` resolves the settings and runs an SSP: :func:`simulate_ssp`;
* :mod:`.results` writes what a run produced (its figures: :mod:`wmr_cosim.figures.run`);
* :mod:`.in_process` runs the loop of Fig. 3 from the core math, the reference.

From Python::

    from wmr_cosim.orchestrator import simulate_ssp
    result = simulate_ssp("results/fmus/paper_case.ssp", algorithm="jacobi")
    x = result.signal("plant.x")
"""

from .simulate import simulate_ssp

__all__ = ["simulate_ssp"]
