"""Runs of a sweep inside one process: each system loaded and instantiated once, reset between runs.

A worker process keeps, per SSP and settings (:class:`RunConfig`), one :class:`Runner`: the
system loaded, its FMUs instantiated and set up, and every FMU's state taken in
initialization mode (:meth:`~wmr_cosim.orchestrator.master.Execution.keep_start`).  A run puts
those states back, which brings every variable to its start value and the instances back
before ``fmi2ExitInitializationMode``, sets the SSP's parameters and the run's, initializes
and steps (:meth:`~wmr_cosim.orchestrator.master.Execution.restart`).  The planner keeps its
off-line reference when the parameters it depends on did not change
(:meth:`wmr_cosim.core.planner.OuterLoop.precompute`).  The results stay in the runner's
arrays; only the metrics leave it, unless the full results are asked for.

A run that fails is a row (status ``failed`` or ``diverged``, with the reason), never an
exception; after a fatal FMU error the runner is made anew for the next run.  One run at a
time per process (a lock): the FMUs are Python behind pythonfmu, and two runs in two threads
of one process corrupted its heap now and then (docs/cosimulation.md).
"""

import atexit
import copy
import threading
import time
from dataclasses import dataclass

from ..core.errors import SimulationError, UserError
from ..orchestrator.master import Execution
from ..orchestrator.simulate import resolve_settings
from ..orchestrator.system import load_system
from ..ssp.read import open_ssp
from .metrics import run_metrics

__all__ = ["RunConfig", "Runner", "run_batch", "runner_for", "forget_runners", "STATUSES"]

STATUSES = ("ok", "diverged", "failed")
_RUNNERS = {}
_LOCK = threading.Lock()
_KEEP_RUNNERS = 4  # systems kept loaded per process, the most recent


@dataclass(frozen=True)
class RunConfig:
    """What is the same for every run of a sweep: the SSP and the settings of :func:`simulate_ssp`."""

    ssp: str
    stop_time: float = None
    step_size: float = None
    algorithm: str = None
    order: tuple = None
    overrides: tuple = ()
    bound: float = 1e6
    limits: object = None


class Runner:
    """One system of ``config`` ready to run again and again (module docstring)."""

    def __init__(self, config):
        self.config = config
        with open_ssp(config.ssp, config.limits) as package:
            self.system = system = load_system(package)
            for assignment in config.overrides:
                system.set_parameter(assignment)
            self.settings = s = resolve_settings(system, config.stop_time, config.step_size, config.algorithm,
                                                 list(config.order) if config.order else None)
            self._base = {e.name: dict(e.parameters) for e in system.elements}
            self._variables = {e.name: e.variables for e in system.elements}
            self.execution = Execution(system, s.step_size, s.start_time, s.stop_time, s.algorithm, s.order,
                                       bound=config.bound)
            try:
                self.execution.setup()  # the FMUs are unpacked by content, once per process
                self.execution.keep_start()
            except BaseException:
                self.execution.close()
                raise
        self._periods = system.sampling_periods()

    def run(self, assignments, full=False):
        """One run with ``assignments`` ({"element.parameter": value}) over the SSP's parameters.

        Returns ``(status, reason, metrics, result)``; ``result`` is a copy of the RunResult when
        ``full`` (the partial one of a failed run), else None.
        """
        system = self.system
        for e in system.elements:
            e.parameters = dict(self._base[e.name])
        for name, value in assignments.items():
            element, _, variable = name.partition(".")
            system.element(element).parameters[variable] = value
        execution = self.execution
        periods = system.sampling_periods()
        if periods != self._periods:
            changed = next(n for n in periods if periods[n] != self._periods.get(n))
            return "failed", f"{changed}.h cannot change within a sweep (the step is {execution.step_size:g} s)", \
                {}, None
        try:
            execution.restart()
            result = execution.run()
        except UserError as e:  # a parameter the FMU refused at initialization
            return "failed", _one_line(e), {}, None
        except SimulationError as e:
            status = "diverged" if _diverged(str(e)) else "failed"
            partial = getattr(e, "partial", None)
            metrics = {"end_time": float(partial.times[-1])} if partial is not None and len(partial.times) else {}
            return status, _one_line(e), metrics, (_copy(partial) if full and partial is not None else None)
        constants = {f"{name}.{i}": float(system.element(name).parameters.get(i, self._variables[name][i].start))
                     for name, i in system.unconnected}
        return "ok", "", run_metrics(result, constants), (_copy(result) if full else None)

    @property
    def broken(self):
        """Whether an instance was lost (a fatal FMU error): the runner cannot run again."""
        return any(slave.fatal for slave in self.execution.slaves.values())

    def close(self):
        self.execution.close()


def _diverged(text):
    return "diverged" in text or "passed the bound" in text or "became nan" in text or "became inf" in text \
        or "became -inf" in text


def _one_line(error):
    return " ".join(str(error).split())


def _copy(result):
    result = copy.copy(result)
    result.table = result.table.copy()
    return result


def runner_for(config):
    """The process's :class:`Runner` of ``config``, made on first use (call with the lock held)."""
    runner = _RUNNERS.pop(config, None)
    if runner is not None and runner.broken:
        runner.close()
        runner = None
    if runner is None:
        runner = Runner(config)
    _RUNNERS[config] = runner  # the most recent last
    while len(_RUNNERS) > _KEEP_RUNNERS:
        _RUNNERS.pop(next(iter(_RUNNERS))).close()
    return runner


def forget_runners():
    """Close every runner of this process (their FMU instances are freed)."""
    with _LOCK:
        while _RUNNERS:
            _RUNNERS.popitem()[1].close()


# Instances left to the interpreter's exit would be torn down with it, under pythonfmu's feet.
atexit.register(forget_runners)


def run_batch(config, runs, full=False):
    """Run ``runs`` (a sequence of (run number, {"element.parameter": value})) of ``config``.

    Returns one ``(run, status, reason, metrics, result)`` per run; ``result`` is None unless ``full``;
    ``metrics`` also has ``_run_s`` (the run's time in here, reset and metrics included) and
    ``_loop_s`` (its stepping loop alone; NaN for a run that did not finish).
    A system that cannot be loaded at all makes every run of the batch a failed row.
    """
    rows = []
    with _LOCK:
        for run, assignments in runs:
            try:
                runner = runner_for(config)
            except (UserError, SimulationError) as e:
                rows.append((run, "failed", _one_line(e), {}, None))
                continue
            t0 = time.perf_counter()
            status, reason, metrics, result = runner.run(assignments, full)
            # What the run cost in here, and its stepping loop alone: for sweep.json, not for the table.
            metrics["_run_s"] = time.perf_counter() - t0
            metrics["_loop_s"] = runner.execution.wall_time_s
            rows.append((run, status, reason, metrics, result))
    return rows
