"""The master's two stepping loops, compiled and Python, give the same results to the bit, fail the same
way, and a user without a compiler gets the Python loop; FMUs are unpacked once per user and content."""

import os
import subprocess
import sys

import numpy as np
import pytest

from wmr_cosim.core.errors import SimulationError, UserError
from wmr_cosim.orchestrator import compiled
from wmr_cosim.orchestrator.master import Execution
from wmr_cosim.orchestrator.simulate import simulate_ssp

LOOPS = ("python", "compiled")


def _run(monkeypatch, loop, ssp, **kwargs):
    monkeypatch.setenv("WMR_COSIM_LOOP", loop)
    return simulate_ssp(ssp, **kwargs)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_both_loops_give_the_same_results_to_the_bit(paper_ssp, monkeypatch, algorithm):
    python, native = (_run(monkeypatch, loop, paper_ssp, algorithm=algorithm, stop_time=300) for loop in LOOPS)
    np.testing.assert_array_equal(python.data, native.data)
    assert python.columns == native.columns


def test_the_compiled_loop_is_the_one_used_here(paper_ssp, monkeypatch, fmu_dir):
    monkeypatch.delenv("WMR_COSIM_LOOP", raising=False)
    assert compiled.loop_choice() == "compiled"  # a C compiler is here: the tests would hide the loop otherwise
    seen = []
    original = Execution.advance

    def spy(self, k0, k1):
        seen.append(self.loop_kind)
        return original(self, k0, k1)

    monkeypatch.setattr(Execution, "advance", spy)
    simulate_ssp(paper_ssp, stop_time=10)
    assert set(seen) == {"compiled"}


def test_a_failed_step_is_reported_the_same_by_both_loops(paper_ssp, monkeypatch):
    errors = []
    for loop in LOOPS:
        with pytest.raises(SimulationError) as e:
            _run(monkeypatch, loop, paper_ssp, stop_time=30, overrides=["planner.eps_x=0.05", "planner.eps_y=0.05"])
        errors.append(e.value)
    python, native = errors
    assert str(python) == str(native) and str(native).startswith("planner: fmi2DoStep at t = 14.5 s failed")
    np.testing.assert_array_equal(python.partial.data, native.partial.data)


def test_an_unknown_loop_and_a_compiled_loop_without_a_compiler_are_user_errors(monkeypatch, tmp_path):
    monkeypatch.setenv("WMR_COSIM_LOOP", "fast")
    with pytest.raises(UserError, match=r"WMR_COSIM_LOOP='fast' is not a loop: use 'compiled' or 'python'"):
        compiled.loop_choice()
    # A fresh cache and no compiler: nothing to load.
    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(compiled, "_LOADED", {})
    monkeypatch.setenv("WMR_COSIM_LOOP", "compiled")
    with pytest.raises(UserError, match="WMR_COSIM_LOOP=compiled, but no C compiler"):
        compiled.loop_choice()
    monkeypatch.delenv("WMR_COSIM_LOOP")
    assert compiled.loop_choice() == "python"  # the plain loop, no error


def test_without_a_compiler_a_run_takes_the_python_loop_with_the_same_results(paper_ssp, tmp_path, monkeypatch):
    """A process with an empty cache and no compiler on PATH (a user without gcc)."""
    code = ("import sys, numpy as np; from wmr_cosim.orchestrator.simulate import simulate_ssp; "
            "from wmr_cosim.orchestrator import compiled; r = simulate_ssp(sys.argv[1], stop_time=20); "
            "print(compiled.loop_choice()); np.save(sys.argv[2], r.data)")
    env = {**os.environ, "WMR_COSIM_CACHE": str(tmp_path / "cache"), "CC": "no-such-cc", "PATH": str(tmp_path)}
    env.pop("WMR_COSIM_LOOP", None)
    done = subprocess.run([sys.executable, "-c", code, str(paper_ssp), str(tmp_path / "data.npy")], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["python"]
    reference = _run(monkeypatch, "compiled", paper_ssp, stop_time=20).data  # the compiled loop, here
    np.testing.assert_array_equal(np.load(tmp_path / "data.npy"), reference)


def test_fmus_are_unpacked_once_per_user_and_content_with_their_bytecode(paper_ssp, tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "WMR_COSIM_CACHE": str(cache)}
    code = ("import sys; from wmr_cosim.orchestrator.simulate import simulate_ssp; "
            "simulate_ssp(sys.argv[1], stop_time=1)")
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", code, str(paper_ssp)], env=env, capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 0, done.stderr
        if _ == 0:
            folders = sorted(p for p in (cache / "fmus").iterdir() if p.is_dir() and not p.name.startswith("."))
            inodes = {p: p.stat().st_ino for p in folders}
    assert len(folders) == 4  # one per FMU type of the paper case
    assert sorted(p for p in (cache / "fmus").iterdir() if p.is_dir() and not p.name.startswith(".")) == folders
    assert all(p.with_name(p.name + ".validated").is_file() for p in folders)  # validated once, marked beside
    assert {p: p.stat().st_ino for p in folders} == inodes  # the second process unpacked nothing
    assert all(any(p.rglob("__pycache__/*.pyc")) for p in folders)  # the FMUs' bytecode is kept
    assert not [p for p in (cache / "fmus").iterdir() if p.name.startswith(".part-")]


def test_calls_that_are_not_fmi_2_functions_keep_the_python_loop():
    """The C loop calls with FMI 2.0's signatures: a Python callable in a plan (an FMI 3.0 slave's
    adapter, say) or another C function must not reach it."""
    import ctypes

    from wmr_cosim.orchestrator.algorithms import Inputs, Outputs, Step

    libc = ctypes.CDLL(None)

    def plan(set_real, do_step, get_real):
        return [(Inputs(set_real, None, None, 0, None, (), None), Step(do_step, None, None),
                 Outputs(get_real, None, None, 0, None, None))]

    assert not compiled.compilable(plan(lambda *a: 0, lambda *a: 0, lambda *a: 0))
    assert not compiled.compilable(plan(libc.abs, libc.abs, libc.abs))  # C, but not fmi2SetReal & co.
