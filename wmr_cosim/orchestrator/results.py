"""Result files of a run: ``results.csv``, ``summary.json``, and what a failed run leaves.

``results.csv`` has a ``time`` column, then one ``<element>.<variable>`` column per
Real output of every element; row 0 holds the outputs after initialization and the
last row the stop time.  Values are written with 17 significant digits, so they read
back bit for bit.  Every file is written atomically (:mod:`wmr_cosim.fileio`).
"""

import math

import numpy as np

from ..fileio import atomic_write, write_json

__all__ = ["tracking_metrics", "write_results", "write_failure", "read_results_csv", "summary"]

RESULTS = "results.csv"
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
        "unconnected_inputs": [".".join(u) for u in result.unconnected],
        "warnings": result.warnings,
        "elements": result.models,
        "parameters": result.parameters,
    }


def _write_csv(path, result):
    table = np.column_stack([result.times, result.data])
    with atomic_write(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(["time"] + result.columns) + "\n")
        np.savetxt(f, table, delimiter=",", fmt="%.17g")


def write_results(result, out_dir, source, in_process=False):
    """Write ``results.csv`` and ``summary.json`` into ``out_dir``; remove a stale failure report."""
    _write_csv(out_dir / RESULTS, result)
    data = summary(result, source, in_process)
    write_json(out_dir / SUMMARY, data)
    for stale in (FAILURE, PARTIAL):
        (out_dir / stale).unlink(missing_ok=True)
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
    (out_dir / PARTIAL).unlink(missing_ok=True)  # the partial results of an earlier run are not these
    if partial is not None and len(partial.times):
        _write_csv(out_dir / PARTIAL, partial)
        report["last_time"] = float(partial.times[-1])
        report["partial_results"] = PARTIAL
    write_json(out_dir / FAILURE, report)


def read_results_csv(path):
    """Read a ``results.csv``: returns ``(times, columns, data)``."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return table[:, 0], header[1:], table[:, 1:]
