"""pytest plugin for mutation runs (docs/mutation.md): the cheap tests of a selection first.

mutmut runs, for each mutant, the tests that called the mutated function, and stops at the first
failure (``-x``); it passes them in no particular order. Run first, the unit tests kill most
mutants before any test sets up the FMU build or a paper-case run (seconds each), so a killed
mutant costs a fraction of a second. Whole modules move, each in its own order: tests of one
module may share a module-scoped fixture and rely on their order.
"""

# Fixtures whose setup builds the FMUs or runs the paper case (tests/conftest.py and test modules).
EXPENSIVE = {"cli_build", "fmu_dir", "paper_ssp", "runs", "paper_run", "result", "figures", "paper_runs",
             "diverged", "gauss_seidel", "references", "complete_run", "out", "paper_folder", "ssp"}


def pytest_collection_modifyitems(session, config, items):
    # Whole modules move, each keeping its own order, so module-scoped fixtures are set up once.
    def cost(item):
        fixtures = set(getattr(item, "fixturenames", ()))
        return 2 if fixtures & {"runs", "paper_run", "paper_runs"} else 1 if fixtures & EXPENSIVE else 0

    modules = {}
    for item in items:
        modules.setdefault(item.module.__name__ if item.module else item.nodeid.split("::")[0], []).append(item)
    ordered = sorted(modules.values(), key=lambda group: max(cost(item) for item in group))
    items[:] = [item for group in ordered for item in group]
