"""The FMI 3.0 FMUs in a host with no Python in the process: a small C host built with the system compiler.

The host (``tests/c_host/fmi3_host.c``) dlopens ``binaries/x86_64-linux/<model>.so`` (the FMI 3.0
loader, wmr_cosim.components.loader) and steps it; it is not linked against libpython and
nothing is preloaded.  Its numbers are checked against closed forms, against the FMI 2.0 FMU in
the FMI 2.0 C host (the same core through the other FMI version), and against themselves after
an FMU state was serialized, deserialized and set.
"""

import math
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from closed_forms import eq20, lag_integrator_step
from test_c_host import CLEAN_ENV, Unpacked, c_host, compile_host, run_host, table  # noqa: F401 (c_host is a fixture)
from wmr_cosim.components import loader
from wmr_cosim.components.build import fmu_path
from wmr_cosim.core import paper_case

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi3_host.c"


@pytest.fixture(scope="module")
def c_host3(tmp_path_factory):
    return compile_host(HOST_SOURCE, tmp_path_factory.mktemp("c_host3") / "fmi3_host")


@pytest.fixture
def unpack3(fmu3_dir, tmp_path):
    def _unpack(name):
        return Unpacked(fmu_path(fmu3_dir, name), tmp_path / f"{name}3")
    return _unpack


def run3(host, fmu, step, steps, outputs, *, start=None, save_at=None, **kwargs):
    """run_host of the FMI 3.0 host, with its options -T (start time) and -S (state round trip)."""
    extra = (["-T", repr(start)] if start is not None else []) + (["-S", str(save_at)] if save_at is not None else [])
    return run_host(host, fmu, step, steps, outputs, extra=extra, **kwargs)


def test_plant_matches_the_closed_form(c_host3, unpack3):
    plant = unpack3("plant")
    u1, u2, k1, T1 = 0.05, 0.02, 1.3, 1.5
    rows = table(run3(c_host3, plant, 0.1, 100, ("v", "theta"), real={"k_p1": k1, "T_sigma1": T1, "theta0": 0.3},
                      ramps={"u1": (u1, 0.0), "u2": (u2, 0.0)}))
    assert len(rows) == 101 and list(rows[0]) == [0.0, 0.0, 0.3]  # after initialization, then after each step
    for t, v, theta in rows[::10]:
        assert v == pytest.approx(lag_integrator_step(t, k1, u1, T1), rel=1e-12, abs=1e-14)
        assert theta == pytest.approx(0.3 + lag_integrator_step(t, paper_case.K_P, u2, paper_case.T_SIGMA),
                                      rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("name, outputs, ramps", [
    ("pifc", ("u", "r_f", "e"), {"r": (0.02, 0.0), "y": (0.0, 0.0002)}),
    ("planner", ("x_r", "y_r", "v_r", "theta_r"), {"x": (paper_case.START[0], -0.01), "y": (paper_case.START[1], 0.01)}),
])
def test_sampled_components_equal_the_fmi2_fmus_in_the_fmi2_host(c_host3, c_host, unpack3, fmu_dir, tmp_path,  # noqa: F811
                                                               name, outputs, ramps):
    three = table(run3(c_host3, unpack3(name), 0.1, 150, outputs, ramps=ramps))[1:]  # the FMI 2.0 host prints no row 0
    two = table(run_host(c_host, Unpacked(fmu_path(fmu_dir, name), tmp_path / f"{name}2"), 0.1, 150, outputs,
                         ramps=ramps))
    np.testing.assert_array_equal(three, two)
    assert np.ptp(three[:, 1]) > 0  # a real run


def test_the_start_time_reaches_the_fmu(c_host3, unpack3):
    """Started at t = 500 s, the disturbance (20) shows d(500) = -delta at once (d(0) would be 0),
    and d(t) after each step from t."""
    rows = table(run3(c_host3, unpack3("disturbance"), 10.0, 40, ("d1", "d2"), start=500.0))
    assert list(rows[0]) == [500.0, -0.006, -0.09]
    for t_end, d1, d2 in rows[1:]:
        assert d1 == pytest.approx(eq20(0.006, t_end - 10.0), abs=1e-15)
        assert d2 == pytest.approx(eq20(0.09, t_end - 10.0), abs=1e-15)
    assert {round(d, 12) for d in rows[:, 2]} == {-0.09, 0.0, 0.09}  # it passed the switches at 550 and 770 s


@pytest.mark.parametrize("name, outputs, ramps", [
    ("plant", ("x", "y", "theta", "v"), {"u1": (0.05, 0.0), "u2": (0.02, 0.0)}),
    ("pifc", ("u", "r_f", "e"), {"r": (0.02, 0.0), "y": (0.0, 0.0002)}),
])
def test_fmu_state_round_trip_in_the_c_host_is_exact(c_host3, unpack3, name, outputs, ramps):
    done = run3(c_host3, unpack3(name), 0.1, 60, outputs, ramps=ramps, save_at=25)
    assert done.returncode == 0, done.stderr
    first, again = done.stdout.split("restored")
    rows = [line for line in first.split() if line]
    assert again.split() == rows[1 + 25:]  # row 0 is the initial one


def test_a_refused_call_is_an_error_with_a_message(c_host3, unpack3):
    pifc = unpack3("pifc")
    done = run3(c_host3, pifc, 0.1, 2, ("u",), real={"u": 1.0})
    assert done.returncode == 2
    assert "fmi3SetFloat64: u is an output: it cannot be set" in done.stderr
    assert "status 3" in done.stderr  # fmi3Error, not fmi3Fatal (4)
    done = run3(c_host3, pifc, 0.15, 2, ("u",))
    assert done.returncode == 2 and "not a whole multiple of the sampling period" in done.stderr
    assert "status 3" in done.stderr


def test_another_instantiation_token_is_refused_before_any_python(c_host3, unpack3):
    plant = unpack3("plant")
    own, plant.md.guid = plant.md.guid, "00000000-1111-2222-3333-444444444444"
    done = run3(c_host3, plant, 0.1, 2, ("x",))
    assert done.returncode == 2 and "fmi3InstantiateCoSimulation failed" in done.stderr
    assert own in done.stderr and plant.md.guid in done.stderr and "Python" not in done.stderr


def test_without_any_python_the_fmu_says_what_it_needs(c_host3, unpack3, tmp_path):
    plant = unpack3("plant")
    plan = loader.loader_plan(3)
    if plan.problem:
        pytest.skip(f"no loader can be built here: {plan.problem}")
    gone = loader.LoaderPlan(plan.compiler, str(tmp_path / "gone" / "libpython3.11.so.1.0"), "libpython9.9.so.1.0",
                             None, 3)
    table_types = {"Float64": "Real", "Int32": "Integer"}
    variables = [(v.valueReference, v.name, table_types[v.type], v.causality) for v in plant.md.modelVariables]
    work = tmp_path / "work"
    work.mkdir()
    loader.compile_loader("wmr_plant", variables, plant.dir / "binaries" / "x86_64-linux" / "wmr_plant.so", gone,
                          work, plant.md.guid)
    done = run3(c_host3, plant, 0.1, 2, ("x",))
    assert done.returncode == 2 and "no Python interpreter for this FMU" in done.stderr
    shared = Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    done = run3(c_host3, plant, 0.1, 2, ("x",), ramps={"u1": (0.0, 0.0), "u2": (0.0, 0.0)},
                env={**CLEAN_ENV, "WMR_COSIM_LIBPYTHON": str(shared)})
    assert table(done)[-1, 1] == pytest.approx(paper_case.START[0])
    assert math.isfinite(table(done)[-1, 1])


def test_a_careless_fmi3_host_gets_errors_not_crashes(unpack3, tmp_path):
    """fmi3FreeInstance twice, a step after it, a freed or made-up state: refused, untouched (they crashed)."""
    import subprocess

    host = compile_host(Path(__file__).parent / "c_host" / "mistakes3.c", tmp_path / "mistakes3")
    pifc = unpack3("pifc")
    done = subprocess.run([str(host), str(pifc.dir), "wmr_pifc", pifc.md.guid], capture_output=True, text=True,
                          env=CLEAN_ENV, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["instantiate-without-resources null", "free-state 0", "set-freed-state 3",
                                        "set-random-bytes 3", "step-after-free 3", "freed-twice", "survived"]
    assert "fmi3InstantiateCoSimulation: the host passed no resource location (NULL)" in done.stderr
