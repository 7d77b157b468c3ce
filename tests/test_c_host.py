"""The FMUs in a host with no Python in the process: a small C host built with the system compiler.

The host (``tests/c_host/fmi2_host.c``) dlopens ``binaries/linux64/<model>.so`` and steps it;
it is not linked against libpython and nothing is preloaded, so the interpreter the FMU runs
on is the one its loader brings (wmr_cosim.components.loader).
"""

import math
import os
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy  # scipy loads a subpackage at its first use, not when pytest collects this file
from fmpy import read_model_description

from closed_forms import eq20, lag_integrator_step
from conftest import get, set_
from wmr_cosim.components import loader
from wmr_cosim.components.build import fmu_path
from wmr_cosim.core import paper_case

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"
EXIT_CHECK_SOURCE = Path(__file__).parent / "c_host" / "exit_check.c"
LATE_CALLS_SOURCE = Path(__file__).parent / "c_host" / "late_calls.c"
MISTAKES_SOURCE = Path(__file__).parent / "c_host" / "mistakes.c"
STATE_SYMBOL = "_ZN12_GLOBAL__N_17pyStateE"  # pythonfmu's (anonymous namespace)::pyState
# Only what a shell needs: no LD_PRELOAD, no LD_LIBRARY_PATH, no PYTHON* variables.
CLEAN_ENV = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}


def compile_host(source, out):
    """Compile the C host ``source`` into ``out`` with the system compiler; skip the test without one."""
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine (set CC or install gcc): the C host cannot be built")
    subprocess.run([cc, "-O1", "-std=c11", "-Wall", "-Werror", f"-I{loader.fmi_headers()}", "-o", str(out),
                    str(source), "-ldl"], check=True, capture_output=True, text=True)
    linked = subprocess.run(["ldd", str(out)], capture_output=True, text=True).stdout
    assert "libpython" not in linked  # the host itself brings no interpreter
    return out


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    return compile_host(HOST_SOURCE, tmp_path_factory.mktemp("c_host") / "fmi2_host")


class Unpacked:
    def __init__(self, fmu, where):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(where)
        self.dir = where
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}


@pytest.fixture
def unpack(fmu_dir, tmp_path):
    def _unpack(name):
        return Unpacked(fmu_path(fmu_dir, name), tmp_path / name)
    return _unpack


def run_host(c_host, fmu, step, steps, outputs, real=None, integer=None, ramps=None, env=CLEAN_ENV, extra=(),
             cwd=None):
    args = [str(c_host), str(fmu.dir), fmu.md.coSimulation.modelIdentifier, fmu.md.guid, repr(step), str(steps)]
    args += list(extra)
    for name, value in (real or {}).items():
        args += ["-r", f"{fmu.vr[name]}={value!r}"]
    for name, value in (integer or {}).items():
        args += ["-i", f"{fmu.vr[name]}={value}"]
    for name, (a, b) in (ramps or {}).items():
        args += ["-t", f"{fmu.vr[name]}={a!r},{b!r}"]
    args += ["-o", ",".join(str(fmu.vr[n]) for n in outputs)]
    done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=120, cwd=cwd)
    return done


def table(done):
    assert done.returncode == 0, done.stderr
    return np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])


def test_plant_in_the_c_host_matches_the_closed_form(c_host, unpack):
    """Inputs held from rest: v, theta from H_p = k_p/(s(1 + T s)) in closed form, x, y by quadrature."""
    plant = unpack("plant")
    u1, u2, k1, k2, T1, T2 = 0.05, 0.02, 1.3, 0.7, 1.5, 0.8
    x0, y0, th0 = 1.0, -2.0, 0.3
    done = run_host(c_host, plant, 0.1, 200, ("x", "y", "theta", "v"),
                    real={"k_p1": k1, "k_p2": k2, "T_sigma1": T1, "T_sigma2": T2, "x0": x0, "y0": y0, "theta0": th0},
                    ramps={"u1": (u1, 0.0), "u2": (u2, 0.0)})
    rows = table(done)

    def v(t):
        return lag_integrator_step(t, k1, u1, T1)

    def theta(t):
        return th0 + lag_integrator_step(t, k2, u2, T2)

    for t, x, y, th, vel in rows[::20]:
        assert vel == pytest.approx(v(t), rel=1e-12, abs=1e-14)
        assert th == pytest.approx(theta(t), rel=1e-12, abs=1e-14)
        # quad's own error is ~1e-13 here; the plant's Gauss-Legendre rule is exact to ~1e-12
        quad = scipy.integrate.quad
        assert x == pytest.approx(x0 + quad(lambda s: v(s) * math.cos(theta(s)), 0, t, epsabs=1e-13)[0], abs=1e-9)
        assert y == pytest.approx(y0 + quad(lambda s: v(s) * math.sin(theta(s)), 0, t, epsabs=1e-13)[0], abs=1e-9)


def test_pifc_in_the_c_host_equals_the_same_fmu_stepped_by_fmpy(c_host, unpack, fmu_dir, host):
    pifc = unpack("pifc")
    steps, h = 300, 0.1
    ramps = {"r": (0.02, 0.0), "y": (0.0, 0.0002)}  # y = 0.0002 t: a plant output that lags the reference
    for mode in (0, 1):
        rows = table(run_host(c_host, pifc, h, steps, ("u", "r_f", "e"), integer={"mode": mode}, ramps=ramps))
        s = host.instantiate(fmu_path(fmu_dir, "pifc"), f"C-1 mode {mode}", integer={"mode": mode})
        expected = []
        for k in range(steps):
            t = k * h
            set_(s, r=0.02, y=0.0002 * t)
            s.doStep(t, h)
            expected.append(get(s, "u", "r_f", "e"))
        np.testing.assert_array_equal(rows[:, 1:], np.array(expected))  # the same code on the same inputs
        assert np.ptp(rows[:, 1]) > 0.01  # a real run: u moves


def test_planner_in_the_c_host_equals_the_same_fmu_stepped_by_fmpy(c_host, unpack, fmu_dir, host):
    planner = unpack("planner")
    steps, h = 200, 0.1
    x0, y0 = paper_case.START
    ramps = {"x": (x0, -0.01), "y": (y0, 0.01)}
    rows = table(run_host(c_host, planner, h, steps, ("x_r", "y_r", "v_r", "theta_r"), ramps=ramps))
    s = host.instantiate(fmu_path(fmu_dir, "planner"), "planner")
    expected = []
    for k in range(steps):
        t = k * h
        set_(s, x=x0 - 0.01 * t, y=y0 + 0.01 * t)
        s.doStep(t, h)
        expected.append(get(s, "x_r", "y_r", "v_r", "theta_r"))
    np.testing.assert_array_equal(rows[:, 1:], np.array(expected))
    # the reference moves at the reference speed V along the field (10)
    travelled = np.hypot(rows[-1, 1] - x0, rows[-1, 2] - y0)
    assert travelled == pytest.approx(paper_case.SPEED * (steps - 1) * h, rel=0.02)


@pytest.mark.parametrize("name, outputs, ramps", [
    ("pifc", ("u", "r_f", "e"), {"r": (0.02, 0.0), "y": (0.0, 0.0001)}),
    ("planner", ("x_r", "y_r", "v_r", "theta_r"), {"x": (paper_case.START[0], -0.002), "y": (paper_case.START[1], 0.002)}),
    ("is_positioning", ("x_m", "y_m", "theta_m"), {"x": (1.0, 0.01), "y": (2.0, -0.01), "v": (0.1, 0.0)}),
])
def test_a_host_that_adds_h_2000_times_gets_the_samples_of_one_that_multiplies(c_host, unpack, name, outputs, ramps):
    """0.1 added 2000 times is 199.99999999999292: every step is taken as h, and the host's last step, the
    7e-12 s left to 200 s, takes no sample and changes nothing."""
    fmu = unpack(name)
    added = table(run_host(c_host, fmu, 0.1, 0, outputs, ramps=ramps, extra=["-a", "200"]))
    multiplied = table(run_host(c_host, fmu, 0.1, 2000, outputs, ramps=ramps))
    assert len(added) == 2001 and 0.0 < 200.0 - added[-2, 0] < 1e-11 and added[-1, 0] == 200.0
    np.testing.assert_array_equal(added[-1, 1:], added[-2, 1:])  # the remainder: nothing changed
    # the inputs are ramps of the host's time, which differs by ulps
    np.testing.assert_allclose(added[:-1, 1:], multiplied[:, 1:], rtol=1e-11, atol=1e-12)
    assert np.ptp(multiplied[:, 1]) > 0  # a real run: the first output moves


def test_disturbance_in_the_c_host_is_eq_20(c_host, unpack):
    d = unpack("disturbance")
    rows = table(run_host(c_host, d, 1.0, 1000, ("d1", "d2")))

    for t_end, d1, d2 in rows:
        t = t_end - 1.0  # sampled at the start of the step, held over it
        assert d1 == pytest.approx(eq20(0.006, t), abs=1e-15)
        assert d2 == pytest.approx(eq20(0.09, t), abs=1e-15)


def test_a_refused_call_in_the_c_host_is_an_error_with_a_message(c_host, unpack):
    plant = unpack("plant")
    done = run_host(c_host, plant, 0.1, 2, ("x",), real={"x": 1.0})
    assert done.returncode == 2
    assert "fmi2SetReal: x is an output: it cannot be set" in done.stderr
    assert "status 3" in done.stderr  # fmi2Error, not fmi2Fatal (4)


def test_without_any_python_the_fmu_says_what_it_needs(c_host, unpack, tmp_path):
    """A loader whose recorded interpreter is gone, in a host with none: a fatal message, no crash."""
    plant = unpack("plant")
    plan = loader.loader_plan()
    if plan.problem:
        pytest.skip(f"no loader can be built here: {plan.problem}")
    gone = loader.LoaderPlan(plan.compiler, str(tmp_path / "gone" / "libpython3.11.so.1.0"), "libpython9.9.so.1.0", None)
    variables = [(v.valueReference, v.name, v.type, v.causality) for v in plant.md.modelVariables]
    work = tmp_path / "work"
    work.mkdir()
    loader.compile_loader("wmr_plant", variables, plant.dir / "binaries" / "linux64" / "wmr_plant.so", gone, work,
                          plant.md.guid)
    done = run_host(c_host, plant, 0.1, 2, ("x",))
    assert done.returncode == 2
    assert "no Python interpreter for this FMU" in done.stderr
    assert "WMR_COSIM_LIBPYTHON" in done.stderr
    # ... and the variable names it: the same FMU runs with WMR_COSIM_LIBPYTHON set
    shared = Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    done = run_host(c_host, plant, 0.1, 2, ("x",), ramps={"u1": (0.0, 0.0), "u2": (0.0, 0.0)},
                    env={**CLEAN_ENV, "WMR_COSIM_LIBPYTHON": str(shared)})
    assert table(done)[-1, 1] == pytest.approx(paper_case.START[0])


def test_at_exit_pythonfmus_state_is_released_once_before_its_library_releases_it_again(unpack, tmp_path):
    """The heap corruption behind the aborts at exit ("corrupted double-linked list", now and then, in
    processes that had made an instance): pythonfmu's library destroys its static std::shared_ptr in
    an exit handler and later assigns nullptr to the destroyed pointer in its destructor function,
    a second release of freed memory (valgrind: an invalid read in finalizePythonInterpreter, 8 bytes
    into a freed block of 128).  The loader releases the state first, from an exit handler of its own:
    the C host looks at the pointer after every exit handler and before the destructor functions."""
    host = compile_host(EXIT_CHECK_SOURCE, tmp_path / "exit_check")
    plant = unpack("plant")
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm (Debian: binutils) to read the symbol table of pythonfmu's library")
    real = plant.dir / "binaries" / "linux64" / "wmr_plant_pythonfmu.so"
    symbols = subprocess.run([nm, "--defined-only", str(real)], capture_output=True, text=True, check=True).stdout
    offsets = [line.split()[0] for line in symbols.splitlines() if line.endswith(f" {STATE_SYMBOL}")]
    assert len(offsets) == 1, f"pythonfmu's library has no {STATE_SYMBOL}: its state is kept otherwise now"
    done = subprocess.run([str(host), str(plant.dir), "wmr_plant", plant.md.guid, f"0x{offsets[0]}"],
                          capture_output=True, text=True, env=CLEAN_ENV, timeout=60)
    assert (done.returncode, done.stdout) == (0, "released\n"), done.stderr



@pytest.mark.parametrize("name", ["plant", "pifc"])
def test_a_host_calling_after_the_interpreter_state_is_released_gets_answers_not_a_crash(unpack, tmp_path, name):
    """fmi2DoStep is an error with a log line; fmi2Terminate and fmi2FreeInstance return without calling into
    Python (pythonfmu would take the GIL of a released interpreter: a segfault)."""
    host = compile_host(LATE_CALLS_SOURCE, tmp_path / "late_calls")
    fmu = unpack(name)
    done = subprocess.run([str(host), str(fmu.dir), f"wmr_{name}", fmu.md.guid], capture_output=True, text=True,
                          env=CLEAN_ENV, timeout=60)
    assert (done.returncode, done.stdout) == (0, "doStep 3 terminate 0 freed\n"), done.stderr
    assert "fmi2DoStep: the Python interpreter this FMU's model runs on has been finalized" in done.stderr


@pytest.mark.parametrize("name", ["plant", "pifc"])
def test_a_careless_host_gets_errors_not_crashes(unpack, tmp_path, name):
    """The loader knows which instances and FMU states it handed out: a freed or made-up one is refused
    without being touched; no resource location is refused before pythonfmu sees it (it aborted)."""
    host = compile_host(MISTAKES_SOURCE, tmp_path / "mistakes")
    fmu = unpack(name)
    done = subprocess.run([str(host), str(fmu.dir), f"wmr_{name}", fmu.md.guid], capture_output=True, text=True,
                          env=CLEAN_ENV, timeout=60)
    assert done.returncode == 0, done.stderr
    said = dict(line.split(" ", 1) if " " in line else (line, "") for line in done.stdout.splitlines())
    assert said == {"instantiate-without-resources": "null", "free-state": "0", "set-freed-state": "3",
                    "free-freed-state": "3", "set-random-bytes": "3", "size-of-random-bytes": "3",
                    "step-after-mistakes": "0", "step-after-free": "3", "terminate-after-free": "3",
                    "freed-twice": "", "step-on-random-bytes": "3", "survived": ""}, done.stdout
    assert "fmi2Instantiate: the host passed no resource location (NULL)" in done.stderr
    assert done.stderr.count("it is not a state this FMU handed out") == 3
    assert "freed already" in done.stderr
