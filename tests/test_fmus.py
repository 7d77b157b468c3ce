"""The four FMUs as built by pythonfmu and loaded by fmpy: validity, numbers, independence, errors."""

import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from wmr_cosim.components import readme
from wmr_cosim.components.build import COMPONENTS, build_fmu, fmu_path
from wmr_cosim.core import paper_case
from wmr_cosim.core.disturbance import DisturbanceProfile
from wmr_cosim.core.pifc import PIFCParameters, PIFuzzyController
from wmr_cosim.core.planner import OuterLoop, PlannerParameters
from wmr_cosim.core.plant import PlantParameters, PlantState, WheeledMobileRobot

from conftest import get, set_

NAMES = list(COMPONENTS)


def structured(t, **columns):
    return np.array(list(zip(t, *columns.values())), dtype=[("time", float)] + [(k, float) for k in columns])


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates(fmu_dir, name):
    assert validate_fmu(str(fmu_path(fmu_dir, name))) == []


@pytest.mark.parametrize("name", NAMES)
def test_model_description_is_complete(fmu_dir, name):
    md = read_model_description(str(fmu_path(fmu_dir, name)))
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit is None or v.unit in units, v.name  # None: in the units of the loop (PI-FC)
        else:
            assert v.variability in ("fixed", "discrete"), v.name
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable for u in md.outputs} == set(outputs)
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feed-through
    calculated = {v for v in md.modelVariables if v.causality == "calculatedParameter"}
    assert {u.variable for u in md.initialUnknowns} == set(outputs) | calculated
    assert md.coSimulation.canHandleVariableCommunicationStepSize == (not COMPONENTS[name].sampled)
    with zipfile.ZipFile(fmu_path(fmu_dir, name)) as z:
        assert "documentation/index.html" in z.namelist()


def test_pifc_shows_the_tuned_values(fmu_dir):
    md = read_model_description(str(fmu_path(fmu_dir, "pifc")))
    names = [v.name for v in md.modelVariables if v.causality == "calculatedParameter"]
    assert names == ["K_P", "K_I", "lambda", "B_de", "B_du"]


def simulate(host, fmu, **kwargs):
    """fmpy.simulate_fmu on an instance the host keeps (fmpy would unload the library after the run)."""
    return simulate_fmu(str(fmu), fmu_instance=host.instance(fmu, fmu.stem), fmi_type="CoSimulation", **kwargs)


def test_plant_simulates_as_the_core(fmu_dir, host):
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    u1, u2 = 0.02 * np.cos(0.3 * t), 0.05 * np.sin(0.2 * t)
    d1, d2 = np.where(t >= 5, 0.006, 0.0), np.where(t >= 7, 0.09, 0.0)
    res = simulate(host, fmu_path(fmu_dir, "plant"), stop_time=20.0, output_interval=0.1,
                       input=structured(t, u1=u1, u2=u2, d1=d1, d2=d2))
    robot = WheeledMobileRobot(PlantParameters(), PlantState(10.0, 1.0, paper_case.initial_heading(), 0, 0, 0))
    expected = [robot.state] + [robot.advance(u1[k], u2[k], d1[k], d2[k], 0.1) for k in range(len(t) - 1)]
    expected = np.array(expected)
    for i, name in enumerate(("x", "y", "theta", "v", "a_v", "omega")):
        np.testing.assert_allclose(res[name], expected[:, i], rtol=0, atol=1e-12, err_msg=name)


def test_pifc_simulates_as_the_core(fmu_dir, host):
    t = np.arange(0.0, 30.0 + 1e-9, 0.1)
    r, y = 0.02 + 0.01 * (t > 10), 0.015 * np.sin(0.5 * t)
    res = simulate(host, fmu_path(fmu_dir, "pifc"), stop_time=30.0, output_interval=0.1,
                       input=structured(t, r=r, y=y), start_values={"B_e": 0.45, "ref_filter": 2})
    c = PIFuzzyController(PIFCParameters(B_e=0.45, ref_filter=2))
    u = [0.0] + [c.step(r[k], y[k]) for k in range(len(t) - 1)]
    np.testing.assert_allclose(res["u"], u, rtol=0, atol=1e-15)


def test_planner_simulates_as_the_core(fmu_dir, host):
    params = PlannerParameters()
    ref = OuterLoop(params)
    t = np.arange(0.0, 40.0 + 1e-9, 0.1)
    # a robot that lags the start and drifts a little
    x = 10.0 - 0.015 * t
    y = 1.0 + 0.006 * t + 0.01 * np.sin(t)
    theta = np.full_like(t, 0.4)
    res = simulate(host, fmu_path(fmu_dir, "planner"), stop_time=40.0, output_interval=0.1,
                       input=structured(t, x=x, y=y, theta=theta))
    ref.initialize(x[0], y[0], theta[0])
    rows = [(ref.v_r, ref.theta_r, ref.e_x, ref.e_y)]
    for k in range(len(t) - 1):
        ref.step(t[k], x[k], y[k], theta[k])
        rows.append((ref.v_r, ref.theta_r, ref.e_x, ref.e_y))
    rows = np.array(rows)
    for i, name in enumerate(("v_r", "theta_r", "e_x", "e_y")):
        np.testing.assert_allclose(res[name], rows[:, i], rtol=0, atol=1e-12, err_msg=name)


def test_disturbance_simulates_eq_20(fmu_dir, host):
    res = simulate(host, fmu_path(fmu_dir, "disturbance"), stop_time=1200.0, output_interval=0.1)
    # the value read after doStep(t_k) is d(t_k), recorded at t_k+1
    t = res["time"]
    d1 = DisturbanceProfile(0.006)
    d2 = DisturbanceProfile(0.09)
    np.testing.assert_allclose(res["d1"][1:], [d1(tk) for tk in t[:-1]], atol=0)
    np.testing.assert_allclose(res["d2"][1:], [d2(tk) for tk in t[:-1]], atol=0)
    assert res["d1"][1101] == 0.006 and res["d1"][1100] == 0.0


def test_two_pifc_instances_in_one_process_stay_independent(fmu_dir, host):
    fmu = fmu_path(fmu_dir, "pifc")
    a = host.instantiate(fmu, "C-1", real={"B_e": 0.3})
    b = host.instantiate(fmu, "C-2", real={"B_e": 0.45, "beta": 6.0}, integer={"mode": 1})
    ca = PIFuzzyController(PIFCParameters(B_e=0.3))
    cb = PIFuzzyController(PIFCParameters(B_e=0.45, beta=6.0, mode=1))
    assert get(a, "B_du")[0] == pytest.approx(ca.tuning.B_du)
    assert get(b, "K_P")[0] == pytest.approx(cb.tuning.K_P)
    for k in range(50):
        r, y = 0.02, 0.0005 * k
        for s in (a, b):
            set_(s, r=r, y=y)
            s.doStep(k * 0.1, 0.1)
        assert get(a, "u")[0] == ca.step(r, y)
        assert get(b, "u")[0] == cb.step(r, y)


def test_wrong_communication_step_is_refused_with_both_values(fmu_dir, host):
    s = host.instantiate(fmu_path(fmu_dir, "pifc"), "C-1")
    with pytest.raises(FMICallException, match="error"):
        s.doStep(0.0, 0.05)
    assert "communication step 0.05 s (0.5 h) at t = 0.0 s is not a whole multiple of the sampling period h = 0.1 s" in host.text()
    s.doStep(0.0, 0.1)  # nothing changed: the right step still works
    p = host.instantiate(fmu_path(fmu_dir, "planner"), "planner")
    with pytest.raises(FMICallException, match="error"):
        p.doStep(0.0, 1.05)
    assert "communication step 1.05 s (10.5 h) at t = 0.0 s is not a whole multiple of the sampling period h = 0.1 s" in host.text()


BAD_PARAMETERS = [
    ("pifc", {"beta": 1.0}, {}, "beta = 1 is not allowed: it must be > 1"),
    ("pifc", {"beta": 0.5}, {}, "beta = 0.5 is not allowed: it must be > 1"),
    ("pifc", {"T_sigma": 0.0}, {}, "T_sigma = 0 is not allowed: it must be > 0"),
    ("pifc", {"h": -0.1}, {}, "h = -0.1 is not allowed: it must be > 0"),
    ("pifc", {"B_e": 0.0}, {}, "B_e = 0 is not allowed: it must be > 0"),
    ("pifc", {"m": 1.3}, {}, "m, n, p = 1.3, 1.2, 1.4 are not allowed: they must satisfy 0 < m < n < p < 2"),
    ("pifc", {"p": 2.0}, {}, "they must satisfy 0 < m < n < p < 2"),
    ("pifc", {}, {"ref_filter": 3}, "ref_filter = 3 is not allowed"),
    ("planner", {}, {"n_obstacles": 9}, "n_obstacles = 9 is not allowed: it must be in 0..8"),
    ("planner", {}, {"n_obstacles": -1}, "n_obstacles = -1 is not allowed: it must be in 0..8"),
    ("planner", {"x_start": 5.0, "y_start": 7.0}, {}, "obs2_x, obs2_y = (5, 7) is not allowed: it is on the start"),
    ("planner", {"x_goal": 10.0, "y_goal": 1.0}, {}, "x_goal, y_goal = (10, 1) is not allowed: it is on the start"),
    ("planner", {}, {"n_obstacles": 4}, "obs4_q = 0 is not allowed: it must be > 0"),
    ("plant", {"T_sigma2": -1.0}, {}, "T_sigma2 = -1 is not allowed: it must be > 0"),
    ("disturbance", {"t_2": 50.0}, {}, "must not decrease"),
]


@pytest.mark.parametrize("name, real, integer, message", BAD_PARAMETERS)
def test_bad_parameters_fail_initialization_naming_parameter_and_range(fmu_dir, host, name, real, integer, message):
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        host.instantiate(fmu_path(fmu_dir, name), "bad", real=real, integer=integer)
    assert message in host.text()


def test_divergence_stops_the_planner_with_time_and_error(fmu_dir, host):
    p = host.instantiate(fmu_path(fmu_dir, "planner"), "planner")
    set_(p, x=20.0, y=1.0)
    with pytest.raises(FMICallException, match="error"):
        p.doStep(12.5, 0.1)
    assert "tracking error 10 m at t = 12.5 s exceeds max_tracking_error = 5 m" in host.text()
    assert not p.fatal  # a refused step: the instance is still there
    assert get(p, "x_r", "y_r") == [10.0, 1.0]


def test_non_finite_input_is_refused_by_name(fmu_dir, host):
    s = host.instantiate(fmu_path(fmu_dir, "plant"), "plant")
    set_(s, u2=math.inf)
    with pytest.raises(FMICallException, match="error"):
        s.doStep(0.0, 0.1)
    assert "input u2 = inf at t = 0 s is not finite" in host.text()
    set_(s, u2=0.0)
    s.doStep(0.0, 0.1)  # the instance is usable


def test_what_fmi_forbids_to_set_is_refused(fmu_dir, host):
    s = host.instantiate(fmu_path(fmu_dir, "plant"), "plant")
    with pytest.raises(FMICallException):
        s.setReal([s.vr["k_p1"]], [2.0])
    assert "parameter k_p1 is fixed: it cannot change after initialization" in host.text()
    s2 = host.instantiate(fmu_path(fmu_dir, "plant"), "plant2")
    with pytest.raises(FMICallException):
        s2.setReal([s2.vr["x"]], [2.0])
    assert "x is an output: it cannot be set" in host.text()


def test_plant_outputs_show_the_initial_state_during_initialization(fmu_dir, host):
    s = host.instantiate(fmu_path(fmu_dir, "plant"), "plant", real={"x0": 3.0, "y0": -2.0, "v0": 0.5},
                         initialize=False)
    assert get(s, "x", "y", "v") == [3.0, -2.0, 0.5]


@pytest.mark.parametrize("name", NAMES)
def test_fmu_code_needs_only_the_standard_library(fmu_dir, tmp_path, name):
    """Run the slave from the FMU's resources in an isolated interpreter without site-packages."""
    with zipfile.ZipFile(fmu_path(fmu_dir, name)) as z:
        z.extractall(tmp_path)
    module = (tmp_path / "resources" / "slavemodule.txt").read_text().strip()
    script = f"""
import importlib, sys
sys.path.insert(0, {str(tmp_path / 'resources')!r})
for absent in ("wmr_cosim", "numpy"):
    try:
        importlib.import_module(absent)
    except ImportError:
        pass
    else:
        raise SystemExit(absent + " should not be importable here")
mod = importlib.import_module({module!r})
classes = {{c for c in vars(mod).values() if isinstance(c, type)}}  # the entry module holds the slave class only
assert len(classes) == 1, classes
cls = classes.pop()
s = cls(instance_name="iso")
s.setup_experiment(0.0)
s.enter_initialization_mode()
s.exit_initialization_mode()
for k in range(20):
    assert s.do_step(k * 0.1, 0.1)
print("ok", len(s.vars))
"""
    out = subprocess.run([sys.executable, "-I", "-S", "-c", script], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok")


@pytest.mark.parametrize("name", NAMES)
def test_readme_interface_tables_are_current(name):
    assert readme.readme_path(name).read_text() == readme.expected_readme(name)


def test_build_skips_what_is_up_to_date(tmp_path):
    first = build_fmu("disturbance", tmp_path)
    assert first.built
    assert not build_fmu("disturbance", tmp_path).built
    assert build_fmu("disturbance", tmp_path, force=True).built
    first.path.write_bytes(b"not an fmu")
    assert build_fmu("disturbance", tmp_path).built
    assert validate_fmu(str(first.path)) == []
    assert [p.name for p in tmp_path.iterdir()] == ["wmr_disturbance.fmu"]  # no partial files left


def compiler_runs(monkeypatch):
    """The commands the loader runs its compiler with from now on (a list that fills as they run)."""
    from wmr_cosim.components import loader

    calls = []
    real_run = loader.subprocess.run
    compiler = loader.loader_plan().compiler

    def run(command, **k):  # the bundle's runs (its record of imports, strip, ldd) are not the compiler's
        if command[0] == compiler:
            calls.append(command)
        return real_run(command, **k)

    monkeypatch.setattr(loader.subprocess, "run", run)
    return calls


def test_a_build_of_the_same_sources_is_the_same_fmu_identity_and_compiles_no_loader(tmp_path, monkeypatch):
    """The GUID is a UUID 5 of the build's fingerprint, so a second build elsewhere finds its loader in the
    user's cache; another build of other content gets another GUID."""
    import uuid

    from wmr_cosim.components import loader

    if loader.loader_plan().problem is not None:
        pytest.skip(f"no loader is built here: {loader.loader_plan().problem}")
    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    first = build_fmu("disturbance", tmp_path / "a").path
    compiled = list((tmp_path / "cache" / "loaders").glob("*.so"))
    assert len(compiled) == 1
    calls = compiler_runs(monkeypatch)
    second = build_fmu("disturbance", tmp_path / "b").path
    assert calls == []  # the cached loader, no compiler
    guid = read_model_description(str(first)).guid
    assert read_model_description(str(second)).guid == guid and uuid.UUID(guid).version == 5
    with zipfile.ZipFile(first) as a, zipfile.ZipFile(second) as b:
        binary = "binaries/linux64/wmr_disturbance.so"
        assert a.read(binary) == b.read(binary) == compiled[0].read_bytes()
    assert read_model_description(str(build_fmu("plant", tmp_path / "a").path)).guid != guid
    assert validate_fmu(str(second)) == []


def test_the_loaders_code_is_compiled_once_and_each_fmu_links_its_table_to_it(tmp_path, monkeypatch):
    """One compilation of the loader's code for all FMUs of a cache: a second FMU's loader is its table
    linked with that object (one compiler run, no -c), and it still refuses another FMU's GUID."""
    from wmr_cosim.components import loader

    if loader.loader_plan().problem is not None:
        pytest.skip(f"no loader is built here: {loader.loader_plan().problem}")
    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    disturbance = build_fmu("disturbance", tmp_path).path
    cache = tmp_path / "cache" / "loaders"
    assert len(list(cache.glob("*.o"))) == 1 and len(list(cache.glob("*.so"))) == 1
    calls = compiler_runs(monkeypatch)
    plant = build_fmu("plant", tmp_path).path
    assert len(calls) == 1 and "-c" not in calls[0] and "-shared" in calls[0], calls
    assert len(list(cache.glob("*.o"))) == 1 and len(list(cache.glob("*.so"))) == 2
    assert validate_fmu(str(plant)) == [] and validate_fmu(str(disturbance)) == []
    with zipfile.ZipFile(plant) as z:
        binary = z.read("binaries/linux64/wmr_plant.so")
    assert read_model_description(str(plant)).guid.encode() in binary  # its own table, not the first one's
    assert read_model_description(str(disturbance)).guid.encode() not in binary


def test_a_loader_naming_another_libpython_links_the_same_object(tmp_path, monkeypatch):
    """The libpython a loader loads is in its table, not in the compiled code: another one costs a link."""
    from wmr_cosim.components import loader

    plan = loader.loader_plan()
    if plan.problem is not None:
        pytest.skip(f"no loader is built here: {plan.problem}")
    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    variables = [(0, "x", "Real", "output")]
    loader.compile_loader("wmr_plant", variables, tmp_path / "a.so", plan, tmp_path, "guid-a")
    calls = compiler_runs(monkeypatch)
    other = loader.LoaderPlan(plan.compiler, str(tmp_path / "libpython3.11.so.1.0"), "libpython9.9.so.1.0", None)
    loader.compile_loader("wmr_plant", variables, tmp_path / "b.so", other, tmp_path, "guid-a")
    assert len(calls) == 1 and "-c" not in calls[0] and "-shared" in calls[0], calls
    assert b"libpython9.9.so.1.0" in (tmp_path / "b.so").read_bytes()
    assert b"libpython9.9.so.1.0" not in (tmp_path / "a.so").read_bytes()
    assert plan.fingerprint() != other.fingerprint()  # the FMUs' identities differ all the same


def test_a_compiler_that_fails_is_named_with_its_status(tmp_path, monkeypatch):
    from wmr_cosim.components import loader

    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    plan = loader.LoaderPlan("/bin/false", "/nowhere/libpython3.11.so.1.0", "libpython3.11.so.1.0", None)
    with pytest.raises(RuntimeError, match=r"^compiling the FMU loader failed: /bin/false exited with status 1$"):
        loader.compile_loader("wmr_plant", [(0, "x", "Real", "output")], tmp_path / "wmr_plant.so", plan, tmp_path, "g")


@pytest.mark.parametrize("then", ["kept", "removed"])
def test_a_build_after_running_fmus_in_the_same_process_is_a_whole_fmu(paper_ssp, tmp_path, then):
    """Running an FMU puts its resources folder, with its own copy of pythonfmu (no binaries), first in
    sys.path, and that copy took the name pythonfmu: a build afterwards wrote an FMU without binaries
    (the folder kept) or failed with "No module named 'pythonfmu.builder'" (the folder removed).
    In a fresh process, as a notebook would: run the paper case, maybe clear the cache, build, run again."""
    script = f"""
import shutil, sys, os
import numpy as np
from wmr_cosim.orchestrator import simulate_ssp
before = simulate_ssp({str(paper_ssp)!r}, stop_time=0.5)
import pythonfmu
assert "resources" in pythonfmu.__file__, pythonfmu.__file__  # the FMU's copy, as before the build
if {then!r} == "removed":
    shutil.rmtree(os.environ["WMR_COSIM_CACHE"])
from wmr_cosim.components.build import build_fmu
print(build_fmu("disturbance", {str(tmp_path / "out")!r}).path)
print(sys.modules["pythonfmu"].__file__)
after = simulate_ssp({str(paper_ssp)!r}, stop_time=0.5)  # the FMUs that ran before still run, the same
np.testing.assert_array_equal(after.table, before.table)
"""
    env = {**os.environ, "WMR_COSIM_CACHE": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    fmu, used = done.stdout.split()
    assert "resources" not in used  # the installed pythonfmu built it
    assert validate_fmu(fmu) == []
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    assert {"binaries/linux64/wmr_disturbance.so", "binaries/linux64/wmr_disturbance_pythonfmu.so"} <= set(names)


def test_a_pythonfmu_without_binaries_is_never_the_builder(monkeypatch, tmp_path):
    """The check itself: a pythonfmu package in sys.modules without resources/binaries is replaced by the
    installed one, and an FMU whose builder wrote no binary is refused by name."""
    from types import ModuleType

    from wmr_cosim.components import build

    (tmp_path / "pythonfmu").mkdir()
    (tmp_path / "pythonfmu" / "__init__.py").write_text("")
    copy = ModuleType("pythonfmu")
    copy.__file__ = str(tmp_path / "pythonfmu" / "__init__.py")
    monkeypatch.setitem(sys.modules, "pythonfmu", copy)
    module, name = build._library(2)
    assert module is not copy and name == "pythonfmu" and sys.modules["pythonfmu"] is module
    assert (Path(module.__file__).parent / "resources" / "binaries").is_dir()


def test_large_finite_inputs_are_not_mistaken_for_non_finite(fmu_dir, host):
    s = host.instantiate(fmu_path(fmu_dir, "pifc"), "C-1")
    set_(s, r=1.5e308, y=-1.5e308)  # finite, though their difference is not
    s.doStep(0.0, 0.1)
    assert get(s, "u")[0] == pytest.approx(1.4 * get(s, "B_du")[0])  # saturated fuzzy block


def test_plant_fmu_takes_a_long_step_as_well_as_many_short_ones(fmu_dir, host):
    """One 10 s communication step and 100 of 0.1 s agree to 1e-9 (inputs held)."""
    long = host.instantiate(fmu_path(fmu_dir, "plant"), "long")
    short = host.instantiate(fmu_path(fmu_dir, "plant"), "short")
    for s in (long, short):
        set_(s, u1=0.3, u2=1.0, d1=0.1, d2=-0.2)
    long.doStep(0.0, 10.0)
    for k in range(100):
        short.doStep(0.1 * k, 0.1)
    names = ("x", "y", "theta", "v", "a_v", "omega")
    assert max(abs(a - b) for a, b in zip(get(long, *names), get(short, *names))) < 1e-9


def assert_builder_unimported(fmus, package, names, tmp_path):
    """The FMUs' copy of ``package`` (pythonfmu, pythonfmu3) imports its builder only when asked for:
    importing ``names`` from it loads neither the builder nor argparse; asking for FmuBuilder gives it.
    Every FMU holds the same copy, member for member: the first one's is tried in a fresh process."""
    import subprocess
    import sys

    copies = []
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as z:
            copies.append({m: z.read(m) for m in z.namelist() if m.startswith(f"resources/{package}/")})
    assert copies[0] and all(copy == copies[0] for copy in copies)
    for member, data in copies[0].items():
        (tmp_path / member).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / member).write_bytes(data)
    code = (f"import sys; sys.path.insert(0, sys.argv[1]); import {package}; "
            f"assert {package}.__file__.startswith(sys.argv[1]), {package}.__file__; "
            f"assert '{package}.builder' not in sys.modules, 'builder imported'; "
            f"assert 'argparse' not in sys.modules; from {package} import {names}, FmuBuilder; "
            "print(FmuBuilder.__module__)")
    done = subprocess.run([sys.executable, "-I", "-c", code, str(tmp_path / "resources")], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [f"{package}.builder"]


def test_the_fmus_pythonfmu_leaves_its_builder_unimported(fmu_dir, tmp_path):
    """pythonfmu's package in the FMUs imports its builder (argparse, logging, xml.dom) only when asked for."""
    assert_builder_unimported([fmu_path(fmu_dir, name) for name in NAMES], "pythonfmu", "Fmi2Slave, Real", tmp_path)
