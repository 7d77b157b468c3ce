"""pytest plugin for mutation runs (docs/mutation.md): the cheap tests of a selection first.

mutmut runs, for each mutant, the tests that called the mutated function, and stops at the first
failure (``-x``); it passes them in no particular order. Run first, the unit tests kill most
mutants before any test sets up the FMU build or a paper-case run (seconds each), so a killed
mutant costs a fraction of a second. Whole modules move, each in its own order: tests of one
module may share a module-scoped fixture and rely on their order.

mutmut records which functions each test calls between that test's start and its teardown, so
what a module- or session-scoped fixture calls when it is set up counts only for the first test
that asks for it: a mutant reached only through the fixture (one in the orchestrator, through the
paper-case runs) would be tried with that one test, not with the tests that check the fixture's
result. In mutmut's statistics run this plugin therefore also counts, for every test, what each
of its fixtures called when it was set up (its own fixtures' setups included).
"""

import os

import pytest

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


_FIXTURE_CALLS = {}  # fixture definition -> the mutated functions its setup called (statistics run)


def _statistics_run():
    return os.environ.get("MUTANT_UNDER_TEST") == "stats"  # set by mutmut for that run


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef, request):
    if not _statistics_run():
        yield
        return
    from mutmut.state import state

    outer, state()._stats = state()._stats, set()  # the trampolines add each call's name to this set
    try:
        yield
    finally:
        calls = state()._stats
        _FIXTURE_CALLS.setdefault(fixturedef, set()).update(calls)
        state()._stats = outer | calls  # a fixture that asks for this one called it too


@pytest.hookimpl(tryfirst=True)  # before mutmut's own teardown hook files the calls under the test
def pytest_runtest_teardown(item, nextitem):
    if not _statistics_run():
        return
    from mutmut.state import state

    info = getattr(item, "_fixtureinfo", None)  # a test function's fixtures
    for definitions in (info.name2fixturedefs.values() if info else ()):
        state()._stats.update(_FIXTURE_CALLS.get(definitions[-1], ()))
