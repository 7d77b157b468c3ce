"""The orchestrator: SSP systems of FMUs co-simulated on fmpy.

* :mod:`.system` joins an SSP structure with its FMUs and checks wiring and parameters;
* :mod:`.master` is the fixed-step master, :mod:`.algorithms` its algorithms by name (Gauss-Seidel, Jacobi);
* :mod:`.simulate` resolves the settings and runs an SSP: :func:`simulate_ssp`;
* :mod:`.results` writes what a run produced (its figures: :mod:`wmr_cosim.figures.run`);
* :mod:`.in_process` runs a system from its components' core blocks, the reference.

From Python::

    from wmr_cosim.orchestrator import simulate_ssp
    result = simulate_ssp("results/fmus/paper_case.ssp", algorithm="jacobi")
    x = result.signal("plant.x")
"""

__all__ = ["simulate_ssp"]


def __getattr__(name):
    # simulate_ssp on first use: the table of algorithms (.algorithms) is importable without fmpy.
    if name == "simulate_ssp":
        from .simulate import simulate_ssp

        return simulate_ssp
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
