"""Reference results of the four FMUs, kept as the FMI cross-check rules and the Reference-FMUs keep them.

Next to each FMU ``<model>.fmu`` the build writes

* ``<model>_in.csv``: the input signals (only for FMUs with inputs);
* ``<model>_ref.csv``: the outputs a host must get from the FMU with its default
  parameters and those inputs;
* ``<model>_ref.opt``: start and stop time, the communication step and the output interval.

The files follow the cross-check rules (version 4.1, appendix B): comma separated, the
variable names quoted on the first line, time in the first column, never decreasing, a
jump of an input written as two rows at the same time (before and after). Values have 17
significant digits, so they read back bit for bit. A host reproduces a reference by applying
the inputs at the start of each communication step (the value after a jump) and recording
the outputs after it; the first row holds the outputs after initialization, the row at t_k+1
those after ``doStep(t_k, h)``. With fmpy: ``fmpy simulate <model>.fmu --input-file
<model>_in.csv --output-interval <StepSize> --stop-time <StopTime>``.

Each component's case is ``reference_case()`` in its folder, ``<name>_fmu/reference.py``
(not shipped inside the FMU).  The reference outputs are computed from the core math in this process, never by
running the FMU, so a comparison with the FMU compares two independent paths (the FMU's
own copy of the core behind pythonfmu and a host's FMI calls against the core itself).
The inputs are chosen to exercise each model:

* plant: piecewise-constant u1, u2, d1, d2 that accelerate, brake and turn the robot;
* PI-FC: reference steps up and down with the output y of the nominal plant (2) in closed
  loop with the controller, errors large enough to saturate the fuzzy block;
* planner: the pose of the robot in the paper case (the loop of Fig. 3 in one process),
  pushed 0.3 m off the reference for one second so that the correction branch of (3)
  engages;
* disturbance: eq. (20) over its six switching times.
"""

import importlib
import math
from dataclasses import dataclass
from pathlib import Path

from ..fileio import atomic_write
from .build import BuildResult
from .registry import COMPONENTS

__all__ = ["ReferenceCase", "reference_case", "default_core", "piecewise_inputs", "piecewise_value", "sample_time",
           "reference_files", "write_reference_results",
           "read_ref_opt", "SUFFIXES"]

SUFFIXES = ("_in.csv", "_ref.csv", "_ref.opt")
# The tolerance a host's run should meet: the core integrates exactly or to round-off.
REL_TOL = 1e-9


@dataclass(frozen=True)
class ReferenceCase:
    """One reference run: the time grid, the input rows (or None) and the output rows.

    ``inputs`` and ``outputs`` are ``(names, rows)``; each row is ``(time, value, ...)``.
    """

    model: str
    start_time: float
    stop_time: float
    step_size: float
    inputs: tuple
    outputs: tuple


def default_core(name, **changes):
    """The core objects of component ``name`` with the parameter values a host gets when it sets none."""
    component = COMPONENTS[name]
    return component.block.core({**component.parameter_defaults(), **changes})


def sample_time(k, h):
    return k * h  # as fmpy computes its communication points: start + n h, not a running sum


def piecewise_value(schedule, k):
    """The value of a piecewise-constant signal at sample k; ``schedule`` is ((from sample, value), ...)."""
    value = 0.0
    for start, level in schedule:
        if start <= k:
            value = level
    return value


def _input_rows(n, h, held, left):
    """Rows of ``_in.csv`` for samples 0..n: ``held(k)`` the values applied over step k,
    ``left(k)`` their values just before t_k; a jump is written as two rows at t_k."""
    rows = []
    for k in range(n + 1):
        values = held(k)
        before = left(k) if k else values
        if before != values:
            rows.append((sample_time(k, h),) + tuple(before))
        rows.append((sample_time(k, h),) + tuple(values))
    return rows


def piecewise_inputs(n, h, schedules, base=None):
    """Inputs that are ``base[k]`` (sampled, continuous) plus piecewise-constant steps.

    Returns ``(held, rows)``: the values applied over each step k, and the ``_in.csv`` rows.
    """
    base = base or (lambda k: (0.0,) * len(schedules))

    def held(k):
        return tuple(b + piecewise_value(s, k) for b, s in zip(base(k), schedules))

    def left(k):
        return tuple(b + piecewise_value(s, k - 1) for b, s in zip(base(k), schedules))

    return [held(k) for k in range(n + 1)], _input_rows(n, h, held, left)


# -- the cases: ``reference_case()`` in each component's ``<name>_fmu/reference.py`` ----------------


def reference_case(name, **options):
    """The :class:`ReferenceCase` of component ``name`` (options: those of its ``reference_case``)."""
    module = importlib.import_module(f"{__package__}.{name}_fmu.reference")
    return module.reference_case(**options)


# -- files ---------------------------------------------------------------------------------------


def _number(value):
    if not math.isfinite(value):
        raise ValueError(f"non-finite value {value!r} in a reference result")
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _csv(names, rows):
    lines = [",".join(f'"{name}"' for name in ("time",) + tuple(names))]
    lines += [",".join(f"{row[0]:.12g}" if i == 0 else _number(v) for i, v in enumerate(row)) for row in rows]
    return ("\n".join(lines) + "\n").encode()


def _opt(case):
    lines = [
        f"StartTime, {case.start_time:.12g}",
        f"StopTime, {case.stop_time:.12g}",
        f"StepSize, {case.step_size:.12g}",
        f"RelTol, {REL_TOL:g}",
        f"OutputIntervalLength, {case.step_size:.12g}",
    ]
    return ("\n".join(lines) + "\n").encode()


def reference_files(case):
    """The files of ``case``: dict file name -> bytes (``_in.csv`` only when the model has inputs)."""
    files = {}
    if case.inputs is not None:
        files[f"{case.model}_in.csv"] = _csv(*case.inputs)
    files[f"{case.model}_ref.csv"] = _csv(*case.outputs)
    files[f"{case.model}_ref.opt"] = _opt(case)
    return files


def read_ref_opt(path):
    """The settings of a ``_ref.opt`` file: dict name -> float."""
    settings = {}
    for line in Path(path).read_text().splitlines():
        name, sep, value = line.partition(",")
        if sep:
            settings[name.strip()] = float(value)
    return settings


def write_reference_results(out_dir, force=False):
    """Write the reference files of the four FMUs into ``out_dir``; return a :class:`BuildResult` per file.

    The results take milliseconds to compute, so they are always computed and a file is
    rewritten only when its content differs (or ``force``): a change in the core math or in
    the defaults of an FMU is never missed, and nothing else touches the files.
    """
    out_dir = Path(out_dir)
    results = []
    for name in COMPONENTS:
        for file_name, data in reference_files(reference_case(name)).items():
            target = out_dir / file_name
            if not force and target.is_file() and target.read_bytes() == data:
                results.append(BuildResult(target, built=False))
                continue
            with atomic_write(target, "wb") as f:
                f.write(data)
            results.append(BuildResult(target, built=True))
    return results
