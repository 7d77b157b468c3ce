"""Tests written against mutants of wmr_cosim/orchestrator that the suite let live (docs/mutation.md).

Each builds its inputs here (a made-up partial result, a made-up environment), so none needs
an FMU, and checks what the code must give against what the docstrings and the file formats
(docs/cosimulation.md) say.
"""

import ctypes
import json
import math
import shutil
import signal
import sysconfig
from types import SimpleNamespace

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.core.errors import SimulationError, UserError
from wmr_cosim.orchestrator import algorithms, compiled, master, slave
from wmr_cosim.orchestrator.interrupt import RunInterrupted
from wmr_cosim.orchestrator.master import RunResult
from wmr_cosim.orchestrator.results import FAILURE, PARTIAL, clearance_targets, summary, write_failure
from wmr_cosim.orchestrator.simulate import resolve_settings, simulate_ssp
from wmr_cosim.orchestrator.system import parse_value
from wmr_cosim.ssp.model import ParameterValue
from wmr_cosim.ssp.paper_case import paper_case_structure
from wmr_cosim.ssp.write import write_ssp


def partial_run(rows):
    times = np.arange(float(rows)) * 0.1
    return RunResult.from_columns(times=times, columns=["plant.x"], data=times[:, None] * 2.0, parameters={}, models={},
                     links=[], algorithm="jacobi", order=[], step_size=0.1, wall_time_s=0.0, unconnected=[],
                     warnings=[])


def failure_report(out_dir):
    return json.loads((out_dir / FAILURE).read_text(encoding="utf-8"))


def test_a_failed_run_reports_its_source_its_error_and_its_partial_rows(tmp_path):
    error = SimulationError("planner: fmi2DoStep at t = 0.3 s failed")
    error.partial = partial_run(4)
    write_failure(error, tmp_path, "paper_case.ssp")
    report = failure_report(tmp_path)
    assert set(report) == {"status", "source", "error", "last_time", "partial_results", "files"}
    assert (report["status"], report["source"], report["error"]) == (
        "failed", "paper_case.ssp", "planner: fmi2DoStep at t = 0.3 s failed")
    assert report["last_time"] == pytest.approx(0.3) and report["partial_results"] == PARTIAL
    assert (tmp_path / PARTIAL).read_text().splitlines()[0] == "time,plant.x"


def test_an_interrupted_run_reports_the_signal_and_the_time_it_reached(tmp_path):
    write_failure(RunInterrupted(signal.SIGTERM, time=12.5, partial=None), tmp_path, "s.ssp")
    report = failure_report(tmp_path)
    assert {k: report[k] for k in ("status", "source", "signal", "time")} == {
        "status": "interrupted", "source": "s.ssp", "signal": "SIGTERM", "time": 12.5}
    assert "partial_results" not in report and not (tmp_path / PARTIAL).exists()


def test_the_loop_is_compiled_with_cc_when_nothing_names_a_compiler(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(sysconfig, "get_config_var", lambda name: None)
    asked = []
    monkeypatch.setattr(shutil, "which", lambda name: asked.append(name) or f"/bin/{name}")
    assert compiled._compiler() == "/bin/cc" and asked == ["cc"]


def test_the_loop_is_compiled_with_pythons_compiler_when_the_environment_names_none(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(sysconfig, "get_config_var", {"CC": "gcc-13 -pthread"}.get)
    monkeypatch.setattr(shutil, "which", lambda name: f"/bin/{name}")
    assert compiled._compiler() == "/bin/gcc-13"


def test_an_fmi3_message_without_an_instance_environment_is_printed_not_filed(monkeypatch):
    filed, printed = [], []

    class Log:
        def record(self, name, status, message):
            filed.append(name)

    log = Log()
    monkeypatch.setattr(slave, "_FMI3_INSTANCES", {1: (lambda: log, b"first")})
    monkeypatch.setattr(slave, "print_fmi3_message", lambda *args: printed.append(args))
    slave._dispatch3(None, 0, b"category", b"no instance yet")
    assert filed == [] and printed == [(None, 0, b"category", b"no instance yet")]
    slave._dispatch3(1, 0, b"category", b"the first")
    assert filed == [b"first"]


class Element:
    """A made-up slave for the Python loops: output = gain * (input + the end of its step)."""

    def __init__(self, gain, fail_at=None):
        self.gain, self.fail_at, self.input, self.output = gain, fail_at, 0.0, 0.0

    def set_real(self, comp, vr, n, buf):
        self.input = buf[0]
        return 0

    def do_step(self, comp, t, h, new_step):
        self.output = self.gain * (self.input + t + h)
        return 3 if t == self.fail_at else 0


def loop_plans(a, b, values):
    """Element a (no inputs) feeds element b's input: values[0] is a's output, values[1] b's."""
    def get(element, index):
        def get_real(comp, vr, n, ptr):
            values[index] = element.output
            return 0
        return get_real

    ins = [algorithms.Inputs(None, None, None, 0, None, (), "a"),
           algorithms.Inputs(b.set_real, None, None, 1, [0.0], ((0, 0),), "b")]
    steps = [algorithms.Step(a.do_step, None, "a"), algorithms.Step(b.do_step, None, "b")]
    outs = [algorithms.Outputs(get(a, 0), None, None, 1, None, "a"),
            algorithms.Outputs(get(b, 1), None, None, 1, None, "b")]
    return algorithms.Plans(elements=tuple(zip(ins, steps, outs)), inputs=(ins[1],), steps=tuple(steps),
                            outputs=tuple(outs))


@pytest.mark.parametrize("name", ["gauss-seidel", "jacobi"])
def test_the_python_loops_step_each_element_and_stop_when_asked(name):
    a, b = Element(1.0), Element(10.0, fail_at=1.5)
    values, rows, checked = [0.0, 0.0], {}, []
    state = algorithms.LoopState(values=values, t0=1.0, h=0.5, memmove=lambda dst, src, n: rows.update(
        {dst: tuple(values)}), row=1, stride=1, src=0, dst=0, check=lambda *args: checked.append(args),
        stopped=lambda: len(rows) == 3)
    with pytest.raises(algorithms.Stopped) as stop:
        algorithms.ALGORITHMS[name].loop(loop_plans(a, b, values), state, 0, 10)
    assert stop.value.steps == 3
    ends = [1.5, 2.0, 2.5]  # a's output: the end of each step, t0 + (k + 1) h
    # Gauss-Seidel: b reads a's output of the same step; Jacobi: of the step before (0 before the first)
    seen = ends if name == "gauss-seidel" else [0.0] + ends[:2]
    assert rows == {k + 1: (ends[k], 10.0 * (seen[k] + ends[k])) for k in range(3)}
    assert checked == [(1, "b", "fmi2DoStep", 3)]  # b's step from t = 1.5 s returned fmi2Error


def test_the_clearance_targets_are_the_planners_obstacles_and_each_walking_person():
    planner = {v.name: v.start for v in COMPONENTS["planner"].variables if v.causality == "parameter"}
    times = np.arange(3.0)
    result = RunResult.from_columns(times=times, columns=["people.p1_x", "people.p1_y"], data=np.column_stack([times, -times]),
                       parameters={"planner": planner, "people": {"n_people": 1}},
                       models={"planner": "wmr_planner", "people": "wmr_pedestrians"}, links=[],
                       algorithm="jacobi", order=[], step_size=1.0, wall_time_s=0.0, unconnected=[], warnings=[])
    targets = clearance_targets(result)
    assert [(t.name, t.x, t.y) for t in targets[:3]] == [("obstacle 1", 7.0, 2.0), ("obstacle 2", 5.0, 7.0),
                                                         ("obstacle 3", 1.0, 2.0)]  # the paper's (SPEC section 6)
    (name, x, y), = [(t.name, t.x, t.y) for t in targets[3:]]
    assert name == "person 1" and list(x) == [0.0, 1.0, 2.0] and list(y) == [0.0, -1.0, -2.0]


def test_the_summary_names_its_source_and_how_the_run_was_made():
    run = partial_run(11)
    s = summary(run, "dir/paper_case.ssp", in_process=True)
    assert {k: s[k] for k in ("status", "source", "in_process", "algorithm", "start_time", "stop_time", "step_size",
                              "steps")} == {"status": "ok", "source": "dir/paper_case.ssp", "in_process": True,
                                            "algorithm": "jacobi", "start_time": 0.0, "stop_time": 1.0,
                                            "step_size": 0.1, "steps": 10}


@pytest.mark.parametrize("text, value", [("true", True), ("TRUE", True), ("1", True), ("false", False),
                                         ("False", False), ("0", False)])
def test_a_boolean_is_read_from_the_xs_boolean_forms_in_any_case(text, value):
    assert parse_value(SimpleNamespace(type="Boolean", name="flag"), text, "here") is value


def test_any_other_boolean_text_is_refused_by_name():
    with pytest.raises(UserError, match=r"^here: bad value 'yes' for flag: expected true or false$"):
        parse_value(SimpleNamespace(type="Boolean", name="flag"), "yes", "here")


def test_the_compiled_loop_loads_with_its_entry_point(monkeypatch):
    if not compiled._library_path().is_file() and compiled._compiler() is None:
        pytest.skip("no C compiler: tests/test_compiled_loop.py checks that the Python loop runs")
    monkeypatch.setattr(compiled, "_LOADED", {})  # the first call in a process loads it (from the cache)
    library, problem = compiled.loop_library()
    assert problem is None
    assert library.wmr_loop.restype is ctypes.c_int and len(library.wmr_loop.argtypes) == 12


def test_closing_an_fmi3_instance_forgets_its_environment(fmu3_dir):
    path = fmu_path(fmu3_dir, "disturbance")
    s = slave.FmuSlave("d", path, read_model_description(str(path)), slave.FmiLog())
    s.instantiate()
    environment = s._environment
    assert slave._FMI3_INSTANCES[environment][1] == b"d"
    s.close()
    assert environment not in slave._FMI3_INSTANCES and not s.instantiated


def test_a_run_keeps_the_parameters_and_warns_of_a_binding_that_matches_no_variable(fmu_dir, tmp_path):
    structure = paper_case_structure()
    plant = structure.components[3]
    name, entries, source = plant.parameter_sets[0]
    plant.parameter_sets[0] = (name, entries + [ParameterValue("k_p9", "Real", 1.0)], source)
    fmus = {c.source: fmu_dir / c.source.removeprefix("resources/") for c in structure.components}
    write_ssp(structure, tmp_path / "extra.ssp", fmus)
    for in_process in (False, True):
        result = simulate_ssp(tmp_path / "extra.ssp", stop_time=0.1, in_process=in_process)
        assert result.warnings == [
            "plant: parameter binding 'k_p9' matches no variable of resources/wmr_plant.fmu (ignored)"]
        for component in structure.components:  # the parameters, as fmpy reads the model description
            md = read_model_description(str(fmus[component.source]))
            given = {v.name for v in md.modelVariables if v.causality == "parameter"}
            calculated = {v.name for v in md.modelVariables if v.causality == "calculatedParameter"}
            if in_process:  # which reports the parameters given, not those the FMU calculates (the PIFC's gains)
                assert given <= set(result.parameters[component.name])
            else:
                assert set(result.parameters[component.name]) == given | calculated


class RefusingFmu:
    """fmpy's slave as FmuSlave calls it, refusing every mode change with status 3 (error)."""

    def _refuse(self, *args):
        raise FMICallException("call", 3)

    enterInitializationMode = exitInitializationMode = _refuse


@pytest.mark.parametrize("fmi, call", [(2, "fmi2EnterInitializationMode"), (3, "fmi3EnterInitializationMode")])
def test_a_refused_initialization_names_the_call(fmi, call):
    s = object.__new__(slave.FmuSlave)  # no FMU: only what the call uses
    s.name, s.fmi, s.fmu, s.log, s.fatal, s.times = "plant", fmi, RefusingFmu(), slave.FmiLog(), False, (0.0, 1.0)
    with pytest.raises(slave.FmiCallFailed, match=rf"^plant: {call} failed \(error\)$") as failed:
        s.enter_initialization_mode()
    assert (failed.value.what, failed.value.status, s.fatal) == (call, 3, False)


def test_a_fatal_status_marks_the_slave_and_an_error_does_not():
    for status, fatal in ((3, False), (4, True)):
        s = SimpleNamespace(fatal=False)
        with pytest.raises(master._StepFailed):
            master.Execution._check(7, s, "fmi2DoStep", status)
        assert s.fatal is fatal
    s = SimpleNamespace(fatal=False)
    assert master.Execution._check(7, s, "fmi2DoStep", 1) is None and s.fatal is False  # a warning passes


def test_a_result_of_exactly_the_largest_size_is_allowed(paper_ssp, monkeypatch):
    columns = len(simulate_ssp(paper_ssp, stop_time=0.1).columns)
    monkeypatch.setattr(master, "MAX_RESULT_BYTES", 8 * 2 * columns)  # one step: two rows of 8-byte values
    assert simulate_ssp(paper_ssp, stop_time=0.1).data.shape == (2, columns)
    monkeypatch.setattr(master, "MAX_RESULT_BYTES", 8 * 2 * columns - 1)
    with pytest.raises(UserError, match=rf"^1 steps of {columns} signals would take 0 GiB of results"):
        simulate_ssp(paper_ssp, stop_time=0.1)


def test_without_a_step_size_the_run_takes_the_one_sampling_period(fmu_dir, tmp_path):
    structure = paper_case_structure()
    structure.master.step_size = None
    fmus = {c.source: fmu_dir / c.source.removeprefix("resources/") for c in structure.components}
    write_ssp(structure, tmp_path / "no_step.ssp", fmus)
    result = simulate_ssp(tmp_path / "no_step.ssp", stop_time=0.2)
    assert result.step_size == 0.1 and list(result.times) == pytest.approx([0.0, 0.1, 0.2])  # h of the paper


@pytest.mark.parametrize("fmi, call", [(2, "fmi2SetReal"), (3, "fmi3SetFloat64")])
def test_inputs_refused_before_the_first_step_name_the_call_and_the_time(fmi, call):
    run = object.__new__(master.Execution)  # only what writing one element's inputs uses
    run.values, run.times, run.log = [0.25], np.array([5.0]), slave.FmiLog()
    refusing = object.__new__(slave.FmuSlave)
    refusing.name, refusing.fmi, refusing.fatal = "plant", fmi, False
    got = []
    inputs = algorithms.Inputs(lambda comp, vr, n, buf: got.append(list(buf)) or 3, None, None, 1, [0.0],
                               ((0, 0),), refusing)
    with pytest.raises(SimulationError, match=rf"^plant: {call} at t = 5 s failed: the FMU gave no reason$"):
        run._write_inputs(inputs)
    assert got == [[0.25]]


@pytest.mark.parametrize("start, stop, step, words", [
    (math.inf, 10.0, 0.1, "start time inf s"), (0.0, math.nan, 0.1, "stop time nan s"),
    (0.0, 10.0, math.inf, "step size inf s")])
def test_a_time_that_is_not_finite_is_refused_by_name(start, stop, step, words):
    system = SimpleNamespace(structure=SimpleNamespace(start_time=start, stop_time=None,
                                                       master=SimpleNamespace(step_size=None)))
    with pytest.raises(UserError, match=rf"^{words} is not allowed: it must be a finite number$"):
        resolve_settings(system, stop_time=stop, step_size=step)
