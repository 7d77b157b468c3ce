"""Running a sweep: the table of runs, handed out to Dask workers, gathered into ``sweep.csv``.

:func:`sweep` checks everything it can in this process first (the SSP, every swept name
and value, the settings, the output folder), then starts a local Dask cluster of worker
processes (one thread each: every FMU call holds the GIL) or connects to a scheduler, and
keeps a bounded number of batches of runs in flight.  Each finished row is appended to
``sweep.csv`` at once; at the end, or when the sweep is stopped, the file is rewritten in
the order of the runs (atomically), so that the same plan gives the same bytes whatever the
number of workers and the order rows came back in.  ``--resume`` reads the rows of an earlier
sweep of the same plan into the table and runs only the others.  Ctrl-C (or SIGTERM, SIGHUP)
cancels what is in flight, keeps the finished rows and closes the cluster it started.
"""

import contextlib
import csv
import difflib
import hashlib
import json
import math
import os
import re
import signal
import threading
import time
from pathlib import Path

from ..core.errors import UserError
from ..fileio import atomic_write, ensure_output_dir, write_json
from ..orchestrator.interrupt import RunInterrupted, StopSignals, deferring
from ..orchestrator.master import DEFAULT_BOUND, Execution
from ..orchestrator.simulate import resolve_settings
from ..orchestrator.system import SETTABLE, load_system, parse_value, type_kind
from ..ssp.read import open_ssp
from .metrics import metric_columns
from .plan import Axis, make_plan, parse_grid, parse_monte_carlo, parse_range
from .worker import STATUSES, RunConfig, run_batch

__all__ = ["sweep", "read_sweep_csv", "SWEEP_CSV", "SWEEP_JSON", "SweepInterrupted"]

SWEEP_CSV = "sweep.csv"
SWEEP_JSON = "sweep.json"
_FORMAT = "wmr-cosim sweep 1"
_INTEGER = re.compile(r"-?[0-9]+")


class SweepInterrupted(RunInterrupted):
    """A sweep stopped by a signal; ``table`` holds the rows finished (also in ``sweep.csv``) of ``total``."""

    def __init__(self, interrupt, table, total):
        super().__init__(getattr(interrupt, "signum", signal.SIGINT))
        self.table = table
        self.total = total


def _items(values, parse, kind):
    """Axes or draws from strings (the CLI's form) or from a mapping name -> values/spec."""
    if isinstance(values, dict):
        out = []
        for name, v in values.items():
            if kind == "grid":
                out.append(Axis(name, tuple(v), "grid"))
            elif kind == "range":
                out.append(parse_range(f"{name}={':'.join(str(x) for x in v)}"))
            else:
                out.append(parse_monte_carlo(f"{name}={':'.join(str(x) for x in v)}" if isinstance(v, (tuple, list))
                                             else f"{name}={v}"))
        return out
    return [parse(v) for v in values]


class _Checker:
    """The system as the client loads it: converts and checks swept values before anything runs."""

    def __init__(self, system):
        self.system = system

    def variable(self, name, option):
        element_name, _, var_name = name.partition(".")
        try:
            element = self.system.element(element_name)
        except UserError as e:
            raise UserError(f"{option} {name}: {e}") from None
        var = element.variables.get(var_name)
        if var is None:
            settable = [n for n, v in element.variables.items() if v.causality in SETTABLE]
            close = difflib.get_close_matches(var_name, settable, n=1)
            raise UserError(f"{option} {name}: {element_name} has no parameter '{var_name}'"
                            + (f" (did you mean '{close[0]}'?)" if close else ""))
        if var.causality not in SETTABLE:
            raise UserError(f"{option} {name}: {name} is {'an' if var.causality[0] in 'aeiou' else 'a'} "
                            f"{var.causality}, not a parameter")
        if var_name == "h" and element_name in self.system.sampling_periods():
            raise UserError(f"{option} {name}: the sampling period cannot be swept (the communication step is "
                            f"the same for every run); give --set {name}=... and --step instead")
        if type_kind(var.type) not in ("Real", "Integer"):
            raise UserError(f"{option} {name}: a {var.type} parameter cannot be swept")
        return element, var

    def convert(self, name, value, option):
        element, var = self.variable(name, option)
        if isinstance(value, str):
            return parse_value(var, value, f"{option} {name}")
        if type_kind(var.type) == "Real":
            return float(value)
        if float(value) != round(float(value)):
            raise UserError(f"{option} {name}: {var.name} is {var.type}; {value!r} is not one of its values")
        return parse_value(var, str(int(round(float(value)))), f"{option} {name}")

    def nominal(self, name):
        element, var = self.variable(name, "--monte-carlo")
        if type_kind(var.type) != "Real":
            raise UserError(f"--monte-carlo {name}: {var.name} is {var.type}; only Real parameters are drawn")
        return float(element.parameters.get(var.name, var.start))


def _digest(path):
    path = Path(path)
    if path.is_dir():
        return None
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _format(value):
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_sweep_csv(path):
    """``sweep.csv`` as a DataFrame indexed by run, floats read back bit for bit; a cut last line is dropped."""
    import pandas as pd

    with open(path, encoding="utf-8", newline="") as f:
        text = f.read()
    if text and not text.endswith("\n"):  # a writer killed in the middle of a row
        text = text[: text.rfind("\n") + 1]
    rows = list(csv.reader(text.splitlines()))
    if not rows or rows[0][:1] != ["run"] or "status" not in rows[0] or "reason" not in rows[0]:
        raise ValueError("no header run, ..., status, reason, ...")
    header, body = rows[0], rows[1:]
    if any(len(row) != len(header) for row in body):
        raise ValueError("a row has another number of fields than the header")
    columns = {}
    for j, name in enumerate(header):
        texts = [row[j] for row in body]
        if name in ("status", "reason"):
            columns[name] = texts
        elif all(_INTEGER.fullmatch(t) for t in texts):
            columns[name] = [int(t) for t in texts]
        else:
            columns[name] = [float(t) for t in texts]  # Python's float() is correctly rounded: repr round-trips
    table = pd.DataFrame(columns, columns=header)
    return table.set_index("run")


class _Table:
    """The rows of the sweep: appended to ``sweep.csv`` as they come, rewritten in run order at the end."""

    def __init__(self, out, columns, plan_table, kept):
        self.out = out
        self.columns = columns
        self.plan = plan_table
        self.rows = dict(kept)  # run -> row dict
        self.run_s = []  # the worker's time of each run made here, and of its loop (finished runs)
        self.loop_s = []
        self._file = None
        if out is not None:
            self.rewrite()
            self._file = open(out / SWEEP_CSV, "a", encoding="utf-8", newline="")
            self._writer = csv.writer(self._file, lineterminator="\n")

    def add(self, run, status, reason, metrics):
        row = {name: _number(self.plan.at[run, name]) for name in self.plan.columns}
        row.update(status=status, reason=reason)
        for name in self.columns[len(self.plan.columns) + 3:]:
            row[name] = float(metrics.get(name, math.nan))
        self.rows[run] = row
        if "_run_s" in metrics:
            self.run_s.append(metrics["_run_s"])
            if status == "ok":
                self.loop_s.append(metrics["_loop_s"])
        if self._file is not None:
            self._writer.writerow([_format(run)] + [_format(row[c]) for c in self.columns[1:]])
            self._file.flush()

    def rewrite(self):
        """``sweep.csv`` with every finished row, in run order (atomically)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        with atomic_write(self.out / SWEEP_CSV, "w", encoding="utf-8", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(self.columns)
            for run in sorted(self.rows):
                row = self.rows[run]
                writer.writerow([_format(run)] + [_format(row[c]) for c in self.columns[1:]])

    def frame(self):
        import pandas as pd

        runs = sorted(self.rows)
        table = pd.DataFrame([self.rows[r] for r in runs], index=pd.Index(runs, name="run"),
                             columns=self.columns[1:])
        return table

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def _number(value):
    """A NumPy scalar as the Python number it holds (ints stay ints)."""
    return value.item() if hasattr(value, "item") else value


def _kept_rows(out, plan, columns, spec):
    """The rows of an earlier sweep of the same plan in ``out`` (``--resume``)."""
    record = out / SWEEP_JSON
    if not record.is_file() or not (out / SWEEP_CSV).is_file():
        return {}
    try:
        earlier = json.loads(record.read_text(encoding="utf-8"))["plan"]
    except (OSError, ValueError, KeyError, TypeError):
        raise UserError(f"--resume: {record} is not readable: remove it or use another --out") from None
    if earlier != spec:
        differs = sorted(k for k in set(spec) | set(earlier) if spec.get(k) != earlier.get(k))
        raise UserError(f"--resume: {out} holds another sweep ({', '.join(differs)} differ): use another --out, "
                        "or run without --resume to start over")
    try:
        table = read_sweep_csv(out / SWEEP_CSV)
    except Exception as e:
        raise UserError(f"--resume: {out / SWEEP_CSV} is not readable ({' '.join(str(e).split())})") from None
    if list(table.columns) != columns[1:]:
        raise UserError(f"--resume: the columns of {out / SWEEP_CSV} are not those of this sweep")
    kept = {}
    for run, row in table.iterrows():
        if run not in plan.index or row["status"] not in STATUSES:
            continue
        if all(_same(row[name], plan.at[run, name]) for name in plan.columns):
            kept[int(run)] = {c: _number(row[c]) for c in columns[1:]}
    return kept


def _check(stop):
    if stop.is_set():
        raise RunInterrupted(stop.signum or signal.SIGINT)


def _rerun_worst(executor, config, frame, plan, count, stop):
    """The nominal run and the ``count`` worst runs again, with full results: ``(nominal, {label: result})``."""
    from .plots import worst_runs

    chosen = worst_runs(frame, count)
    batch = [(-1, {})] + [(run, {n: _number(plan.table.at[run, n]) for n in plan.table.columns}) for run in chosen]
    rows = executor.call(config, batch, stop) if executor is not None else run_batch(config, batch, True)
    results = {}
    for (run, assignments), (_, _, _, _, result) in zip(batch[1:], rows[1:]):
        if result is not None:
            label = f"run {run} ({frame.at[run, 'status']}): " + ", ".join(f"{n} = {v:.4g}" for n, v in
                                                                          assignments.items())
            results[label] = result
    return rows[0][4], results


def _mean(values):
    return sum(values) / len(values) if values else None


def _same(a, b):
    a, b = _number(a), _number(b)
    return repr(float(a)) == repr(float(b))


def _batches(items, size):
    for i in range(0, len(items), size):
        yield items[i:i + size]


class _Executor:
    """Where batches run: Dask (a local cluster or a scheduler), or this process (``scheduler="synchronous"``)."""

    def __init__(self, scheduler, workers, say):
        self.client = self.cluster = None
        self._own_client = True
        self.synchronous = scheduler == "synchronous"
        if self.synchronous:
            self.workers = 1
            return
        import logging

        from distributed import Client, LocalCluster

        if scheduler is None:
            n = workers or os.cpu_count() or 1
            with _sigint_ignored():  # the workers inherit it: Ctrl-C reaches this process alone
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            say(f"local Dask cluster of {n} worker process{'es' if n > 1 else ''}, dashboard "
                f"{self.client.dashboard_link}")
        else:
            from distributed import Client as _Client

            try:
                self.client = scheduler if isinstance(scheduler, _Client) else Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as e:  # refused, unreachable, or not an address
                raise UserError(f"--scheduler {scheduler}: cannot connect ({' '.join(str(e).split())})") from None
            say(f"Dask scheduler {self.client.scheduler.address}, dashboard {self.client.dashboard_link}")
        self._own_client = not (scheduler is not None and not isinstance(scheduler, str))
        try:
            self.client.wait_for_workers(1, timeout=60)
        except TimeoutError:
            self.close()
            raise UserError(f"--scheduler {scheduler}: no worker joined within 60 s") from None
        self.workers = max(1, len(self.client.nthreads()))  # worker processes: one run at a time in each

    def run(self, config, batches, on_rows, inflight, full, stop):
        """Run ``batches``, at most ``inflight`` at a time, handing each one's rows to ``on_rows``.

        ``stop`` is looked at between batches (and every quarter second while waiting for one): a
        signal must not land inside Dask's own calls (its event loop then logs errors) nor inside an
        FMU (a failed call), so while this runs a signal only sets ``stop`` (:mod:`..orchestrator.interrupt`).
        """
        if self.synchronous:
            for batch in batches:
                _check(stop)
                on_rows(run_batch(config, batch, full))
            return
        from distributed import wait

        pending = iter(batches)
        self._futures = futures = set()
        for batch in pending:
            futures.add(self.client.submit(run_batch, config, batch, full, pure=False))
            if len(futures) >= inflight:
                break
        while futures:
            _check(stop)
            try:
                done = wait(list(futures), timeout=0.25, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                continue
            for future in done:
                futures.discard(future)
                rows = future.result()
                future.release()
                on_rows(rows)
                batch = next(pending, None)
                if batch is not None:
                    futures.add(self.client.submit(run_batch, config, batch, full, pure=False))

    def call(self, config, batch, stop):
        """One batch with full results, where the sweep's runs ran; returns its rows."""
        _check(stop)
        if self.synchronous:
            return run_batch(config, batch, True)
        from distributed import wait

        future = self.client.submit(run_batch, config, batch, True, pure=False)
        self._futures = {future}
        while True:
            _check(stop)
            try:
                wait([future], timeout=0.25)
            except TimeoutError:
                continue
            return future.result()

    def cancel(self):
        futures = getattr(self, "_futures", None)
        if futures and self.client is not None:
            try:
                self.client.cancel(list(futures), force=True)
            except Exception:  # the scheduler is gone already
                pass

    def close(self):
        if self.client is not None and self._own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while worker processes start, so that they ignore it too.

    A terminal's Ctrl-C goes to every process of the foreground group, the workers too;
    Python keeps SIGINT ignored in a process started with it ignored.  The sweep stops
    its workers itself (cancelling their tasks, closing the cluster) and keeps the rows.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def sweep(ssp, out=None, grid=(), ranges=(), monte_carlo=(), samples=None, seed=0, stop_time=None, step_size=None,
          algorithm=None, order=None, overrides=(), bound=DEFAULT_BOUND, workers=None, scheduler=None, resume=False,
          batch_size=None, plots=True, worst=5, progress=None, say=None, limits=None, full_results=False, stop=None):
    """Run the system in ``ssp`` over a table of parameter values; return the table of results.

    Parameters
    ----------
    ssp : path
        An .ssp archive, a folder with SystemStructure.ssd, or an .ssd file; every Dask worker
        must reach it at this path.
    out : path, optional
        Folder for ``sweep.csv``, ``sweep.json`` and the figures; None: nothing is written.
    grid, ranges, monte_carlo : sequence of str, or dict
        ``"element.param=v1,v2"``, ``"element.param=start:stop:count"``,
        ``"element.param=normal:0.1"`` (or ``uniform:0.1``), as on the command line; or dicts
        ``{"element.param": [v1, v2]}``, ``{"element.param": (start, stop, count)}``,
        ``{"element.param": ("normal", 0.1)}``.
    samples, seed : int
        Monte Carlo samples and the seed of their draws.
    stop_time, step_size, algorithm, order, overrides, bound, limits
        As for :func:`wmr_cosim.orchestrator.simulate_ssp`; ``overrides`` apply to every run.
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (or a client): run there instead of a local cluster;
        ``"synchronous"``: run everything in this process, one run after the other.
    resume : bool
        Keep the rows of an earlier sweep of the same plan in ``out`` and run only the others.
    batch_size : int, optional
        Runs per Dask task (default: the runs over 8 tasks per worker, from 1 to 32; a task
        costs a few ms of Dask's dispatch, and its rows reach the table when it ends).
    plots : bool
        Write the figures into ``out`` (:mod:`.plots`).
    progress : callable, optional
        ``progress(done, total)`` after every batch.
    say : callable, optional
        Where to print what the sweep does (default: nothing).
    full_results : bool
        Also return every run's full results (a RunResult, the rows so far for a run that
        failed) in a column ``result`` (not written to ``sweep.csv``).
    stop : StopSignals, optional
        Once set, the sweep stops between batches.  Default: in the main thread, Ctrl-C (SIGINT)
        does that (:class:`~wmr_cosim.orchestrator.interrupt.StopSignals`).

    Returns
    -------
    pandas.DataFrame
        One row per run (index ``run``): the swept parameters, ``status`` (ok, diverged,
        failed), ``reason``, then the metrics (:mod:`.metrics`).

    Raises
    ------
    UserError
        Bad input, before any run.
    SweepInterrupted
        Stopped by a signal; the rows finished are in ``table`` and in ``sweep.csv``.
    """
    if stop is None:
        with StopSignals() as stop:
            return sweep(ssp, out, grid, ranges, monte_carlo, samples, seed, stop_time, step_size, algorithm, order,
                         overrides, bound, workers, scheduler, resume, batch_size, plots, worst, progress, say, limits,
                         full_results, stop)
    say = say or (lambda *a: None)
    for option, value in (("--workers", workers), ("--batch", batch_size)):
        if value is not None and not value >= 1:
            raise UserError(f"{option} {value}: must be a whole number >= 1")
    axes = _items(grid, parse_grid, "grid") + _items(ranges, parse_range, "range")
    draws = _items(monte_carlo, parse_monte_carlo, "monte-carlo")
    order = tuple(order) if order else None
    config = RunConfig(str(Path(ssp).resolve()), stop_time, step_size, algorithm, order, tuple(overrides),
                       float(bound), limits)
    with open_ssp(ssp, limits) as package:
        system = load_system(package)
        for assignment in overrides:
            system.set_parameter(assignment)
        settings = resolve_settings(system, stop_time, step_size, algorithm, list(order) if order else None)
        Execution(system, settings.step_size, settings.start_time, settings.stop_time, settings.algorithm,
                  settings.order, bound=bound)  # checks the settings as a run would
        checker = _Checker(system)
        plan = make_plan(axes, draws, samples, int(seed), checker.convert, checker.nominal)
        models = {e.name: e.model_name for e in system.elements}
        links = [(".".join(link.source), ".".join(link.target)) for link in system.links]
    columns = ["run", *plan.table.columns, "status", "reason", *metric_columns(models, links)]
    spec = {"format": _FORMAT, "ssp": config.ssp, "ssp_sha256": _digest(ssp), "stop_time": settings.stop_time,
            "step_size": settings.step_size, "algorithm": settings.algorithm, "order": settings.order,
            "overrides": list(overrides), "bound": float(bound),
            "grid": [[a.name, [_number(v) for v in a.values]] for a in axes if a.kind == "grid"],
            "range": [[a.name, list(a.values)] for a in axes if a.kind == "range"],
            "monte_carlo": [[d.name, d.distribution, d.spread] for d in draws], "samples": plan.samples,
            "seed": plan.seed if draws else None, "runs": len(plan.table)}
    if out is not None:
        from .plots import FIGURES

        out = ensure_output_dir(out, (SWEEP_CSV, SWEEP_JSON, *FIGURES)) or Path(out)
        if plots:  # a broken install stops the sweep before its runs, not after them
            import matplotlib.figure  # noqa: F401
    kept = _kept_rows(out, plan.table, columns, spec) if (resume and out is not None) else {}
    if out is not None:
        write_json(out / SWEEP_JSON, {"plan": spec, "status": "running"})
    table = _Table(out, columns, plan.table, kept)
    todo = [(int(run), {name: _number(plan.table.at[run, name]) for name in plan.table.columns})
            for run in plan.table.index if int(run) not in kept]
    total = len(plan.table)
    say(f"{config.ssp}: {total} run{'s' if total != 1 else ''} of {settings.stop_time - settings.start_time:g} s"
        + (f", {len(kept)} kept from the earlier sweep" if kept else ""))
    t0 = time.perf_counter()
    executor = None
    results = {}
    try:
        executor = _Executor(scheduler, workers, say) if todo else None
        if executor is not None:
            size = batch_size or (1 if executor.synchronous else max(1, min(32, len(todo) // (8 * executor.workers))))

            def on_rows(rows):
                for run, status, reason, metrics, result in rows:
                    table.add(run, status, reason, metrics)
                    if full_results:
                        results[run] = result
                if progress is not None:
                    progress(len(table.rows), total)

            if progress is not None:
                progress(len(table.rows), total)
            with deferring(stop):
                executor.run(config, list(_batches(todo, size)), on_rows, 4 * executor.workers, full_results, stop)
        wall = time.perf_counter() - t0
        frame = table.frame()
        # The worst runs are made again with their full results where the others ran: on Dask, the
        # client process runs no FMU (beside a client's threads the FMUs' heap was corrupted now and then).
        reruns = None
        if out is not None and plots and worst:
            with deferring(stop):
                reruns = _rerun_worst(executor, config, frame, plan, worst, stop)
    except KeyboardInterrupt as interrupt:
        if executor is not None:
            executor.cancel()
        table.close()
        if out is not None:
            table.rewrite()
            write_json(out / SWEEP_JSON, {"plan": spec, "status": "interrupted",
                                          "finished": len(table.rows), "of": total})
        raise SweepInterrupted(interrupt, table.frame(), total) from None
    finally:
        table.close()
        if executor is not None:
            executor.close()
    if full_results:
        frame["result"] = [results.get(run) for run in frame.index]
    if out is not None:
        table.rewrite()
        counts = {s: int((frame["status"] == s).sum()) for s in STATUSES}
        write_json(out / SWEEP_JSON, {"plan": spec, "status": "done", "finished": len(frame), "of": total,
                                      "statuses": counts, "wall_time_s": wall, "runs_run": len(todo),
                                      "runs_per_s": len(todo) / wall if todo and wall > 0 else None,
                                      "worker_s_per_run": _mean(table.run_s), "loop_s_per_run": _mean(table.loop_s),
                                      "workers": executor.workers if executor is not None else 0})
        if plots:
            from .plots import write_figures

            written = write_figures(frame, plan, out, reruns)
            say("wrote " + ", ".join(str(p) for p in [out / SWEEP_CSV, out / SWEEP_JSON, *written]))
    return frame
