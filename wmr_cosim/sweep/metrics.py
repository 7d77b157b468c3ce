"""The summary of one run: a few numbers per run, the row of ``sweep.csv``.

* ``final_distance_to_goal``, ``max_tracking_error``, ``rms_tracking_error`` (m): as
  ``summary.json`` gives them (:func:`wmr_cosim.orchestrator.results.tracking_metrics`);
* for every inner loop, i.e. every PI-FC element, named by the variable it controls (the
  source of its input ``y``: ``v`` for C-1, ``theta`` for C-2), with r its reference (the
  signal feeding its input ``r``, or that input's value when unconnected) and y the
  controlled variable:

  - ``overshoot_<y>_pct``: the reference's step is R = r(t*) - y(0), t* the time r is
    farthest from y(0); the overshoot is ``100 max_t (y(t) - r(t*)) / R`` (signs taken
    along R), 0 when y never passes r(t*): for a step of r this is sigma_1 of Fig. 5;
  - ``settling_<y>_s``: the time after which ``|r(t) - y(t)| <= band |R|`` for good
    (band 2 %, as Fig. 5), measured from the start of the run; for a step of r it is t_s;
    infinite when the last sample is still outside the band.  Against r(t), not r(t*): a
    reference that moves on (the velocity reference dropping to 0 at the goal) settles
    again after its last change;
  - both NaN when the reference never leaves y(0) (R = 0);
  - ``effort_<y>``: the control effort, ``sum_k |u_k - u_(k-1)|`` over the run;

* ``end_time``: the time the run reached (the stop time, unless it failed).

Loops are found by the model names of the FMUs (``wmr_pifc``, ``wmr_planner``,
``wmr_plant``); a system without them has fewer columns.
"""

import math

import numpy as np

from ..orchestrator.results import tracking_metrics

__all__ = ["run_metrics", "loops", "metric_columns", "SETTLING_BAND", "TRACKING_COLUMNS", "step_indices"]

SETTLING_BAND = 0.02  # as Fig. 5 (wmr_cosim.design.fig5.DEFAULT_BAND)
TRACKING_COLUMNS = ("final_distance_to_goal", "max_tracking_error", "rms_tracking_error")


def loops(models, links, constants=None):
    """The inner loops of a system: a list of (label, controller element, reference, controlled column).

    ``models``: element -> model name; ``links``: (source, target) "element.variable" pairs;
    ``reference`` is a column name, or the value of the controller's input r when it is
    unconnected (from ``constants``, "element.input" -> value; NaN without).
    """
    feeds = {target: source for source, target in links}
    found = []
    for element, model in models.items():
        if model != "wmr_pifc":
            continue
        y = feeds.get(f"{element}.y")
        if y is None:
            continue
        r = feeds.get(f"{element}.r")
        if r is None:
            r = float((constants or {}).get(f"{element}.r", math.nan))
        found.append((y.partition(".")[2], element, r, y))
    return found


def metric_columns(models, links):
    """The names :func:`run_metrics` gives for a system, in order."""
    names = list(TRACKING_COLUMNS)
    for label, _, _, _ in loops(models, links):
        names += [f"overshoot_{label}_pct", f"settling_{label}_s", f"effort_{label}"]
    return names + ["end_time"]


def step_indices(times, r, y, band=SETTLING_BAND):
    """(overshoot in %, settling time in s) of y following r, as defined in the module docstring."""
    y0 = y[0]
    far = int(np.argmax(np.abs(r - y0)))
    step = r[far] - y0
    if not (np.isfinite(step) and step != 0.0):
        return math.nan, math.nan
    sign = math.copysign(1.0, step)
    excess = float(np.max(sign * (y - r[far]))) / abs(step)
    overshoot = 100.0 * excess if excess > 0.0 else 0.0
    outside = np.flatnonzero(np.abs(r - y) > band * abs(step))
    if outside.size == 0:
        settling = float(times[0] - times[0])
    elif outside[-1] == len(times) - 1:
        settling = math.inf
    else:
        settling = float(times[outside[-1] + 1] - times[0])
    return overshoot, settling


def run_metrics(result, constants=None):
    """The metrics of ``result`` (a RunResult) as a dict of floats (see the module docstring);
    ``constants``: the values of the unconnected inputs, "element.input" -> value."""
    tracking = tracking_metrics(result)
    row = {name: _number(tracking[name]) for name in TRACKING_COLUMNS}
    times = result.times
    for label, element, reference, controlled in loops(result.models, result.links, constants):
        y = result.signal(controlled)
        r = result.signal(reference) if isinstance(reference, str) else np.full_like(y, reference)
        row[f"overshoot_{label}_pct"], row[f"settling_{label}_s"] = step_indices(times, r, y)
        u = result.signal(f"{element}.u")
        row[f"effort_{label}"] = float(np.abs(np.diff(u)).sum())
    row["end_time"] = float(times[-1])
    return row


def _number(value):
    return math.nan if value is None else float(value)
