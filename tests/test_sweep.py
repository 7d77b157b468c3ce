"""Parameter sweeps: the plan, the reset between runs, the rows, the command line, resuming, the k_p link.

The runs are the paper case cut short, in this process (``scheduler="synchronous"``), where the
worker code runs as in a Dask worker; the process boundary is in tests/test_sweep_dask.py, and
the local cluster of the command line in the Ctrl-C test (a process of its own).
"""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from wmr_cosim.cli import main
from wmr_cosim.core.planner import _PRECOMPUTED, OuterLoop, PlannerParameters
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.sweep import read_sweep_csv, sweep
from wmr_cosim.sweep.metrics import run_metrics, step_indices
from wmr_cosim.sweep.plan import make_plan, parse_monte_carlo
from wmr_cosim.sweep.worker import forget_runners

@pytest.fixture(scope="module", autouse=True)
def _free_instances():
    """The runners this process kept (synchronous sweeps) are freed with the module, not at the interpreter's exit."""
    yield
    forget_runners()


# -- the plan -----------------------------------------------------------------------------------


def _plan(axes=(), draws=(), samples=None, seed=0):
    return make_plan(axes, draws, samples, seed, lambda name, v, option: float(v), lambda name: 2.0)


def test_grids_and_ranges_combine_as_their_outer_product_first_axis_slowest():
    from wmr_cosim.sweep.plan import parse_grid, parse_range

    table = _plan([parse_grid("a.p=1,2"), parse_range("b.q=0:1:3")]).table
    assert list(table.index) == list(range(6))
    assert table.values.tolist() == [[1, 0], [1, 0.5], [1, 1], [2, 0], [2, 0.5], [2, 1]]


def test_monte_carlo_draws_have_the_distribution_asked_for_and_depend_on_the_seed_alone():
    draws = [parse_monte_carlo("a.p=normal:0.1"), parse_monte_carlo("b.q=uniform:0.2")]
    table = _plan(draws=draws, samples=4000, seed=7).table
    p, q = table["a.p"].to_numpy(), table["b.q"].to_numpy()
    assert abs(p.mean() - 2.0) < 4 * 0.2 / math.sqrt(4000) and abs(p.std() / 0.2 - 1.0) < 0.05
    assert q.min() >= 2.0 * 0.8 and q.max() <= 2.0 * 1.2 and abs(q.std() - 0.4 / math.sqrt(3)) < 0.01
    assert abs(np.corrcoef(p, q)[0, 1]) < 0.05  # drawn independently
    assert _plan(draws=draws, samples=4000, seed=7).table.equals(table)
    assert not _plan(draws=draws, samples=4000, seed=8).table.equals(table)


# -- the reset between runs and the rows --------------------------------------------------------


def test_runs_in_one_worker_equal_fresh_runs_to_the_bit_after_failed_and_diverged_ones(paper_ssp):
    """beta = 0.5 is refused at initialization, eps = 0.05 diverges: each a row, and the runs after
    them equal simulate_ssp in a fresh setup."""
    table = sweep(paper_ssp, grid=["pifc_v.beta=0.5,4", "planner.eps_x=0.05,0.2"], stop_time=20.0,
                  overrides=["planner.eps_y=0.05"], scheduler="synchronous", full_results=True)
    assert table["status"].tolist() == ["failed", "failed", "diverged", "ok"]
    assert "beta" in table.at[0, "reason"] and "diverged" in table.at[2, "reason"]
    assert table.at[2, "end_time"] < 20.0 and table.at[3, "end_time"] == 20.0
    fresh = simulate_ssp(paper_ssp, stop_time=20.0, overrides=["planner.eps_y=0.05", "planner.eps_x=0.2"])
    np.testing.assert_array_equal(table.at[3, "result"].data, fresh.data)
    again = sweep(paper_ssp, grid=["planner.eps_x=0.2"], stop_time=20.0, overrides=["planner.eps_y=0.05"],
                  scheduler="synchronous")
    assert again.iloc[0].drop("planner.eps_x").equals(table.iloc[3].drop(["planner.eps_x", "pifc_v.beta", "result"]))


def test_fmi3_instances_are_reset_as_exactly(fmu3_dir):
    """The FMI 3.0 set (fmi3Get/SetFMUState): a run after a refused one equals a fresh run to the bit."""
    ssp = fmu3_dir / "paper_case.ssp"
    table = sweep(ssp, grid=["pifc_v.beta=0.5,4"], stop_time=5.0, scheduler="synchronous", full_results=True)
    assert table["status"].tolist() == ["failed", "ok"] and "beta" in table.at[0, "reason"]
    fresh = simulate_ssp(ssp, stop_time=5.0, overrides=["pifc_v.beta=4"])
    np.testing.assert_array_equal(table.at[1, "result"].data, fresh.data)


def test_the_metrics_of_the_paper_case_are_those_of_its_summary(runs):
    result = runs[("gauss-seidel", False)]
    metrics = run_metrics(result)
    assert metrics["final_distance_to_goal"] < 0.01 and 0.1 < metrics["max_tracking_error"] < 0.12
    u = result.signal("pifc_v.u")
    assert metrics["effort_v"] == pytest.approx(sum(abs(b - a) for a, b in zip(u[:-1], u[1:])), rel=1e-12)
    assert metrics["overshoot_v_pct"] >= 0.0 and 0.0 < metrics["settling_v_s"] < 1200.0


def test_step_indices_of_a_second_order_response_are_its_closed_forms():
    """y = 1 - exp(-zeta w t)(cos(w_d t) + zeta/sqrt(1-zeta^2) sin(w_d t)): overshoot exp(-pi zeta/sqrt(1-zeta^2))."""
    zeta, w = 0.3, 2.0
    wd = w * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, 40.0, 400001)
    y = 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    overshoot, settling = step_indices(t, np.ones_like(t), y)
    assert overshoot == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-6)
    envelope = np.exp(-zeta * w * t) / math.sqrt(1 - zeta**2)
    assert settling <= t[np.flatnonzero(envelope > 0.02)[-1] + 1] + 1e-9  # inside the envelope's band
    assert np.abs(y[t >= settling] - 1).max() <= 0.02 and np.abs(y[t >= settling - 1e-3] - 1).max() > 0.02
    assert all(map(math.isnan, step_indices(t, np.zeros_like(t), np.zeros_like(t))))  # no step: nothing to say


def test_the_planner_keeps_its_reference_for_unchanged_path_parameters_bit_for_bit():
    _PRECOMPUTED.clear()

    def samples(**changes):
        loop = OuterLoop(PlannerParameters(**changes))
        loop.precompute()
        return loop._xs.tobytes() + loop._ys.tobytes(), loop.reference.at_goal

    first = samples()
    assert len(_PRECOMPUTED) == 1
    assert samples(eps_x=0.1) == first and len(_PRECOMPUTED) == 1  # eps is not a path parameter: kept
    _PRECOMPUTED.clear()
    assert samples(eps_x=0.1) == first  # computed anew: the same bits
    assert samples(speed=0.03) != first and len(_PRECOMPUTED) == 2


# -- the command line -----------------------------------------------------------------------------


@pytest.mark.parametrize("args, message", [
    (["--grid", "pifc_v.bta=3,4"], "--grid pifc_v.bta: pifc_v has no parameter 'bta' (did you mean 'beta'?)"),
    (["--range", "pifc_v.beta=3:5"], "--range pifc_v.beta=3:5: expected element.parameter=start:stop:count"),
    (["--monte-carlo", "plant.k_p1=normal:0.1"], "--monte-carlo needs --samples N"),
    (["--monte-carlo", "plant.k_p1=gauss:0.1", "--samples", "3"], "normal:rel_sd"),
    (["--grid", "planner.h=0.2"], "the sampling period cannot be swept"),
    (["--grid", "pifc_v.mode=0.5"], "bad value '0.5' for mode"),
    ([], "nothing to sweep"),
    (["--grid", "pifc_v.beta=4", "--workers", "0"], "--workers 0: must be a whole number >= 1"),
])
def test_bad_input_is_one_line_and_exit_2(paper_ssp, tmp_path, capsys, args, message):
    status = main(["sweep", str(paper_ssp), "--out", str(tmp_path / "out"), "--stop-time", "1", *args])
    err = capsys.readouterr().err
    assert status == 2 and len(err.strip().splitlines()) == 1 and message in err, err


def test_resume_refuses_another_plan(paper_ssp, tmp_path, capsys):
    out = str(tmp_path / "out")
    common = ["sweep", str(paper_ssp), "--out", out, "--stop-time", "1", "--scheduler", "synchronous", "--quiet",
              "--no-plots"]
    assert main([*common, "--grid", "pifc_v.beta=3,4"]) == 0
    assert main([*common, "--grid", "pifc_v.beta=3,5", "--resume"]) == 2
    assert "holds another sweep (grid differ)" in capsys.readouterr().err


def test_a_sweep_that_draws_imports_matplotlib_before_its_runs_and_one_that_does_not_never(paper_ssp, tmp_path):
    """A broken install stops a sweep before its runs, not after them; --no-plots spares the import (0.3 s).
    In a fresh process, each sweep stopped as its runs would start."""
    code = f"""
import sys
from wmr_cosim.cli import main
from wmr_cosim.sweep import runner
class Started(Exception):
    pass
def run(self, *args, **kwargs):
    print("matplotlib" in sys.modules)
    raise Started
runner._Executor.run = run
common = ["sweep", {str(paper_ssp)!r}, "--grid", "plant.k_p1=1,1.1", "--scheduler", "synchronous", "--quiet"]
for out, more in (("a", ["--no-plots"]), ("b", [])):
    try:
        main([*common, "--out", {str(tmp_path)!r} + "/" + out, *more])
    except Started:
        pass
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["False", "True"], done.stderr


def _all_exit(psutil, processes, timeout):
    """Whether every process has exited within ``timeout`` s. An exited process whose parent is gone
    waits as a zombie (it runs nothing and holds nothing) until the machine's init collects it: that
    is init's timing (here up to a second later), not the sweep's, so a zombie counts as exited."""
    deadline = time.monotonic() + timeout
    while True:
        running = []
        for p in processes:
            try:
                if p.status() != psutil.STATUS_ZOMBIE:
                    running.append(p)
            except psutil.NoSuchProcess:
                pass
        if not running or time.monotonic() > deadline:
            return not running
        time.sleep(0.02)


def test_ctrl_c_keeps_the_finished_rows_leaves_no_worker_and_resume_finishes_the_same_table(paper_ssp, tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "out"
    args = ["sweep", str(paper_ssp), "--out", str(out), "--range", "plant.k_p1=0.5:1.5:40", "--stop-time", "1",
            "--no-plots", "--quiet"]
    process = subprocess.Popen([sys.executable, "-m", "wmr_cosim", *args, "--workers", "1", "--batch", "1"],
                               start_new_session=True,
                               stderr=subprocess.PIPE, text=True)
    csv = out / "sweep.csv"
    # the table it must come to, made while its cluster starts (2 s before the first row; this 0.5 s)
    fresh = sweep(paper_ssp, ranges=["plant.k_p1=0.5:1.5:40"], stop_time=1.0, scheduler="synchronous")
    deadline = time.monotonic() + 60
    while not (csv.is_file() and csv.read_text().count("\n") > 3) and time.monotonic() < deadline:  # 3 rows
        time.sleep(0.05)
    children = psutil.Process(process.pid).children(recursive=True)
    assert children  # the worker process, at least
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    status = process.wait(60)
    err = process.stderr.read()
    assert status == 130, err
    assert "interrupted (SIGINT)" in err and "--resume runs the others" in err and "Traceback" not in err, err
    assert _all_exit(psutil, children, timeout=10)
    kept = read_sweep_csv(csv)
    assert 3 <= len(kept) < 40 and list(kept.index) == sorted(kept.index)
    assert main([*args, "--resume", "--scheduler", "synchronous"]) == 0
    whole = read_sweep_csv(csv)
    assert len(whole) == 40
    assert whole.loc[kept.index].equals(kept)
    assert whole.equals(fresh)


# -- the figures and the link to the sensitivity models -----------------------------------------


def test_the_figures_draw_the_table(paper_ssp, tmp_path):
    from wmr_cosim.sweep.plots import metric_figure

    table = sweep(paper_ssp, out=tmp_path, grid=["plant.k_p1=0.8,1.2"], ranges=["plant.T_sigma1=0.9:1.1:2"],
                  stop_time=1.0, scheduler="synchronous", worst=1)
    for name in ("sweep.csv", "sweep.json", "sweep_metrics.png", "sweep_worst.png"):
        assert (tmp_path / name).is_file(), name
    assert (tmp_path / "sweep_metrics.png").read_bytes()[:4] == b"\x89PNG"
    fig = metric_figure(table, ["plant.k_p1", "plant.T_sigma1"])
    line = fig.axes[0].lines[0]  # T_sigma1 = 0.9: the runs 0 and 2
    np.testing.assert_array_equal(line.get_xdata(), [0.8, 1.2])
    np.testing.assert_array_equal(line.get_ydata(), table.loc[[0, 2], "final_distance_to_goal"])


def test_a_sweep_over_small_kp_changes_follows_the_sensitivity_model(fmu_dir, tmp_path):
    """sigma delta k_p against the swept change of v: the second-order term is removed by the centred
    difference; what remains is the sampling (the digital PI at h = 0.1 s against the continuous PI of (24))."""
    from wmr_cosim.sweep.theory import kp_sensitivity, plot_kp_sensitivity

    data = kp_sensitivity(tmp_path, fmu_dir, deltas=(-0.04, -0.02, 0.02, 0.04))
    peak = np.max(np.abs(data.sigma))
    assert peak > 0.5  # a real change to predict: +1 % of k_p moves v by more than 0.5 % of its step
    errors = data.relative_errors()
    assert np.all(errors < 0.10), errors
    assert errors[1] < errors[0] and errors[2] < errors[3]  # the second-order term grows with |delta|
    centred = data.centred_sensitivity()
    for estimate in centred.values():
        assert np.max(np.abs(estimate - data.sigma)) / peak < 0.08
    assert np.max(np.abs(centred[0.02] - centred[0.04])) / peak < 0.01  # second order gone: the same estimate
    fig = plot_kp_sensitivity(data, tmp_path / "kp_sensitivity.png")
    assert (tmp_path / "kp_sensitivity.png").is_file() and len(fig.axes) == 2


def test_the_progress_bar_covers_the_whole_sweep(capsys):
    from wmr_cosim.cli.sweep import _progress_bar

    update, close = _progress_bar(True)
    update(2, 5)  # two runs kept from an earlier sweep
    update(5, 5)
    close()
    err = capsys.readouterr().err
    assert "sweep" in err and "5/5" in err and "run" in err
    assert _progress_bar(False)[0] is None
