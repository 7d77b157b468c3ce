"""pytest plugin for mutation runs (docs/mutation.md): the cheap tests of a selection first.

mutmut runs, for each mutant, the tests that called the mutated function, and stops at the first
failure (``-x``); it passes them in no particular order. Run first, the unit tests kill most
mutants before any test sets up the FMU build or a paper-case run (seconds each), so a killed
mutant costs a fraction of a second. Whole modules move, each in its own order: tests of one
module may share a module-scoped fixture and rely on their order.
"""

import os

# Fixtures whose setup builds the FMUs or runs the paper case (tests/conftest.py and test modules).
EXPENSIVE = {"cli_build", "fmu_dir", "paper_ssp", "runs", "paper_run", "result", "figures", "paper_runs",
             "diverged", "gauss_seidel", "references", "complete_run", "out", "paper_folder", "ssp"}


def _builds_or_spawns(module):
    """Whether a test module starts processes or builds FMUs in its tests' bodies."""
    names = vars(module)
    return "subprocess" in names or any(getattr(v, "__name__", "").startswith("wmr_cosim.components.build")
                                        or getattr(v, "__module__", "") == "wmr_cosim.components.build"
                                        for v in names.values())


def pytest_collection_modifyitems(session, config, items):
    # Whole modules move, each keeping its own order, so module-scoped fixtures are set up once.
    def cost(item):
        fixtures = set(getattr(item, "fixturenames", ()))
        return 2 if fixtures & {"runs", "paper_run", "paper_runs"} else 1 if fixtures & EXPENSIVE else 0

    modules = {}
    for item in items:
        modules.setdefault(item.module, []).append(item)
    if os.environ.get("WMR_MUTATION_TESTS") == "unit":
        # For the core: only the modules that never build an FMU, run a paper case or start a process.
        keep = {m for m, group in modules.items() if max(map(cost, group)) == 0 and not _builds_or_spawns(m)}
        config.hook.pytest_deselected(items=[i for m, group in modules.items() if m not in keep for i in group])
        modules = {m: group for m, group in modules.items() if m in keep}
    ordered = sorted(modules.values(), key=lambda group: max(cost(item) for item in group))
    items[:] = [item for group in ordered for item in group]
