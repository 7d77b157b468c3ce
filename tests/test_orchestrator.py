"""The orchestrator on the paper-case SSP: equivalence with the in-process loop, algorithms, checks, files."""

import csv
import json
import math
import re
import shutil
import sys
import zipfile

import numpy as np
import pytest
from published import DIVERGENCE, DIVERGENCE_TOLERANCE, PAPER_CASE, RESULTS_HEADER

from wmr_cosim.core.errors import SimulationError, UserError
from wmr_cosim.orchestrator.master import Execution
from wmr_cosim.orchestrator.results import read_results_csv, write_failure, write_results
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.orchestrator.system import derive_order, load_system
from wmr_cosim.ssp.read import open_ssp


def max_difference(a, b):
    assert a.columns == b.columns
    np.testing.assert_array_equal(a.times, b.times)
    return float(np.max(np.abs(a.data - b.data)))


def test_gauss_seidel_cosimulation_equals_the_in_process_loop(runs):
    """docs/cosimulation.md: planner, controllers, then plant reproduce the sampled-data loop exactly."""
    assert max_difference(runs["gauss-seidel", False], runs["gauss-seidel", True]) <= 1e-9


def test_the_in_process_run_reports_the_parameters_the_fmus_report(runs):
    """Every parameter and calculated parameter (the PI-FCs' K_P, K_I, B_de, B_du, lambda), as the master
    reads them back from the FMUs: the in-process run computes the calculated ones with the same blocks."""
    cosim, in_process = runs["gauss-seidel", False].parameters, runs["gauss-seidel", True].parameters
    assert {"K_P", "K_I"} <= set(cosim["pifc_v"])
    assert in_process == cosim
    assert [list(p) for p in in_process.values()] == [list(p) for p in cosim.values()]  # the same order


def test_jacobi_cosimulation_equals_the_in_process_jacobi_loop(runs):
    assert max_difference(runs["jacobi", False], runs["jacobi", True]) <= 1e-9


def test_jacobi_adds_a_delay_and_says_by_how_much(runs):
    """Jacobi feeds each block the previous step's outputs: one sample of delay per discrete link.
    On the paper case the robot's path moves by about 3 mm (2.8 mm at most, 1.2 mm at the end) and
    the control signals by about 5 % of their peaks (u1 5.0 %, u2 3.8 %)."""
    gs, jac = runs["gauss-seidel", False], runs["jacobi", False]
    dx = np.hypot(gs.signal("plant.x") - jac.signal("plant.x"), gs.signal("plant.y") - jac.signal("plant.y"))
    assert 2e-3 < dx.max() < 4e-3
    for u in ("pifc_v.u", "pifc_theta.u"):
        relative = np.abs(gs.signal(u) - jac.signal(u)).max() / np.abs(gs.signal(u)).max()
        assert 0.02 < relative < 0.08, u
    # the first reference reaches C-1 one step later
    first = lambda r: int(np.argmax(r.signal("pifc_v.r_f") > 0))  # noqa: E731
    assert first(jac) == first(gs) + 1


def test_paper_case_reaches_the_goal(runs):
    r = runs["gauss-seidel", False]
    assert r.times[0] == 0.0 and r.times[-1] == pytest.approx(1200.0) and len(r.times) == 12001
    x, y = r.signal("plant.x")[-1], r.signal("plant.y")[-1]
    assert math.hypot(x - 1.0, y - 11.0) < 0.05
    error = np.hypot(r.signal("planner.e_x"), r.signal("planner.e_y"))
    assert error.max() < 0.3
    # row 0 holds the initial outputs: the robot at the start, the controllers at rest
    assert (r.signal("plant.x")[0], r.signal("plant.y")[0]) == (10.0, 1.0)
    assert r.signal("pifc_v.u")[0] == 0.0 and r.signal("planner.e_x")[0] == 0.0


def test_derived_order_is_planner_controllers_then_plant(paper_ssp):
    with open_ssp(paper_ssp) as package:
        system = load_system(package)
    order = derive_order(system)
    assert order[0] == "planner" and order[-1] == "plant"
    assert order.index("pifc_v") < order.index("plant") and order.index("disturbance") < order.index("plant")
    assert system.unconnected == []


def test_another_order_is_not_the_sampled_data_loop(paper_ssp, runs):
    """Plant first: the blocks see x(t_k+1), an implicit scheme; the order matters and is honoured."""
    r = simulate_ssp(paper_ssp, order=["plant", "disturbance", "planner", "pifc_v", "pifc_theta"], stop_time=100)
    ref = runs["gauss-seidel", False]
    assert r.order[0] == "plant"
    assert np.abs(r.signal("plant.x") - ref.signal("plant.x")[:1001]).max() > 1e-6


def test_parameter_override_reaches_the_fmu(paper_ssp):
    r = simulate_ssp(paper_ssp, stop_time=50, overrides=["planner.speed=0.03", "pifc_v.mode=1"])
    assert r.parameters["planner"]["speed"] == 0.03 and r.parameters["pifc_v"]["mode"] == 1
    assert r.signal("planner.v_r")[20] == pytest.approx(0.03, rel=1e-6)


@pytest.mark.parametrize("override, message", [
    ("plnr.speed=1", "unknown element 'plnr' (did you mean 'planner'?)"),
    ("planner.sped=1", "planner has no parameter 'sped' (did you mean 'speed'?)"),
    ("planner.speed=fast", "bad value 'fast' for speed: expected a finite number"),
    ("planner.v_r=1", "planner.v_r is a output, not a parameter"),
    ("planner.n_obstacles=2.5", "bad value '2.5' for n_obstacles: expected an integer"),
    ("plannerspeed", "expected element.parameter=value"),
    ("pifc_v.beta=1", "pifc_v: beta = 1 is not allowed: it must be > 1"),
])
def test_bad_overrides_are_user_errors(paper_ssp, override, message):
    with pytest.raises(UserError) as e:
        simulate_ssp(paper_ssp, stop_time=1, overrides=[override])
    assert message in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("kwargs, message", [
    (dict(step_size=0.05), "step size 0.05 s differs from planner.h = 0.1 s"),
    (dict(stop_time=10.05), "is not a whole number of steps of 0.1 s"),
    (dict(order=["planner", "plant"]), "must name every element once"),
    (dict(algorithm="euler"), "unknown algorithm 'euler'"),
    (dict(bound=0.0), "bound 0 is not allowed: it must be > 0"),
    (dict(stop_time=1e9), "10000000000 steps of 20 signals would take 1490 GiB of results"),
])
def test_bad_settings_are_user_errors(paper_ssp, kwargs, message):
    with pytest.raises(UserError, match=message.replace("(", r"\(").replace(")", r"\)")):
        simulate_ssp(paper_ssp, **kwargs)


@pytest.fixture(scope="module")
def diverged(paper_ssp):
    """The SimulationError of the paper case with eps = 0.05 m (docs/cosimulation.md), run once."""
    with pytest.raises(SimulationError) as e:
        simulate_ssp(paper_ssp, overrides=["planner.eps_x=0.05", "planner.eps_y=0.05"])
    return e.value


def test_divergence_stops_the_run_with_time_and_error(diverged):
    """docs/cosimulation.md: eps = 0.05 m makes the outer loop diverge; the planner stops it."""
    # the sample at 14.5 s, between the published 1 m at 10.0 s and 10 m at 18.3 s (tests/published.py)
    assert re.match(r"^planner: fmi2DoStep at t = 14\.5 s failed: tracking error 5\.097 m at t = 14\.5 s "
                    r"exceeds max_tracking_error = 5 m", str(diverged)), str(diverged)
    partial = diverged.partial
    assert partial.times[-1] == pytest.approx(14.6)  # the failed step's row is kept: its cause may be there
    assert np.isfinite(partial.data).all()
    error = np.hypot(partial.signal("planner.e_x"), partial.signal("planner.e_y"))
    for bound, published in DIVERGENCE.items():
        if bound < 5.0:
            first = partial.times[np.argmax(error > bound)]
            assert first == pytest.approx(published, abs=DIVERGENCE_TOLERANCE)


def test_a_signal_past_the_bound_stops_the_run(paper_ssp):
    with pytest.raises(SimulationError, match=r"signal planner.x_r passed the bound 5 with 10 at t = 0 s"):
        simulate_ssp(paper_ssp, stop_time=10, bound=5.0)


def test_a_non_finite_signal_stops_the_run_naming_it(paper_ssp):
    """An overflowing plant: the first non-finite output is named (the planner's v_r = e_x / h
    overflows), not the controller that refuses it as input in the same macro step."""
    with pytest.raises(SimulationError, match=r"^signal planner\.v_r became inf at t = 7\.6 s$") as e:
        simulate_ssp(paper_ssp, stop_time=10, bound=math.inf,
                     overrides=["plant.k_p1=1e308", "planner.max_tracking_error=1.7e308"])
    assert not np.isfinite(e.value.partial.data).all()


def test_results_files(runs, tmp_path):
    r = runs["gauss-seidel", False]
    summary = write_results(r, tmp_path, "paper_case.ssp")
    with open(tmp_path / "results.csv", encoding="utf-8", newline="") as f:
        assert f.readline() == RESULTS_HEADER  # as raw text, not through the project's reader
        rows = list(csv.reader(f))
    table = np.array(rows, dtype=float)
    np.testing.assert_array_equal(table[:, 0], r.times)
    np.testing.assert_array_equal(table[:, 1:], r.data)
    times, columns, data = read_results_csv(tmp_path / "results.csv")
    assert columns == r.columns and columns[0] == "planner.x_r" and "disturbance.d2" in columns
    np.testing.assert_array_equal(times, r.times)
    np.testing.assert_array_equal(data, r.data)  # 17 significant digits: bit for bit
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    for key in ("final_distance_to_goal", "max_tracking_error", "rms_tracking_error", "steps", "wall_time_s",
                "algorithm"):
        assert key in on_disk
    assert on_disk["steps"] == 12000 and on_disk["algorithm"] == "gauss-seidel"
    # the summary's figures, computed here from the columns, and as published
    error = np.hypot(r.signal("planner.e_x"), r.signal("planner.e_y"))
    expected = {"final_distance_to_goal": math.hypot(r.signal("plant.x")[-1] - 1.0, r.signal("plant.y")[-1] - 11.0),
                "max_tracking_error": error.max(), "rms_tracking_error": math.sqrt(np.mean(error**2))}
    for key, value in expected.items():
        assert on_disk[key] == pytest.approx(value, rel=1e-12), key
        published, half_digit = PAPER_CASE[key]
        assert abs(on_disk[key] - published) <= half_digit, key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv", "summary.json"]


def test_a_failed_run_keeps_earlier_results_and_writes_no_result(paper_ssp, runs, diverged, tmp_path):
    write_results(runs["gauss-seidel", False], tmp_path, paper_ssp)
    before = (tmp_path / "results.csv").read_bytes(), (tmp_path / "summary.json").read_bytes()
    write_failure(diverged, tmp_path, paper_ssp)
    assert ((tmp_path / "results.csv").read_bytes(), (tmp_path / "summary.json").read_bytes()) == before
    failure = json.loads((tmp_path / "failure.json").read_text())
    assert failure["status"] == "failed" and "max_tracking_error" in failure["error"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["failure.json", "results.csv", "results.partial.csv",
                                                          "summary.json"]


def _edit_ssd(paper_ssp, tmp_path, old, new):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(paper_ssp) as z:
        z.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert old in text
    ssd.write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize("old, new, message", [
    ('startElement="plant" startConnector="v"', 'startElement="plant" startConnector="vv"',
     "component 'plant' declares no connector 'vv'"),
    ('endElement="pifc_v" endConnector="y"', 'endElement="pifc_v" endConnector="u"', "pifc_v.u must be an input"),
    ('endElement="planner" endConnector="y"', 'endElement="planner" endConnector="x"', "planner.x is already fed"),
    ('startElement="disturbance" startConnector="d1"', 'startElement="nobody" startConnector="d1"',
     "there is no component 'nobody'"),
])
def test_wiring_errors_name_the_connection(paper_ssp, tmp_path, old, new, message):
    folder = _edit_ssd(paper_ssp, tmp_path, old, new)
    with pytest.raises(UserError, match=message):
        simulate_ssp(folder, stop_time=1)


def test_unconnected_inputs_are_listed(paper_ssp, tmp_path):
    import re

    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(paper_ssp) as z:
        z.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = re.sub(r'\s*<ssd:Connection[^>]*startElement="disturbance"[^>]*/>', "", ssd.read_text())
    ssd.write_text(text)
    r = simulate_ssp(folder, stop_time=1)
    assert r.unconnected == [("plant", "d1"), ("plant", "d2")]


def test_an_unpacked_folder_runs_like_the_archive(paper_ssp, runs, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(paper_ssp) as z:
        z.extractall(folder)
    r = simulate_ssp(folder, stop_time=100)
    np.testing.assert_array_equal(r.data, runs["gauss-seidel", False].data[:1001])
    shutil.rmtree(folder)


def test_two_executions_in_one_process_do_not_interfere(paper_ssp, tmp_path):
    """Two systems side by side, stepped alternately: each equals its own solo run."""
    with open_ssp(paper_ssp) as a, open_ssp(paper_ssp) as b:
        sa, sb = load_system(a), load_system(b)
        sb.set_parameter("planner.speed=0.03")
        ea = Execution(sa, 0.1, 0.0, 20.0, "gauss-seidel", derive_order(sa))
        eb = Execution(sb, 0.1, 0.0, 20.0, "gauss-seidel", derive_order(sb))
        try:
            for e in (ea, eb):
                e.setup()
                e.initialize()
            for k in range(0, 200, 10):
                ea.advance(k, k + 10)
                eb.advance(k, k + 10)
        finally:
            ea.close()
            eb.close()
    solo = simulate_ssp(paper_ssp, stop_time=20.0, overrides=["planner.speed=0.03"])
    np.testing.assert_array_equal(eb.data, solo.data)
    assert not np.array_equal(ea.data, eb.data)


def _log_through(log, instance, text):
    """Send a message the way an FMU does: through the logger in ``log``'s callbacks."""
    log.callbacks.logger(log.callbacks.componentEnvironment, instance, 0, b"logAll", text)


def test_the_fmi_log_keeps_only_the_latest_messages():
    from wmr_cosim.orchestrator.slave import FmiLog

    log = FmiLog(keep=3)
    for i in range(10):
        _log_through(log, b"chatty", f"step {i}".encode())
    assert log.take("chatty") == [(0, "step 7"), (0, "step 8"), (0, "step 9")]
    assert log.take("chatty") == []


def test_fmi_logs_side_by_side_keep_their_own_messages_and_outlive_nothing(capsys):
    """Two systems with the same element names; the first one's log is gone before the last message."""
    import gc

    from wmr_cosim.orchestrator.slave import FmiLog

    a, b = FmiLog(), FmiLog()
    _log_through(a, b"planner", b"for a")
    _log_through(b, b"planner", b"for b")
    assert a.take("planner") == [(0, "for a")] and b.take("planner") == [(0, "for b")]
    callbacks = a.callbacks
    del a
    gc.collect()
    callbacks.logger(callbacks.componentEnvironment, b"planner", 0, b"logAll", b"nobody listens")  # no crash
    assert "nobody listens" in capsys.readouterr().out  # fmpy's default printer took it
    assert b.take("planner") == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_fmu_libraries_stay_loaded_and_are_reused(paper_ssp):
    """Unloading a pythonfmu library corrupts the process heap (it then aborts at exit), so the
    orchestrator frees instances without unloading, and a second run reuses the same library."""
    from pathlib import Path

    from wmr_cosim.orchestrator.slave import extracted_fmu

    simulate_ssp(paper_ssp, stop_time=1)
    with open_ssp(paper_ssp) as package:
        fmu = package.resolve("resources/wmr_pifc.fmu")
        folder = Path(extracted_fmu(fmu))
        assert Path(extracted_fmu(fmu)) == folder  # unpacked once per process
    library = str(folder / "binaries" / "linux64" / "wmr_pifc.so")

    def loaded():  # the executable mappings of every wmr_pifc.so: other tests may run other builds in-process
        return [line.split()[-1] for line in Path("/proc/self/maps").read_text().splitlines()
                if line.endswith("/wmr_pifc.so") and "r-xp" in line]

    before = loaded()
    assert before.count(library) == 1
    simulate_ssp(paper_ssp, stop_time=1)
    assert loaded() == before  # nothing loaded again, from this folder or another


@pytest.mark.parametrize("generation", [2, 3])
def test_each_slave_gets_the_function_types_fmpy_reads(fmu_dir, fmu3_dir, generation, monkeypatch):
    """The signatures fmpy reads for every instance, read once per class: a later instance's functions
    are its own library's, with the argument and result types a plain fmpy slave of that FMU gets."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from wmr_cosim.components.build import fmu_path
    from wmr_cosim.orchestrator import slave

    path = fmu_path(fmu_dir if generation == 2 else fmu3_dir, "plant")
    md = read_model_description(str(path))
    base, ours = (FMU2Slave, slave.FMU2SlaveReadOnce) if generation == 2 else (FMU3Slave, slave.FMU3SlaveReadOnce)
    readings = []
    fmpys = base._loadFunctions
    monkeypatch.setattr(base, "_loadFunctions", lambda self: readings.append(self) or fmpys(self))
    monkeypatch.setattr(ours, "_signatures", None)  # as in a new process
    made = [slave.FmuSlave(f"p{i}", path, md, slave.FmiLog()).fmu for i in range(2)]
    assert readings == made[:1]  # fmpy's reading for the first instance only
    plain = (FMU2Slave if generation == 2 else FMU3Slave)(
        guid=md.guid, unzipDirectory=slave.extracted_fmu(path), modelIdentifier=md.coSimulation.modelIdentifier)
    assert len(plain._functions) >= 34  # FMI 2.0 co-simulation has 34, FMI 3.0 more
    for fmu in made:
        assert fmu._functions.keys() == plain._functions.keys()
        for name, function in fmu._functions.items():
            assert function is getattr(fmu.dll, name)  # this instance's library's
            expected = plain._functions[name]
            assert (function.argnames, function.argtypes, function.restype) == (
                expected.argnames, expected.argtypes, expected.restype), name


EXIT_CHECK = """
import atexit, ctypes, sys
from pathlib import Path

ssp, library, offset = sys.argv[1], sys.argv[2], int(sys.argv[3], 16)


def state_at_exit():  # registered first, so run last of Python's exit functions: after the orchestrator's
    base = next(int(line.split("-")[0], 16) for line in Path("/proc/self/maps").read_text().splitlines()
                if line.endswith("/" + library) and line.split()[2] == "00000000")
    print("released" if ctypes.c_void_p.from_address(base + offset).value is None else "still held", flush=True)


atexit.register(state_at_exit)
from wmr_cosim.orchestrator.simulate import simulate_ssp

simulate_ssp(ssp, stop_time=1.0)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_a_run_of_an_fmu_without_a_loader_releases_pythonfmus_state_at_exit(fmu_dir, tmp_path):
    """An FMU whose binary is pythonfmu's own library (built without a C compiler, or another tool's): the
    orchestrator empties the library's state pointer at Python's exit, before the library's two releases
    of it (README, "Aborts at exit"). Without it the pointer is still held there."""
    import ctypes
    import subprocess
    from pathlib import Path

    from conftest import without_loader
    from test_c_host import STATE_SYMBOL

    from wmr_cosim.components.build import fmu_path
    from wmr_cosim.orchestrator.slave import extracted_fmu
    from wmr_cosim.ssp.paper_case import write_paper_case

    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm (Debian: binutils) to read the symbol table of pythonfmu's library")
    for name in ("pifc", "planner", "disturbance"):
        shutil.copy(fmu_path(fmu_dir, name), tmp_path)
    without_loader(fmu_path(fmu_dir, "plant"), fmu_path(tmp_path, "plant"))
    binaries = Path(extracted_fmu(fmu_path(fmu_dir, "plant"))) / "binaries" / "linux64"
    real = binaries / "wmr_plant_pythonfmu.so"  # the binary of the copy without a loader
    symbols = subprocess.run([nm, "--defined-only", str(real)], capture_output=True, text=True, check=True).stdout
    offsets = [line.split()[0] for line in symbols.splitlines() if line.endswith(f" {STATE_SYMBOL}")]
    assert len(offsets) == 1
    done = subprocess.run([sys.executable, "-c", EXIT_CHECK, str(write_paper_case(tmp_path).path), "wmr_plant.so",
                           offsets[0]], capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stdout) == (0, "released\n"), done.stderr[-2000:]
    # this project's loader hides pythonfmu's library and releases its state itself (python_host.h)
    assert not hasattr(ctypes.CDLL(str(binaries / "wmr_plant.so")), "finalizePythonInterpreter")


def test_the_release_at_exit_is_registered_once_per_pythonfmu_library_and_never_for_a_loader(fmu_dir, monkeypatch):
    import ctypes
    from pathlib import Path

    from wmr_cosim.components.build import fmu_path
    from wmr_cosim.orchestrator import slave

    folder = Path(slave.extracted_fmu(fmu_path(fmu_dir, "disturbance"))) / "binaries" / "linux64"
    registered = []
    monkeypatch.setattr(slave.atexit, "register", registered.append)
    monkeypatch.setattr(slave, "_RELEASED", set())
    slave._release_pythonfmu_state_at_exit(ctypes.CDLL(str(folder / "wmr_disturbance.so")))  # the loader
    assert registered == []
    library = ctypes.CDLL(str(folder / "wmr_disturbance_pythonfmu.so"))  # pythonfmu's own
    for _ in range(2):
        slave._release_pythonfmu_state_at_exit(library)
    assert len(registered) == 1 and registered[0] is library.finalizePythonInterpreter
    assert (registered[0].argtypes, registered[0].restype) == ([], None)
