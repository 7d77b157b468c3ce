"""The master: fixed-step co-simulation of a loaded system, Gauss-Seidel or Jacobi.

Call order (as in libcosim's execution): :meth:`Execution.setup` instantiates every
FMU; :meth:`Execution.initialize` sets the parameters, propagates the outputs known
in initialization mode to the inputs they feed, and leaves initialization mode;
:meth:`Execution.run` steps to the stop time; :meth:`Execution.close` frees the FMUs.

The stepping loop works on one flat array of all Real outputs (``values``).  For
every element the value references, its input buffer, the positions its inputs take
from ``values`` and a pointer to its slice of ``values`` are prepared once; a macro
step is then, per element, one ``fmi2SetReal``, one ``fmi2DoStep`` and one
``fmi2GetReal`` that writes straight into ``values``, and one copy of ``values`` into
the preallocated result array.  Nothing is allocated and nothing looked up by name.

* Gauss-Seidel: elements step in order; each reads its inputs just before it steps,
  so it sees the outputs its predecessors produced in this macro step.
* Jacobi: every element reads its inputs before any steps, i.e. from the previous
  macro step.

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
from .interrupt import RunInterrupted
from .slave import FMI_FATAL, FMI_WARNING, FmiCallFailed, FmiLog, FmuSlave

__all__ = ["ALGORITHMS", "Execution", "RunResult", "DEFAULT_BOUND", "STEP_TOLERANCE"]

ALGORITHMS = ("gauss-seidel", "jacobi")
DEFAULT_BOUND = 1e6
STEP_TOLERANCE = 1e-9  # relative, for whole numbers of steps and sampling periods
MAX_RESULT_BYTES = 8 * 2**30  # the result array of one run is kept in memory


@dataclass
class RunResult:
    """What a run produced: times, one column per output, and how it went."""

    times: np.ndarray
    columns: list  # "<element>.<variable>"
    data: np.ndarray  # shape (len(times), len(columns))
    parameters: dict  # element -> {parameter: value} after initialization
    models: dict  # element -> FMU model name
    links: list  # (source "element.variable", target "element.variable")
    algorithm: str
    order: list
    step_size: float
    wall_time_s: float
    unconnected: list
    warnings: list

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
    algorithm : {'gauss-seidel', 'jacobi'}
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
        self.data = np.zeros((self.n_steps + 1, len(self.columns)))
        self.times = self.start_time + self.step_size * np.arange(self.n_steps + 1)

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
        feeds = {link.target: link.source for link in self.system.links}
        self._plan = []
        for name in self.order:
            e = self.system.element(name)
            slave = self.slaves[name]
            variables = e.variables
            inputs = [i for i in e.inputs if (name, i) in feeds]
            gather = tuple((k, self._position[".".join(feeds[(name, i)])]) for k, i in enumerate(inputs))
            n_in = len(inputs)
            n_out = len(e.outputs)
            in_vr = (ctypes.c_uint * max(1, n_in))(*[variables[i].valueReference for i in inputs])
            out_vr = (ctypes.c_uint * max(1, n_out))(*[variables[o].valueReference for o in e.outputs])
            in_buf = (ctypes.c_double * max(1, n_in))()
            out_ptr = ctypes.cast(ctypes.byref(self.values, 8 * self._offset[name]), ctypes.POINTER(ctypes.c_double))
            # FMI 2.0 and 3.0 alike: the slave's raw calls in FMI 2.0's shape (orchestrator.slave)
            self._plan.append((slave.set_real, slave.do_step, slave.get_real, slave.component, in_vr, n_in,
                               in_buf, gather, out_vr, n_out, out_ptr, slave))

    def initialize(self):
        """Parameters, initial values through the connections, then leave initialization mode."""
        for e in self.system.elements:
            slave = self.slaves[e.name]
            self._guard(slave.enter_initialization_mode)
            if e.parameters:
                self._guard(slave.set_values, dict(e.parameters))
        # Outputs known in initialization mode (e.g. the plant's initial state) reach their inputs,
        # in stepping order, so that an element reads what its predecessors show.
        for step in self._plan:
            self._read_outputs(step)
        for step in self._plan:
            self._write_inputs(step)
            self._read_outputs(step)
        for name in self.order:
            slave = self.slaves[name]
            self._guard(slave.exit_initialization_mode, user_error=True)
        for step in self._plan:
            self._read_outputs(step)
        self.data[0] = np.ctypeslib.as_array(self.values)[: len(self.columns)]
        self.parameters = self._parameters()

    def _parameters(self):
        out = {}
        for e in self.system.elements:
            names = [v.name for v in e.md.modelVariables
                     if v.causality in ("parameter", "calculatedParameter")
                     and v.type in ("Real", "Integer", "Float64", "Int32")]
            out[e.name] = self._guard(self.slaves[e.name].get_values, names) if names else {}
        return out

    def _write_inputs(self, step):
        set_real, _, _, comp, in_vr, n_in, in_buf, gather, _, _, _, slave = step
        if n_in:
            values = self.values
            for i, j in gather:
                in_buf[i] = values[j]
            self._status(slave, "fmi2SetReal", set_real(comp, in_vr, n_in, in_buf), None)

    def _read_outputs(self, step):
        _, _, get_real, comp, _, _, _, _, out_vr, n_out, out_ptr, slave = step
        if n_out:
            self._status(slave, "fmi2GetReal", get_real(comp, out_vr, n_out, out_ptr), None)

    # -- the run ----------------------------------------------------------------------

    def run(self, progress=None):
        """Step to the stop time; ``progress(n)`` is called with the number of steps done."""
        loop = self._gauss_seidel if self.algorithm == "gauss-seidel" else self._jacobi
        t_wall = _time.perf_counter()
        k = 0
        while k < self.n_steps:
            k_end = min(self.n_steps, k + self.check_interval)
            try:
                loop(k, k_end)
            except _Stopped as stopped:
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

    def _loop_locals(self):
        """What a stepping loop keeps in local variables: values, plan, t0, h, the row copy, the checks."""
        row = ctypes.sizeof(ctypes.c_double) * len(self.columns)
        stopped = self.stop.is_set if self.stop is not None else _never
        return (self.values, self._plan, self.start_time, self.step_size, ctypes.memmove, row,
                ctypes.addressof(self.values), self.data.ctypes.data, self._check, stopped)

    def _gauss_seidel(self, k0, k1):
        values, plan, t0, h, memmove, row, src, dst, check, stopped = self._loop_locals()
        for k in range(k0, k1):
            t = t0 + k * h
            for set_real, do_step, get_real, comp, in_vr, n_in, in_buf, gather, out_vr, n_out, out_ptr, slave in plan:
                if n_in:
                    for i, j in gather:
                        in_buf[i] = values[j]
                    status = set_real(comp, in_vr, n_in, in_buf)
                    if status:
                        check(k, slave, "fmi2SetReal", status)
                status = do_step(comp, t, h, 1)
                if status:
                    check(k, slave, "fmi2DoStep", status)
                status = get_real(comp, out_vr, n_out, out_ptr)
                if status:
                    check(k, slave, "fmi2GetReal", status)
            memmove(dst + (k + 1) * row, src, row)
            if stopped():
                raise _Stopped(k + 1)

    def _jacobi(self, k0, k1):
        values, plan, t0, h, memmove, row, src, dst, check, stopped = self._loop_locals()
        for k in range(k0, k1):
            t = t0 + k * h
            # Every element reads its inputs before any element steps: the previous step's outputs.
            for set_real, _, _, comp, in_vr, n_in, in_buf, gather, _, _, _, slave in plan:
                if n_in:
                    for i, j in gather:
                        in_buf[i] = values[j]
                    status = set_real(comp, in_vr, n_in, in_buf)
                    if status:
                        check(k, slave, "fmi2SetReal", status)
            for _, do_step, _, comp, _, _, _, _, _, _, _, slave in plan:
                status = do_step(comp, t, h, 1)
                if status:
                    check(k, slave, "fmi2DoStep", status)
            for _, _, get_real, comp, _, _, _, _, out_vr, n_out, out_ptr, slave in plan:
                status = get_real(comp, out_vr, n_out, out_ptr)
                if status:
                    check(k, slave, "fmi2GetReal", status)
            memmove(dst + (k + 1) * row, src, row)
            if stopped():
                raise _Stopped(k + 1)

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
        return RunResult(
            times=self.times[:rows],
            columns=list(self.columns),
            data=self.data[:rows],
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
        for slave in self.slaves.values():
            slave.close()


def _never():
    return False


class _Stopped(Exception):
    """A stop request was seen after ``steps`` macro steps."""

    def __init__(self, steps):
        self.steps = steps


class _StepFailed(Exception):
    def __init__(self, k, slave, call, status):
        self.k = k
        self.slave = slave
        self.call = call
        self.status = status
