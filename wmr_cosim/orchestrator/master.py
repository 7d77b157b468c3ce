"""The master: fixed-step co-simulation of a loaded system, with one of the algorithms of
:data:`~wmr_cosim.orchestrator.algorithms.ALGORITHMS` (Gauss-Seidel, Jacobi).

Call order (as in libcosim's execution): :meth:`Execution.setup` instantiates every
FMU; :meth:`Execution.initialize` sets the parameters, propagates the outputs known
in initialization mode to the inputs they feed, and leaves initialization mode;
:meth:`Execution.run` steps to the stop time; :meth:`Execution.close` frees the FMUs.

The stepping loop works on one flat array of all Real outputs (``values``).  For
every element three plans are prepared once, one per phase of a macro step
(:mod:`.algorithms`): its ``Inputs`` (value references, input buffer, the positions its
inputs take from ``values``), its ``Step`` and its ``Outputs`` (value references and a
pointer to its slice of ``values``).  A macro step is then, per element, one ``fmi2SetReal``,
one ``fmi2DoStep`` and one ``fmi2GetReal`` that writes straight into ``values``, and
one copy of ``values`` into the preallocated result array.  Nothing is allocated and
nothing looked up by name.  What each algorithm does in a macro step is said where
its loop is, in :data:`~wmr_cosim.orchestrator.algorithms.ALGORITHMS`.

Every ``check_interval`` steps (and on any failure) the new results are scanned: a
non-finite signal, or one beyond ``bound`` in magnitude, stops the run with an error
naming the element, the variable and the time.
"""

import ctypes
import math
import signal
import time as _time
from dataclasses import dataclass

import numpy as np

from ..core.errors import SimulationError, UserError
from .algorithms import ALGORITHMS, Inputs, LoopState, Outputs, Plans, Step, Stopped
from .compiled import CompiledLoop, compilable, loop_choice
from .interrupt import RunInterrupted
from .slave import FMI_FATAL, FMI_WARNING, FmiCallFailed, FmiLog, FmuSlave

__all__ = ["Execution", "RunResult", "DEFAULT_BOUND", "STEP_TOLERANCE"]

DEFAULT_BOUND = 1e6
STEP_TOLERANCE = 1e-9  # relative, for whole numbers of steps and sampling periods
MAX_RESULT_BYTES = 8 * 2**30  # the result array of one run is kept in memory
POLL_STEPS = 10  # macro steps of the compiled loop between two looks at a stop request


@dataclass
class RunResult:
    """What a run produced: times, one column per output, and how it went.

    ``table`` holds them all, one row per sample: the time, then one column per name in ``columns``
    (``results.csv`` row for row); ``times`` and ``data`` are views of it, not copies."""

    table: np.ndarray  # shape (samples, 1 + len(columns)), C-ordered
    columns: list  # "<element>.<variable>"
    parameters: dict  # element -> {parameter: value} after initialization
    models: dict  # element -> FMU model name
    links: list  # (source "element.variable", target "element.variable")
    algorithm: str
    order: list
    step_size: float
    wall_time_s: float
    unconnected: list
    warnings: list

    @classmethod
    def from_columns(cls, times, data, **fields):
        """A result made from its ``times`` and ``data`` (one column per name of ``columns``, in ``fields``),
        copied into one table."""
        # column_stack takes data of shape (samples,) as one column, and (samples, 0) as none
        return cls(table=np.column_stack([np.asarray(times, dtype=float), np.asarray(data, dtype=float)]),
                   **fields)

    @property
    def times(self):
        return self.table[:, 0]

    @property
    def data(self):
        """Shape ``(len(times), len(columns))``."""
        return self.table[:, 1:]

    def signal(self, name):
        return self.data[:, self.columns.index(name)]

    def element_of_model(self, model_name):
        """The (first) element whose FMU has ``model_name``, or None."""
        return next((e for e, m in self.models.items() if m == model_name), None)


class Execution:
    """A fixed-step run of ``system`` from ``start_time`` to ``stop_time``.

    Parameters
    ----------
    system : LoadedSystem
    step_size, start_time, stop_time : float
    algorithm : str
        A name in :data:`~wmr_cosim.orchestrator.algorithms.ALGORITHMS`.
    order : list of str
        Stepping order (Gauss-Seidel); every element exactly once.
    bound : float
        Largest magnitude a signal may reach before the run counts as diverged.
    check_interval : int
        Macro steps between scans for non-finite or diverging signals.
    stop : object with ``is_set()``, optional
        A stop request (a :class:`threading.Event`, an :class:`~.interrupt.StopSignals`),
        polled once per macro step: once set, :meth:`run` raises :class:`~.interrupt.RunInterrupted`
        with the results so far.
    """

    def __init__(self, system, step_size, start_time, stop_time, algorithm, order, bound=DEFAULT_BOUND,
                 check_interval=100, stop=None):
        if algorithm not in ALGORITHMS:
            raise UserError(f"unknown algorithm '{algorithm}': use one of {', '.join(ALGORITHMS)}")
        if not (step_size > 0 and math.isfinite(step_size)):
            raise UserError(f"step size {step_size:g} s is not allowed: it must be > 0")
        span = stop_time - start_time
        if not (math.isfinite(start_time) and math.isfinite(stop_time)):
            raise UserError(f"start time {start_time:g} s and stop time {stop_time:g} s must be finite")
        n_steps = round(span / step_size)
        if not n_steps >= 1:
            raise UserError(f"stop time {stop_time:g} s is less than one step of {step_size:g} s after the start "
                            f"time {start_time:g} s: nothing to simulate")
        if abs(n_steps * step_size - span) > STEP_TOLERANCE * max(1.0, abs(span)):
            raise UserError(f"stop time {stop_time:g} s is not a whole number of steps of {step_size:g} s "
                            f"after the start time {start_time:g} s")
        if not bound > 0:
            raise UserError(f"bound {bound:g} is not allowed: it must be > 0")
        names = [e.name for e in system.elements]
        if sorted(order) != sorted(names):
            raise UserError(f"order {' '.join(order)} must name every element once: {' '.join(names)}")
        for name, h in system.sampling_periods().items():
            if abs(h - step_size) > STEP_TOLERANCE * h:
                raise UserError(f"step size {step_size:g} s differs from {name}.h = {h:g} s: {name} samples at h, "
                                f"use --step {h:g} or --set {name}.h={step_size:g}")
        self.system = system
        self.step_size = float(step_size)
        self.start_time = float(start_time)
        self.stop_time = float(stop_time)
        self.n_steps = int(n_steps)
        self.algorithm = algorithm
        self._loop = ALGORITHMS[algorithm].loop
        self.order = list(order)
        self.bound = float(bound)
        self.check_interval = max(1, int(check_interval))
        self.stop = stop
        self.log = FmiLog()
        self.slaves = {}
        self._checked = 0  # rows already scanned

        # Layout of the flat output array: element by element, outputs in FMU order.
        self.columns = []
        self._offset = {}
        for e in system.elements:
            self._offset[e.name] = len(self.columns)
            self.columns += [f"{e.name}.{o}" for o in e.outputs]
        self._position = {c: i for i, c in enumerate(self.columns)}
        size = 8 * (self.n_steps + 1) * max(1, len(self.columns))
        if size > MAX_RESULT_BYTES:
            raise UserError(f"{self.n_steps} steps of {len(self.columns)} signals would take {size / 2**30:.0f} GiB "
                            f"of results (at most {MAX_RESULT_BYTES / 2**30:.0f} GiB): shorten the run or "
                            "lengthen the step")
        self.values = (ctypes.c_double * max(1, len(self.columns)))()
        # One table for the whole result, time first (results.csv's layout): no copy is made to write it.
        # Its time column is filled from ``times`` when a result is taken: filling it here would touch
        # every page of the table before the first step (a long run's start would wait for it).
        self.table = np.zeros((self.n_steps + 1, 1 + len(self.columns)))
        self.times = self.start_time + self.step_size * np.arange(self.n_steps + 1)
        self.data = self.table[:, 1:]

    # -- setup and initialization -----------------------------------------------------

    def setup(self):
        """Instantiate every FMU and prepare its calls."""
        for e in self.system.elements:
            slave = FmuSlave(e.name, e.fmu_path, e.md, self.log)
            self.slaves[e.name] = slave
            self._guard(slave.instantiate)
            self._guard(slave.setup_experiment, self.start_time, self.stop_time)
        self._prepare()

    def _prepare(self):
        """The three phase plans of every element, in stepping order (see the module's docstring)."""
        feeds = {link.target: link.source for link in self.system.links}
        inputs, steps, outputs = [], [], []
        for name in self.order:
            e = self.system.element(name)
            slave = self.slaves[name]
            variables = e.variables
            connected = [i for i in e.inputs if (name, i) in feeds]
            gather = tuple((k, self._position[".".join(feeds[(name, i)])]) for k, i in enumerate(connected))
            n_in = len(connected)
            n_out = len(e.outputs)
            in_vr = (ctypes.c_uint * max(1, n_in))(*[variables[i].valueReference for i in connected])
            out_vr = (ctypes.c_uint * max(1, n_out))(*[variables[o].valueReference for o in e.outputs])
            in_buf = (ctypes.c_double * max(1, n_in))()
            out_ptr = ctypes.cast(ctypes.byref(self.values, 8 * self._offset[name]), ctypes.POINTER(ctypes.c_double))
            comp = slave.component
            # FMI 2.0 and 3.0 alike: the slave's raw calls in FMI 2.0's shape (orchestrator.slave)
            inputs.append(Inputs(slave.set_real, comp, in_vr, n_in, in_buf, gather, slave))
            steps.append(Step(slave.do_step, comp, slave))
            outputs.append(Outputs(slave.get_real, comp, out_vr, n_out, out_ptr, slave))
        self._plans = Plans(elements=tuple(zip(inputs, steps, outputs)), inputs=tuple(i for i in inputs if i.n),
                            steps=tuple(steps), outputs=tuple(outputs))
        row = ctypes.sizeof(ctypes.c_double) * len(self.columns)
        stopped = self.stop.is_set if self.stop is not None else _never
        self._loop_state = LoopState(self.values, self.start_time, self.step_size, ctypes.memmove, row,
                                     self.data.strides[0], ctypes.addressof(self.values), self.data.ctypes.data,
                                     self._check, stopped)
        # The stepping loop: the compiled one where it can be had (orchestrator/compiled.py), else Python's.
        self.loop_kind = loop_choice() if compilable(self._plans.elements) else "python"
        self._compiled = None
        if self.loop_kind == "compiled":
            self._compiled = CompiledLoop(self._plans.elements, self.values, len(self.columns), self.data,
                                          jacobi=self.algorithm == "jacobi")

    def initialize(self, entered=False):
        """Parameters, initial values through the connections, then leave initialization mode.

        ``entered``: the FMUs are in initialization mode already (:meth:`restart`)."""
        for e in self.system.elements:
            slave = self.slaves[e.name]
            if not entered:
                self._guard(slave.enter_initialization_mode)
            if e.parameters:
                self._guard(slave.set_values, dict(e.parameters))
        # Outputs known in initialization mode (e.g. the plant's initial state) reach their inputs,
        # in stepping order, so that an element reads what its predecessors show.
        for outputs in self._plans.outputs:
            self._read_outputs(outputs)
        for inputs, _, outputs in self._plans.elements:
            self._write_inputs(inputs)
            self._read_outputs(outputs)
        # Each element leaves initialization mode in stepping order, its inputs set from what the elements
        # before it show once they have left it (e.g. a positioning's first estimate reaches the planner).
        for inputs, step, outputs in self._plans.elements:
            self._write_inputs(inputs)
            self._guard(step.slave.exit_initialization_mode, user_error=True)
            self._read_outputs(outputs)
        self.data[0] = np.ctypeslib.as_array(self.values)[: len(self.columns)]
        self.parameters = self._parameters()

    # -- running again with other parameters ----------------------------------------------

    def keep_start(self):
        """After :meth:`setup`: enter initialization mode and keep every FMU's state there.

        :meth:`restart` then runs the system again, with the elements' parameters as they are
        then, on the same instances: a state taken in initialization mode holds every variable
        at its start value and makes parameters settable again (docs/cosimulation.md, FMU state).
        """
        self._start_states = {}
        for e in self.system.elements:
            slave = self.slaves[e.name]
            self._guard(slave.enter_initialization_mode)
            self._start_states[e.name] = self._guard(slave.call, *_state_call(slave, "get"))

    def restart(self):
        """Every FMU back to the state :meth:`keep_start` kept, the results cleared, then :meth:`initialize`
        with the elements' current parameters; :meth:`run` follows."""
        for name, state in self._start_states.items():
            slave = self.slaves[name]
            self._guard(slave.call, *_state_call(slave, "set"), state)
        self._checked = 0
        self.data[...] = 0.0
        self.wall_time_s = float("nan")
        self.initialize(entered=True)

    def _parameters(self):
        """Every parameter's value: those set and the start values (what FMI makes them), and the calculated
        parameters read from the FMU (the only ones it computes)."""
        out = {}
        numeric = ("Real", "Integer", "Float64", "Int32")
        for e in self.system.elements:
            given = e.values()
            values = {v.name: given[v.name] for v in e.md.modelVariables
                      if v.causality == "parameter" and v.type in numeric}
            calculated = [v.name for v in e.md.modelVariables if v.type in numeric and (
                v.causality == "calculatedParameter" or (v.causality == "parameter" and values[v.name] is None))]
            if calculated:
                values.update(self._guard(self.slaves[e.name].get_values, calculated))
            out[e.name] = {v.name: values[v.name] for v in e.md.modelVariables if v.name in values}
        return out

    def _write_inputs(self, inputs):
        if inputs.n:
            values = self.values
            for i, j in inputs.gather:
                inputs.buf[i] = values[j]
            self._status(inputs.slave, "fmi2SetReal", inputs.set_real(inputs.comp, inputs.vr, inputs.n, inputs.buf),
                         None)

    def _read_outputs(self, outputs):
        if outputs.n:
            self._status(outputs.slave, "fmi2GetReal", outputs.get_real(outputs.comp, outputs.vr, outputs.n,
                                                                        outputs.ptr), None)

    # -- the run ----------------------------------------------------------------------

    def run(self, progress=None):
        """Step to the stop time; ``progress(n)`` is called with the number of steps done."""
        t_wall = _time.perf_counter()
        k = 0
        while k < self.n_steps:
            k_end = min(self.n_steps, k + self.check_interval)
            try:
                self.advance(k, k_end)
            except Stopped as stopped:
                raise self.interrupted(stopped.steps + 1) from None
            except _StepFailed as failure:
                # Keep what this macro step produced before the failure: its cause may be among it.
                rows = failure.k + 2
                self.data[failure.k + 1] = np.ctypeslib.as_array(self.values)[: len(self.columns)]
                try:
                    self._scan(rows)  # a diverged signal is the cause, if there is one
                    error = self._simulation_error(failure)
                except SimulationError as diverged:
                    error = diverged
                error.partial = self.result(rows)
                raise error from None
            try:
                self._scan(k_end + 1)
            except SimulationError as diverged:
                diverged.partial = self.result(k_end + 1)
                raise
            k = k_end
            if progress is not None:
                progress(k)
        self.wall_time_s = _time.perf_counter() - t_wall
        return self.result()

    def interrupted(self, rows=None):
        """The :class:`RunInterrupted` of a stop request, with the first ``rows`` of results (None: none)."""
        signum = getattr(self.stop, "signum", None) or signal.SIGINT
        if rows is None:
            return RunInterrupted(signum)
        return RunInterrupted(signum, float(self.times[rows - 1]), self.result(rows))

    def advance(self, k0, k1):
        """Macro steps ``k0`` to ``k1 - 1`` with the run's algorithm (:meth:`run` makes them all, with the checks)."""
        if self._compiled is None:
            self._loop(self._plans, self._loop_state, k0, k1)
            return
        # The compiled loop in runs of POLL_STEPS, a stop request seen between them; one already made
        # (say by a progress callback) stops it after the next step, as the Python loop does.
        run, t0, h, stopped = self._compiled.run, self.start_time, self.step_size, self._loop_state.stopped
        k = k0
        while k < k1:
            k_end = min(k1, k + (1 if stopped() else POLL_STEPS))
            failure = run(k, k_end, t0, h)
            if failure is not None:
                self._check(*failure)
            k = k_end
            if stopped():
                raise Stopped(k)

    @staticmethod
    def _check(k, slave, call, status):
        """A raw call returned a status other than OK: warnings pass, anything worse stops the run."""
        if status > FMI_WARNING:
            if status >= FMI_FATAL:
                slave.fatal = True
            raise _StepFailed(k, slave, call, status)

    def _scan(self, rows):
        """Stop on the first non-finite or diverged signal among the rows not yet scanned."""
        block = self.data[self._checked:rows]
        if block.size and not (np.isfinite(block).all() and np.abs(block).max() <= self.bound):
            bad = ~np.isfinite(block) | (np.abs(block) > self.bound)
            r, c = np.argwhere(bad)[0]
            row = self._checked + int(r)
            value = block[r, c]
            what = "became" if not math.isfinite(value) else f"passed the bound {self.bound:g} with"
            raise SimulationError(f"signal {self.columns[c]} {what} {value:g} at t = {self.times[row]:g} s")
        self._checked = max(self._checked, rows)

    def _simulation_error(self, failure):
        slave = failure.slave
        messages = self.log.take(slave.name)
        reasons = [text for level, text in messages if level >= FMI_WARNING and "PyObject_CallMethod" not in text]
        t = self.times[failure.k]
        reason = "; ".join(reasons) if reasons else "the FMU gave no reason"
        return SimulationError(f"{slave.name}: {slave.call_name(failure.call)} at t = {t:g} s failed: {reason}")

    def _status(self, slave, call, status, k):
        """:meth:`_check` outside the stepping loop: a failure becomes the SimulationError at once."""
        try:
            self._check(k or 0, slave, call, status)
        except _StepFailed as failure:
            raise self._simulation_error(failure) from None

    def _guard(self, function, *args, user_error=False):
        """Run a setup call; an FMU's refusal becomes a UserError (initialization) or SimulationError."""
        try:
            return function(*args)
        except FmiCallFailed as e:
            text = f"{e.slave.name}: {e.reason}" if e.reason else str(e)
            raise (UserError if user_error and e.reason else SimulationError)(text) from None

    def result(self, rows=None):
        """The results so far: all rows, or the first ``rows`` (a run that stopped early)."""
        rows = len(self.times) if rows is None else rows
        self.table[:rows, 0] = self.times[:rows]
        return RunResult(
            table=self.table[:rows],
            columns=list(self.columns),
            parameters=getattr(self, "parameters", {}),
            models={e.name: e.model_name for e in self.system.elements},
            links=[(".".join(link.source), ".".join(link.target)) for link in self.system.links],
            algorithm=self.algorithm,
            order=list(self.order),
            step_size=self.step_size,
            wall_time_s=getattr(self, "wall_time_s", float("nan")),
            unconnected=list(self.system.unconnected),
            warnings=list(self.system.warnings),
        )

    def close(self):
        for name, state in getattr(self, "_start_states", {}).items():
            slave = self.slaves[name]
            if slave.instantiated and not slave.fatal:
                _state_call(slave, "free")[1](state)
        self._start_states = {}
        for slave in self.slaves.values():
            slave.close()


def _state_call(slave, kind):
    """fmi2Get/Set/FreeFMUstate (FMI 3.0: fmi3...FMUState) of ``slave``: (its name, fmpy's method)."""
    method = f"{kind}FMUstate" if slave.fmi == 2 else f"{kind}FMUState"
    return f"fmi{slave.fmi}{method[0].upper()}{method[1:]}", getattr(slave.fmu, method)


def _never():
    return False


class _StepFailed(Exception):
    def __init__(self, k, slave, call, status):
        self.k = k
        self.slave = slave
        self.call = call
        self.status = status
