"""Running an SSP: settings from the command line, the SSP, or the FMUs, then the master."""

import math
import threading
from dataclasses import dataclass

from ..core.errors import UserError
from ..ssp.read import open_ssp
from .interrupt import StopSignals, deferring
from .algorithms import ALGORITHMS, DEFAULT_ALGORITHM
from .master import DEFAULT_BOUND, Execution
from .system import derive_order, load_system

__all__ = ["RunSettings", "resolve_settings", "simulate_ssp"]

_FMU_RUNS = threading.Lock()


@dataclass
class RunSettings:
    start_time: float
    stop_time: float
    step_size: float
    algorithm: str
    order: list


def resolve_settings(system, stop_time=None, step_size=None, algorithm=None, order=None):
    """Each setting from the argument, else the SSP (DefaultExperiment, master annotation), else derived."""
    structure = system.structure
    start = structure.start_time if structure.start_time is not None else 0.0
    stop = stop_time if stop_time is not None else structure.stop_time
    if stop is None:
        raise UserError("no stop time: the SSP has no DefaultExperiment stopTime; give --stop-time")
    step = step_size if step_size is not None else structure.master.step_size
    if step is None:
        periods = set(system.sampling_periods().values())
        if len(periods) != 1:
            raise UserError("no step size: the SSP gives none; give --step")
        step = periods.pop()
    for name, value in (("start time", start), ("stop time", stop), ("step size", step)):
        if not math.isfinite(value):
            raise UserError(f"{name} {value:g} s is not allowed: it must be a finite number")
    if not step > 0:
        raise UserError(f"step size {step:g} s is not allowed: it must be > 0")
    if not round((stop - start) / step) >= 1:
        raise UserError(f"stop time {stop:g} s is less than one step of {step:g} s after the start time {start:g} s: "
                        "nothing to simulate")
    algorithm = algorithm or structure.master.algorithm or DEFAULT_ALGORITHM
    if algorithm not in ALGORITHMS:
        raise UserError(f"unknown algorithm '{algorithm}': use one of {', '.join(ALGORITHMS)}")
    if order is None:
        order = structure.master.order or derive_order(system)
    return RunSettings(float(start), float(stop), float(step), algorithm, list(order))


def simulate_ssp(ssp, stop_time=None, step_size=None, algorithm=None, order=None, overrides=(),
                 bound=DEFAULT_BOUND, progress=None, in_process=False, on_ready=None, limits=None, stop=None):
    """Co-simulate the system in ``ssp`` (an .ssp archive, a folder or an .ssd file).

    Parameters
    ----------
    ssp : path
    stop_time, step_size : float, optional
        Default: the SSP's DefaultExperiment and master annotation.
    algorithm : str, optional
        A name in :data:`~.algorithms.ALGORITHMS`; default the SSP's, else :data:`~.algorithms.DEFAULT_ALGORITHM`.
    order : list of str, optional
        Gauss-Seidel stepping order; default derived from the connections.
    overrides : sequence of str
        ``element.parameter=value`` assignments applied after the SSP's bindings.
    bound : float
        A signal beyond this magnitude stops the run as diverged.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)``.
    in_process : bool
        Run the system from its components' core blocks in this process instead of the FMUs.
    on_ready : callable, optional
        Called as ``on_ready(system, settings)`` once everything is checked, before the run.
    limits : wmr_cosim.archive.UnpackLimits, optional
        Bounds on unpacking the SSP archive and its FMUs (default ``wmr_cosim.archive.DEFAULT_LIMITS``).
    stop : threading.Event or StopSignals, optional
        Once set, the run stops at the next macro step.  Default: in the main thread, Ctrl-C
        (SIGINT) does that (see :mod:`.interrupt`).

    Raises
    ------
    UserError
        Bad input, before anything runs.
    SimulationError
        The run failed; its ``partial`` attribute holds the rows computed so far.
    RunInterrupted
        The run was stopped (a KeyboardInterrupt); ``partial`` and ``time`` say how far it got.

    Returns
    -------
    RunResult
    """
    if stop is None:
        with StopSignals() as stop:
            return simulate_ssp(ssp, stop_time, step_size, algorithm, order, overrides, bound, progress, in_process,
                                on_ready, limits, stop)
    with open_ssp(ssp, limits) as package:
        system = load_system(package)
        for assignment in overrides:
            system.set_parameter(assignment)
        settings = resolve_settings(system, stop_time, step_size, algorithm, order)
        if in_process:
            from .in_process import simulate_in_process

            if on_ready:
                on_ready(system, settings)
            return simulate_in_process(system, settings.step_size, settings.start_time, settings.stop_time,
                                       settings.algorithm, settings.order)
        execution = Execution(system, settings.step_size, settings.start_time, settings.stop_time,
                              settings.algorithm, settings.order, bound=bound, stop=stop)
        if on_ready:
            on_ready(system, settings)
        # FMUs run in here: a signal only asks the run to stop, and one run at a time instantiates,
        # steps and frees FMUs (runs in threads side by side corrupted the heap now and then).
        with _FMU_RUNS, deferring(stop):
            try:
                execution.setup()
                execution.initialize()
                if stop.is_set():
                    raise execution.interrupted(1)
                report = None if progress is None else (lambda k: progress(k, execution.n_steps))
                result = execution.run(report)
            finally:
                execution.close()
        if stop.is_set():
            raise execution.interrupted(len(result.times))
        return result
