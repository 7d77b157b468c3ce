"""Result files of a run: ``results.csv``, ``summary.json``, and what a failed run leaves.

``results.csv`` has a ``time`` column, then one ``<element>.<variable>`` column per
Real output of every element; row 0 holds the outputs after initialization and the
last row the stop time.  Each value is written in the fewest digits that read back to
the same double (pyarrow's CSV writer), so the file reads back bit for bit.

``results.npy`` (``run --results npy`` or ``both``) holds the same table as a NumPy
structured array, one float64 field per column, ``time`` first: ``np.load`` gives what
fmpy's ``plot_result`` draws and ``pandas.DataFrame`` takes as it is.

The files of a run are written as one set (:func:`wmr_cosim.fileio.file_set`):
``results.csv``, the figures, then ``summary.json``, whose ``"files"`` gives the size and
SHA-256 of each of the others; they replace the earlier ones only once all are complete,
in that order, so that a signal leaves either all the earlier files or all the new ones.
A reader that wants to be sure the files belong together (one that reads while a run
writes, or after a run was killed during its renames) checks them against
``summary.json`` with :func:`inconsistent_files`.  A failed run's ``results.partial.csv``
and ``failure.json`` are a set in the same way.
"""

import json
import math
from pathlib import Path

import numpy as np

from ..core.clearance import Target, min_clearance
from ..fileio import atomic_write, file_digest, file_set, write_json

__all__ = ["tracking_metrics", "clearance_targets", "clearance", "least_clearance", "write_results", "write_failure", "read_results_csv", "summary",
           "inconsistent_files", "result_array", "FORMATS"]

RESULTS = "results.csv"
RESULTS_NPY = "results.npy"
FORMATS = {"csv": (RESULTS,), "npy": (RESULTS_NPY,), "both": (RESULTS, RESULTS_NPY)}  # run --results
CSV_ROWS = 8192  # rows formatted at a time: the text of one block, not of the whole table, is held
SUMMARY = "summary.json"
FAILURE = "failure.json"
PARTIAL = "results.partial.csv"


def tracking_metrics(result):
    """Distance to the goal at the end and the tracking error sqrt(e_x^2 + e_y^2) over the run.

    Needs a ``wmr_planner`` element (e_x, e_y, x_goal, y_goal) and a ``wmr_plant`` element
    (x, y); returns None for each value that cannot be computed.
    """
    planner, plant = result.element_of_model("wmr_planner"), result.element_of_model("wmr_plant")
    metrics = {"final_distance_to_goal": None, "max_tracking_error": None, "rms_tracking_error": None,
               "final_position": None, "goal": None}
    if planner and f"{planner}.e_x" in result.columns:
        error = np.hypot(result.signal(f"{planner}.e_x"), result.signal(f"{planner}.e_y"))
        metrics["max_tracking_error"] = float(error.max())
        metrics["rms_tracking_error"] = float(np.sqrt(np.mean(error**2)))
    if planner and plant and f"{plant}.x" in result.columns:
        goal = [float(result.parameters[planner]["x_goal"]), float(result.parameters[planner]["y_goal"])]
        final = [float(result.signal(f"{plant}.x")[-1]), float(result.signal(f"{plant}.y")[-1])]
        metrics["final_distance_to_goal"] = math.hypot(final[0] - goal[0], final[1] - goal[1])
        metrics["final_position"] = final
        metrics["goal"] = goal
    return metrics


def clearance_targets(result):
    """What the robot must keep clear of in ``result``: the planner's obstacles, the people walking.

    Obstacles ``obstacle <j>`` from the ``wmr_planner`` element's parameters; people ``person <i>``
    from the outputs of each ``wmr_pedestrians`` element (its first ``n_people``), named
    ``<element>.person <i>`` when there are several.
    """
    targets = []
    planner = result.element_of_model("wmr_planner")
    if planner:
        p = result.parameters[planner]
        targets += [Target(f"obstacle {j}", float(p[f"obs{j}_x"]), float(p[f"obs{j}_y"]))
                    for j in range(1, int(p.get("n_obstacles", 0)) + 1)]
    walkers = [name for name, model in result.models.items() if model == "wmr_pedestrians"]
    for element in walkers:
        prefix = f"{element}." if len(walkers) > 1 else ""
        for i in range(1, int(result.parameters[element].get("n_people", 0)) + 1):
            if f"{element}.p{i}_x" in result.columns:
                targets.append(Target(f"{prefix}person {i}", result.signal(f"{element}.p{i}_x"),
                                      result.signal(f"{element}.p{i}_y")))
    return targets


def clearance(result):
    """``{"distance": m, "what": name, "time": s}``: the robot's least distance to :func:`clearance_targets`
    over the run (between samples too), or None without a plant or without targets."""
    plant = result.element_of_model("wmr_plant")
    targets = clearance_targets(result)
    if not plant or not targets or f"{plant}.x" not in result.columns:
        return None
    c = least_clearance(result.times, result.signal(f"{plant}.x"), result.signal(f"{plant}.y"), targets)
    return {"distance": float(c.distance), "what": c.what, "time": float(c.time)}


def least_clearance(times, x, y, targets, tolerance=1e-9):
    """:func:`~wmr_cosim.core.clearance.min_clearance` of the same samples, the same Clearance to the bit,
    in a thousandth of its time on long runs.

    NumPy finds the samples whose distance, or that of the chord to the next sample, lies within
    ``tolerance`` (relative) of the least (np.hypot and math.hypot differ by an ulp at most); the
    core function then looks at those two-sample windows alone, in its own order, and the first
    least one is kept as it keeps it.  Non-finite samples go to the core function whole.
    """
    times, x, y = (np.asarray(a, dtype=float) for a in (times, x, y))
    n = len(times)
    columns = [(np.broadcast_to(np.asarray(t.x, dtype=float), (n,)), np.broadcast_to(np.asarray(t.y, dtype=float), (n,)))
               for t in targets]
    arrays = [times, x, y, *(a for pair in columns for a in pair)]
    if n < 2 or len(x) != n or len(y) != n or not all(np.isfinite(a).all() for a in arrays):
        return min_clearance(times.tolist(), x.tolist(), y.tolist(), targets)
    near = []
    for tx, ty in columns:
        dx, dy = tx - x, ty - y  # as core.clearance._relative
        ex, ey = np.diff(dx), np.diff(dy)
        norm2 = ex * ex + ey * ey
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -(dx[:-1] * ex + dy[:-1] * ey) / norm2
        chord = np.full(n, np.inf)
        inside = (norm2 > 0.0) & (s > 0.0) & (s < 1.0)
        chord[:-1][inside] = np.hypot(dx[:-1] + s * ex, dy[:-1] + s * ey)[inside]
        near.append(np.minimum(np.hypot(dx, dy), chord))
    bound = min(float(d.min()) for d in near) * (1.0 + tolerance)
    best = None
    for target, (tx, ty), d in zip(targets, columns, near):
        for i in np.flatnonzero(d <= bound):
            window = slice(i, i + 2)
            c = min_clearance(times[window].tolist(), x[window].tolist(), y[window].tolist(),
                              [Target(target.name, tx[window].tolist(), ty[window].tolist())])
            if best is None or c.distance < best.distance:
                best = c
    return best


def summary(result, source, in_process=False):
    """The content of ``summary.json`` for ``result`` (a RunResult)."""
    steps = len(result.times) - 1
    return {
        "status": "ok",
        "source": str(source),
        "in_process": in_process,
        "algorithm": result.algorithm,
        "order": result.order,
        "start_time": float(result.times[0]),
        "stop_time": float(result.times[-1]),
        "step_size": result.step_size,
        "steps": steps,
        "wall_time_s": result.wall_time_s,
        "us_per_step": result.wall_time_s / steps * 1e6 if steps else None,
        **tracking_metrics(result),
        "min_clearance": clearance(result),
        "unconnected_inputs": [".".join(u) for u in result.unconnected],
        "warnings": result.warnings,
        "elements": result.models,
        "parameters": result.parameters,
    }


def _names(result):
    return ["time"] + list(result.columns)


def _write_csv(path, result):
    """The header, then the result table a block of rows at a time (no copy of the whole table)."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    names, table = _names(result), result.table
    options = pa_csv.WriteOptions(include_header=False, quoting_style="none")
    with atomic_write(path, "wb") as f:
        f.write((",".join(names) + "\n").encode("utf-8"))
        writer = None
        for first in range(0, len(table), CSV_ROWS):
            block = np.ascontiguousarray(table[first:first + CSV_ROWS].T)  # a column is a row here
            # Arrays over the block's memory (pa.array would import pandas, 0.26 s, to look for its types).
            batch = pa.RecordBatch.from_arrays(
                [pa.Array.from_buffers(pa.float64(), len(column), [None, pa.py_buffer(column)]) for column in block],
                names=names)
            if writer is None:
                writer = pa_csv.CSVWriter(f, batch.schema, write_options=options)
            writer.write_batch(batch)
        if writer is not None:
            writer.close()


def result_array(result):
    """The result table as a structured array (a view, no copy): a float64 field per column, ``time`` first."""
    table = np.ascontiguousarray(result.table)
    return table.view(np.dtype([(name, "<f8") for name in _names(result)])).reshape(len(table))


def _write_npy(path, result):
    with atomic_write(path, "wb") as f:
        np.save(f, result_array(result), allow_pickle=False)


_WRITERS = {RESULTS: _write_csv, RESULTS_NPY: _write_npy}


def write_results(result, out_dir, source, in_process=False, more=None, checkpoint=None, results="csv"):
    """Write the results (``results.csv``, ``results.npy`` or both: ``results`` is a key of :data:`FORMATS`),
    what ``more()`` writes (the figures) and ``summary.json`` into ``out_dir`` as one set; remove a stale
    failure report, and a results file of the other format, first.  ``checkpoint()`` is called after each
    file (see :func:`wmr_cosim.fileio.file_set`).  Returns the content of ``summary.json``."""
    names = FORMATS[results]
    stale = tuple(n for n in _WRITERS if n not in names)
    with file_set(out_dir, remove=(FAILURE, PARTIAL, *stale), checkpoint=checkpoint) as files:
        for name in names:
            _WRITERS[name](out_dir / name, result)
        if more is not None:
            more()
        data = summary(result, source, in_process)
        data["files"] = files.digests()
        write_json(out_dir / SUMMARY, data)
    return data


def write_failure(error, out_dir, source):
    """A failed or interrupted run: ``failure.json`` with the reason, and the rows up to the
    failure in ``results.partial.csv``.  ``results.csv`` and ``summary.json`` are left as they
    were: a run that did not finish is never reported as a result.

    ``error`` is a SimulationError (``"status": "failed"``) or a RunInterrupted
    (``"status": "interrupted"``, with the signal and the time the run reached)."""
    partial = getattr(error, "partial", None)
    if isinstance(error, KeyboardInterrupt):
        signal_name = getattr(error, "signal_name", "SIGINT")
        report = {"status": "interrupted", "source": str(source), "signal": signal_name,
                  "time": getattr(error, "time", None)}
    else:
        report = {"status": "failed", "source": str(source), "error": str(error)}
    with file_set(out_dir, remove=(PARTIAL,)) as files:  # the partial results of an earlier run are not these
        if partial is not None and len(partial.times):
            _write_csv(out_dir / PARTIAL, partial)
            report["last_time"] = float(partial.times[-1])
            report["partial_results"] = PARTIAL
        report["files"] = files.digests()
        write_json(out_dir / FAILURE, report)


def inconsistent_files(out_dir, record=SUMMARY):
    """The files that do not match the record (``summary.json``, or ``failure.json``) of ``out_dir``.

    Returns the names of the files the record lists whose size or SHA-256 differ, or that
    are missing; an empty list means the set is whole.  A record that is missing or
    unreadable, or that lists no files (written by a version before records did), is
    itself returned.
    """
    out_dir = Path(out_dir)
    try:
        files = json.loads((out_dir / record).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return [record]
    bad = []
    for name, expected in files.items():
        try:
            if file_digest(out_dir / name) != expected:
                bad.append(name)
        except OSError:
            bad.append(name)
    return bad


def read_results_csv(path):
    """Read a ``results.csv``: returns ``(times, columns, data)``."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return table[:, 0], header[1:], table[:, 1:]
