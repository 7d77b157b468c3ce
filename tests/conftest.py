"""Shared fixtures: the FMUs and the paper case built and run once per test session, and a small fmpy host
with a message log."""

import contextlib
import io
from types import SimpleNamespace

import wmr_cosim  # noqa: F401  (first: it keeps OpenBLAS to one thread before fmpy imports numpy; see there)

import atexit
import fcntl
import gc
import json
import os
import shutil
import tempfile
import zipfile

# Under mutmut (docs/mutation.md), which sets MUTANT_UNDER_TEST in every process of a run: the FMUs
# built once for all the run's mutant processes (tests/mutation_store.py).
MUTATION_RUN = "MUTANT_UNDER_TEST" in os.environ
if MUTATION_RUN:
    from tests.mutation_store import use_build_store

    use_build_store()

# The user's cache (unpacked FMUs, the compiled loop: wmr_cosim.cache) of this test session alone,
# shared by the processes the tests start.
if "WMR_COSIM_CACHE" not in os.environ:
    os.environ["WMR_COSIM_CACHE"] = tempfile.mkdtemp(prefix="wmr_cosim_test_cache_")
    atexit.register(shutil.rmtree, os.environ["WMR_COSIM_CACHE"], True)

# The package's bytecode written once, by the first process of the session (the pytest-xdist
# controller, or the one process with -n 0), for all the others: without it (a fresh clone, or
# PYTHONDONTWRITEBYTECODE set) every worker and every one of the hundred processes the tests start
# compiled wmr_cosim's modules again, 56 ms of each one's start. compileall skips what is current.
if "PYTEST_XDIST_WORKER" not in os.environ and not MUTATION_RUN:
    import compileall

    compileall.compile_dir(os.path.dirname(wmr_cosim.__file__), quiet=1)

import pytest
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.orchestrator.slave import extracted_fmu
from wmr_cosim.ssp.paper_case import write_paper_case


# pytest-xdist (--dist loadfile, pyproject.toml): test files that import the same slow library go to
# one worker as one unit, so that one worker imports it rather than both. python-control with the
# parts of scipy it takes (1 s; scipy.integrate and scipy.optimize, 0.5 s, also for the closed-form
# checks), themselves or through wmr_cosim.design's loops.
SHARING_IMPORTS = {
    "python-control": ("test_design_fig5.py", "test_design_lti.py", "test_design_sensitivity.py",
                       "test_mutants_fig5.py", "test_plant.py", "test_reference_filter.py", "test_mutants_core.py",
                       "test_c_host.py"),
}
_UNIT_OF_FILE = {name: unit for unit, names in SHARING_IMPORTS.items() for name in names}


@pytest.hookimpl(optionalhook=True)  # pytest-xdist's hook: without the plugin (-p no:xdist), not called
def pytest_xdist_make_scheduler(config, log):
    if config.getoption("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class FilesSharingImports(LoadFileScheduling):
        def _split_scope(self, nodeid):
            scope = super()._split_scope(nodeid)
            return _UNIT_OF_FILE.get(scope.rsplit("/", 1)[-1], scope)

    return FilesSharingImports(config, log)


def once_per_session(tmp_path_factory, name, make):
    """``make(folder)`` run once for the whole test session, in whichever process asks first.

    pytest-xdist's workers each hold the session fixtures, but share the parent of their base
    temporary folders: the first worker to ask makes ``folder`` there under a file lock, and
    the others wait for it and take what ``make`` returned (kept as JSON beside the folder).
    Returns ``(folder, what make returned)``.
    """
    root = tmp_path_factory.getbasetemp()
    if "PYTEST_XDIST_WORKER" in os.environ:
        root = root.parent
    folder, record = root / name, root / f"{name}.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        if not record.is_file():
            shutil.rmtree(folder, ignore_errors=True)  # what a worker that failed to make it left
            folder.mkdir()
            record.write_text(json.dumps(make(folder)))
        return folder, json.loads(record.read_text())


@pytest.fixture(scope="session")
def cli_build(tmp_path_factory):
    """``wmr-cosim build --out DIR`` run in-process twice on an empty folder, once per session (for
    all workers: :func:`once_per_session`).

    Returns ``folder``, and ``first`` and ``second``: each run's exit status and output lines.
    Building is the most expensive setup of the suite (six FMUs, each with its loader), so this
    one build is also :func:`fmu_dir`.
    """
    from wmr_cosim.cli import main

    def build(folder):
        runs = []
        for _ in range(2):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                status = main(["build", "--out", str(folder)])
            runs.append({"status": status, "lines": out.getvalue().splitlines()})
        return runs

    folder, runs = once_per_session(tmp_path_factory, "build", build)
    return SimpleNamespace(folder=folder, first=SimpleNamespace(**runs[0]), second=SimpleNamespace(**runs[1]))


@pytest.fixture(scope="session")
def fmu_dir(cli_build):
    """The four FMUs as ``wmr-cosim build`` writes them (and its paper_case.ssp beside them)."""
    assert cli_build.first.status == 0, cli_build.first.lines
    return cli_build.folder


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory):
    """``wmr-cosim build --fmi 3 --out DIR`` run in-process once per session: DIR/fmi3, with the
    FMI 3.0 FMUs, their reference results, paper_case.ssp and intelligent_space.ssp (SSP 2.0)."""
    from wmr_cosim.cli import main

    def build(folder):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            status = main(["build", "--out", str(folder), "--fmi", "3"])
        return {"status": status, "output": out.getvalue()}

    folder, run = once_per_session(tmp_path_factory, "build3", build)
    assert run["status"] == 0, run["output"]
    return folder / "fmi3"


@pytest.fixture(scope="session", autouse=True)
def builds_side_by_side(request):
    """Under pytest-xdist, the FMI 2.0 and the FMI 3.0 build made at once as the session starts, the
    first worker making one and the second the other, where the selected tests need them: without
    this the second worker's first test waited for the first worker's build, its core idle."""
    wanted = {"gw0": "fmu_dir", "gw1": "fmu3_dir"}.get(os.environ.get("PYTEST_XDIST_WORKER"))
    if wanted and any(wanted in item.fixturenames for item in request.session.items):
        request.getfixturevalue(wanted)


@pytest.fixture(scope="session")
def paper_ssp(fmu_dir):
    return write_paper_case(fmu_dir).path


def made_once(tmp_path_factory, name, make):
    """``make()`` computed once per session for all workers (:func:`once_per_session`), kept as a pickle."""
    import pickle

    def keep(folder):
        (folder / f"{name}.pickle").write_bytes(pickle.dumps(make()))

    folder, _ = once_per_session(tmp_path_factory, name, keep)
    return pickle.loads((folder / f"{name}.pickle").read_bytes())


def _intelligent_space(online_mode):
    from wmr_cosim.core.intelligent_space import intelligent_space_setup, simulate_intelligent_space

    return simulate_intelligent_space(intelligent_space_setup(online_mode=online_mode))


@pytest.fixture(scope="session")
def online_run(tmp_path_factory):
    """The Intelligent Space scenario in one process (wmr_cosim.core.intelligent_space), planner on-line."""
    return made_once(tmp_path_factory, "online_run", lambda: _intelligent_space(1))


@pytest.fixture(scope="session")
def offline_run(tmp_path_factory):
    """The same with the paper's off-line planner."""
    return made_once(tmp_path_factory, "offline_run", lambda: _intelligent_space(0))


@pytest.fixture(scope="session")
def runs(paper_ssp, tmp_path_factory):
    """The paper case run four ways, once per session (by the first worker to ask; the others read them)."""
    return made_once(tmp_path_factory, "runs", lambda: {
        (alg, ip): simulate_ssp(paper_ssp, algorithm=alg, in_process=ip)
        for alg in ("gauss-seidel", "jacobi") for ip in (False, True)})


class FMU2TrackedSlave(FMU2Slave):  # fmpy picks the FMI version by the class name prefix
    """fmpy's FMU2Slave that remembers whether a call returned fmi2Fatal."""

    fatal = False

    def _call(self, fname, *args):
        try:
            return super()._call(fname, *args)
        except FMICallException as e:
            if e.status >= 4:
                self.fatal = True
            raise


class Host:
    """Instantiates FMUs with fmpy and keeps every message their FMI logger sends."""

    def __init__(self, tmp):
        self.tmp = tmp
        self.messages = []
        self._unzipped = {}
        self._slaves = []

        def log(env, instance, status, category, message):
            self.messages.append((instance.decode(), status, message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def instance(self, fmu, name):
        """An instantiated FMU2Slave of ``fmu``, logging into this host (not yet initialized)."""
        fmu = str(fmu)
        if fmu not in self._unzipped:
            self._unzipped[fmu] = (extracted_fmu(fmu), read_model_description(fmu))
        unzipdir, md = self._unzipped[fmu]
        slave = FMU2TrackedSlave(guid=md.guid, unzipDirectory=unzipdir,
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        slave.instantiate(loggingOn=True, callbacks=self.callbacks)
        slave.vr = {v.name: v.valueReference for v in md.modelVariables}
        self._slaves.append(slave)
        return slave

    def instantiate(self, fmu, name, real=None, integer=None, initialize=True):
        """An FMU in initialization mode with the given values set, and initialized unless told not."""
        slave = self.instance(fmu, name)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        if real:
            slave.setReal([slave.vr[k] for k in real], list(real.values()))
        if integer:
            slave.setInteger([slave.vr[k] for k in integer], list(integer.values()))
        if initialize:
            slave.exitInitializationMode()
        return slave

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def close(self):
        # After fmi2Fatal a pythonfmu instance has already released its Python objects;
        # any further call, fmi2FreeInstance included, would release them again.  And the
        # library is never unloaded: see wmr_cosim.orchestrator.slave.
        for s in self._slaves:
            if not s.fatal:
                s.fmi2FreeInstance(s.component)


@pytest.fixture
def host(tmp_path):
    h = Host(tmp_path)
    yield h
    h.close()


def get(slave, *names):
    return slave.getReal([slave.vr[n] for n in names])


def set_(slave, **values):
    slave.setReal([slave.vr[n] for n in values], list(values.values()))


def without_loader(source, target):
    """A copy at ``target`` of the built FMU ``source`` whose binary is pythonfmu's own library (as an FMU
    built without a C compiler, or another tool's pythonfmu FMU): no loader, no loader manifest."""
    from wmr_cosim.components.fmu_slave import LOADER_MANIFEST

    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w") as out:
        real = next(name for name in z.namelist() if name.endswith("_pythonfmu.so"))
        binary = real.removesuffix("_pythonfmu.so") + ".so"
        for info in z.infolist():
            if info.filename in (binary, f"resources/{LOADER_MANIFEST}"):
                continue
            data = z.read(info)
            if info.filename == real:
                info.filename = binary
            out.writestr(info, data)
    return target


# A process that ran pythonfmu FMUs aborted at exit now and then, in native exit handlers after
# Python's own: pythonfmu's library releases its state twice at exit, which the FMUs' loader now
# prevents (README, "Aborts at exit"; for FMUs without one, the orchestrator).  The command line ends
# with os._exit (wmr_cosim.cli.console); the test processes do the same once pytest is done, keeping their
# status: the controller, and each pytest-xdist worker, whose results the controller has by then
# (its interpreter's teardown took a second of the suite's end).
_EXIT_STATUS = []


def _mutant_process():
    """Whether this is a process mutmut forked to try one mutant (its name is in MUTANT_UNDER_TEST)."""
    return MUTATION_RUN and "__mutmut_" in os.environ.get("MUTANT_UNDER_TEST", "")


def pytest_configure(config):
    # pytest rewrites the asserts of every module of a plugin's distribution, so all of hypothesis's,
    # and keeps what it compiles only where bytecode may be written: with PYTHONDONTWRITEBYTECODE
    # (this machine's setting) every worker compiled hypothesis from its sources again,
    # 0.5 s of each one's start. Its asserts are its own, not the tests'. (pytest's set of names to
    # rewrite is not public: if it goes, this does nothing, and test_properties.py says so.)
    names = getattr(getattr(config.pluginmanager, "rewrite_hook", None), "_must_rewrite", None)
    if isinstance(names, set):
        names.discard("hypothesis")


def pytest_sessionstart(session):
    # A mutant's process gets a user cache of its own: its mutant may write a wrong entry (an FMU
    # unpacked wrongly, say) that would otherwise be read by the mutant processes after it.
    if _mutant_process():
        os.environ["WMR_COSIM_CACHE"] = tempfile.mkdtemp(prefix="wmr_cosim_mutant_cache_")


_FILE_RUNNING = []


def pytest_runtest_setup(item):
    # As each test file starts, what the process holds (the collected tests, the libraries imported
    # and the FMUs loaded so far) is moved out of the cyclic collector's reach (gc.freeze): it lives
    # to the end, and each full collection walked all of it again, 1.4 s of a worker's CPU (0.5 s
    # now). The cycles a file leaves unreachable and not yet collected stay: 90 MB more at most.
    if _FILE_RUNNING[-1:] != [item.path]:
        _FILE_RUNNING[:] = [item.path]
        gc.freeze()


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS.append(int(exitstatus))
    if _mutant_process():
        shutil.rmtree(os.environ["WMR_COSIM_CACHE"], ignore_errors=True)


def pytest_unconfigure(config):
    # Not under mutmut, which runs pytest inside its own process.
    if _EXIT_STATUS and not MUTATION_RUN:
        import atexit as _atexit
        import sys as _sys

        _atexit._run_exitfuncs()
        _sys.stdout.flush()
        _sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
