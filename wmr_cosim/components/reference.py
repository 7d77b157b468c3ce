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

The reference outputs are computed here from the core math in this process, never by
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

import math
from dataclasses import dataclass
from pathlib import Path

from ..core.pifc import MODE_FUZZY, PIFuzzyController
from ..core.plant import WheeledMobileRobot, lag_integrator_response
from ..core.planner import OuterLoop
from ..fileio import atomic_write
from .build import COMPONENTS, BuildResult
from .disturbance_fmu import interface as disturbance_interface
from .pifc_fmu import interface as pifc_interface
from .planner_fmu import interface as planner_interface
from .plant_fmu import interface as plant_interface

__all__ = ["ReferenceCase", "REFERENCES", "reference_case", "reference_files", "write_reference_results",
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


def _defaults(interface):
    """The FMU's parameter values when a host sets none: the start values of its interface table."""
    return {v.name: v.start for v in interface.VARIABLES if v.causality == "parameter"}


def _time(k, h):
    return k * h  # as fmpy computes its communication points: start + n h, not a running sum


def _steps(schedule, k):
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
            rows.append((_time(k, h),) + tuple(before))
        rows.append((_time(k, h),) + tuple(values))
    return rows


def _piecewise_inputs(n, h, schedules, base=None):
    """Inputs that are ``base[k]`` (sampled, continuous) plus piecewise-constant steps.

    Returns ``(held, rows)``: the values applied over each step k, and the ``_in.csv`` rows.
    """
    base = base or (lambda k: (0.0,) * len(schedules))

    def held(k):
        return tuple(b + _steps(s, k) for b, s in zip(base(k), schedules))

    def left(k):
        return tuple(b + _steps(s, k - 1) for b, s in zip(base(k), schedules))

    return [held(k) for k in range(n + 1)], _input_rows(n, h, held, left)


# -- the four cases ------------------------------------------------------------------------------


def plant_case():
    """Model (1) driven by piecewise-constant u1, u2, d1, d2 over 20 s."""
    h, n = 0.1, 200
    params, state = plant_interface.core_objects(_defaults(plant_interface))
    schedules = (
        ((0, 0.2), (50, -0.1), (120, 0.0), (160, 0.3)),  # u1: accelerate, brake, coast, accelerate
        ((20, 0.3), (80, -0.5), (120, 0.2), (160, 0.0)),  # u2: turn left, right, left
        ((50, 0.05), (120, 0.0)),  # d1
        ((80, 0.1), (120, -0.1), (160, 0.0)),  # d2
    )
    held, in_rows = _piecewise_inputs(n, h, schedules)
    robot = WheeledMobileRobot(params, state)
    out_rows = [(0.0,) + tuple(robot.state)]
    for k in range(n):
        out_rows.append((_time(k + 1, h),) + tuple(robot.advance(*held[k], h)))  # inputs held over the step
    return ReferenceCase("wmr_plant", 0.0, _time(n, h), h, (("u1", "u2", "d1", "d2"), in_rows),
                         (("x", "y", "theta", "v", "a_v", "omega"), out_rows))


def pifc_case(mode=MODE_FUZZY):
    """The PI-FC (default parameters, C-1) on reference steps, y from the nominal plant (2) in closed loop.

    ``mode`` 1 gives the same case for the linear PI (17); the FMU's reference is the fuzzy one.
    """
    values = dict(_defaults(pifc_interface), mode=mode)
    params = pifc_interface.core_parameters(values)
    h, n = params.h, 300
    schedule = ((10, 1.0), (150, -0.5))  # r: step up at 1 s, down at 15 s (|e| passes B_e: saturation)
    controller = PIFuzzyController(params)
    y, rate = 0.0, 0.0
    samples = []
    out_rows = [(0.0, 0.0, 0.0, 0.0)]  # at rest after initialization: u_-1 = 0, e_-1 = 0
    for k in range(n + 1):
        samples.append(y)
        if k < n:
            u = controller.step(_steps(schedule, k), y)
            out_rows.append((_time(k + 1, h), u, controller.r_f, controller.e))
            y, rate = lag_integrator_response(y, rate, params.k_p * u, params.T_sigma, h)  # (2), u held
    _, in_rows = _piecewise_inputs(n, h, (schedule, ()), base=lambda k: (0.0, samples[k]))
    return ReferenceCase("wmr_pifc", 0.0, _time(n, h), h, (("r", "y"), in_rows), (("u", "r_f", "e"), out_rows))


def planner_case():
    """The planner on the robot's pose of the paper case, pushed 0.3 m in x from 20 s to 21 s."""
    from ..core.closed_loop import paper_case_setup, simulate_closed_loop

    params = planner_interface.core_parameters(_defaults(planner_interface))
    h, n = params.h, 300
    _, loop = simulate_closed_loop(paper_case_setup(), stop_time=_time(n, h), step=h)
    pose = list(zip(loop["plant.x"], loop["plant.y"], loop["plant.theta"]))
    push = ((200, 0.3), (210, 0.0))  # |e_x| > eps_x: the correction branch e_x / h of (3)
    held, in_rows = _piecewise_inputs(n, h, (push, (), ()), base=lambda k: pose[k])
    planner = OuterLoop(params)
    planner.initialize(*held[0])
    names = ("x_r", "y_r", "v_r", "theta_r", "e_x", "e_y")
    out_rows = [(0.0,) + tuple(getattr(planner, name) for name in names)]
    for k in range(n):
        out_rows.append((_time(k + 1, h),) + tuple(planner.step(_time(k, h), *held[k])))
    return ReferenceCase("wmr_planner", 0.0, _time(n, h), h, (("x", "y", "theta"), in_rows), (names, out_rows))


def disturbance_case():
    """Eq. (20) with the default parameters, 0 to 1000 s in steps of 5 s."""
    h, n = 5.0, 200
    d1, d2 = disturbance_interface.core_profiles(_defaults(disturbance_interface))
    # The value read after doStep(t_k, h) is d(t_k); the first row is d(t_0) after initialization.
    out_rows = [(0.0, d1(0.0), d2(0.0))]
    out_rows += [(_time(k + 1, h), d1(_time(k, h)), d2(_time(k, h))) for k in range(n)]
    return ReferenceCase("wmr_disturbance", 0.0, _time(n, h), h, None, (("d1", "d2"), out_rows))


# Component name (as in build.COMPONENTS) -> its reference case.
REFERENCES = {"plant": plant_case, "pifc": pifc_case, "planner": planner_case, "disturbance": disturbance_case}
assert set(REFERENCES) == set(COMPONENTS)


def reference_case(name):
    """The :class:`ReferenceCase` of component ``name``."""
    return REFERENCES[name]()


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
    for name in REFERENCES:
        for file_name, data in reference_files(reference_case(name)).items():
            target = out_dir / file_name
            if not force and target.is_file() and target.read_bytes() == data:
                results.append(BuildResult(target, built=False))
                continue
            with atomic_write(target, "wb") as f:
                f.write(data)
            results.append(BuildResult(target, built=True))
    return results
