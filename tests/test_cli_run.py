"""``wmr-cosim run`` as a user runs it: files, exit status, messages.

A real subprocess where the process is what is tested (the quick start from scratch, the exit
status of a failed run and of a user error, a terminal); the rest calls the command line
in-process (:func:`wmr_cosim.cli.main`), which is the same code without the interpreter's start.
"""

import fcntl
import json
import os
import struct
import subprocess
import sys
import termios

import numpy as np
import pytest
from matplotlib.image import imread
from published import PAPER_CASE, RESULTS_HEADER

from wmr_cosim.cli import main
from wmr_cosim.orchestrator.algorithms import ALGORITHMS
from wmr_cosim.orchestrator.results import read_results_csv

FIGURES = ["fig7_vector_field.png", "fig8_trajectory.png", "fig9_u1.png", "fig10_u2.png"]


def wmr(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "wmr_cosim", *map(str, args)], capture_output=True, text=True,
                          **kwargs)


def wmr_here(capsys, *args):
    """The command line in-process: ``(status, stdout, stderr)``, argparse's exits included."""
    try:
        status = main([str(a) for a in args])
    except SystemExit as e:
        status = e.code
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The paper case from scratch, as the README's quick start runs it."""
    out = tmp_path_factory.mktemp("run")
    r = wmr("run", "--out", out)
    return out, r


def test_paper_case_from_scratch(paper_run):
    out, r = paper_run
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # no progress bar when stderr is not a terminal, no warnings
    for name in ["results.csv", "summary.json", "fmus/paper_case.ssp", "fmus/intelligent_space.ssp", "fmus/wmr_pifc.fmu"] + FIGURES:
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    for key, (published, half_digit) in PAPER_CASE.items():
        assert abs(summary[key] - published) <= half_digit, key
    assert f"final distance to goal {summary['final_distance_to_goal']:.4f} m" in r.stdout
    with open(out / "results.csv", encoding="utf-8", newline="") as f:
        assert f.readline() == RESULTS_HEADER
    times, columns, data = read_results_csv(out / "results.csv")
    assert times[0] == 0.0 and times[-1] == 1200.0 and len(times) == 12001
    assert columns[:2] == ["planner.x_r", "planner.y_r"]


def test_figures_are_images(paper_run):
    """The command writes the four figures at their size; what they draw: tests/test_figures.py."""
    out, _ = paper_run
    sizes = {"fig7_vector_field.png": (768, 768), "fig8_trajectory.png": (768, 768),  # 6.4 x 6.4 in at 120 dpi
             "fig9_u1.png": (432, 864), "fig10_u2.png": (432, 864)}  # 7.2 x 3.6 in
    for name in FIGURES:
        image = imread(out / name)
        assert image.shape == (*sizes[name], 4), name


def test_second_run_reuses_the_build(paper_run, capsys):
    out, _ = paper_run
    status, stdout, stderr = wmr_here(capsys, "run", "--out", out, "--stop-time", 10, "--no-plots")
    assert status == 0, stderr
    assert "built" not in stdout
    assert "100 steps of 0.1 s" in stdout


def test_in_process_gives_the_cosimulation_results(paper_run, tmp_path, capsys):
    out, _ = paper_run
    ssp = out / "fmus" / "paper_case.ssp"
    for folder, extra in (("cosim", []), ("in_process", ["--in-process"])):
        status, stdout, stderr = wmr_here(capsys, "run", ssp, "--out", tmp_path / folder, "--stop-time", 300,
                                          "--no-plots", "--quiet", *extra)
        assert status == 0 and stdout == "", stderr
    _, columns_a, a = read_results_csv(tmp_path / "cosim" / "results.csv")
    _, columns_b, b = read_results_csv(tmp_path / "in_process" / "results.csv")
    assert columns_a == columns_b and a.shape == (3001, len(columns_a))
    assert np.abs(a - b).max() <= 1e-9
    assert json.loads((tmp_path / "in_process" / "summary.json").read_text())["in_process"] is True


def test_a_diverging_run_exits_3_with_one_line_and_no_result(paper_run, tmp_path):
    out, _ = paper_run
    r = wmr("run", out / "fmus" / "paper_case.ssp", "--out", tmp_path, "--set", "planner.eps_x=0.05",
            "--set", "planner.eps_y=0.05")
    assert r.returncode == 3
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0].startswith("wmr-cosim run: simulation failed: planner: fmi2DoStep at t = 14.5 s failed: ")
    assert "exceeds max_tracking_error = 5 m" in lines[0]
    assert not (tmp_path / "results.csv").exists() and not (tmp_path / "summary.json").exists()
    failure = json.loads((tmp_path / "failure.json").read_text())
    assert failure["status"] == "failed" and failure["last_time"] == pytest.approx(14.6)


def test_the_algorithms_offered_are_those_of_the_table(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["run", "--out", str(tmp_path), "--algorithm", "euler"])
    assert f"(choose from {', '.join(repr(name) for name in ALGORITHMS)})" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["run", "missing.ssp", "--out", "{tmp}"], "missing.ssp"),
    (["run", "--out", "{tmp}", "--bogus"], "unrecognized arguments: --bogus"),
    (["run", "--out", "{tmp}", "--step", "abc"], "'abc' is not a finite number"),
    (["run", "--out", "{tmp}", "--algorithm", "euler"], "invalid choice: 'euler'"),
    (["run", "{ssp}", "--out", "{tmp}", "--set", "planner.speed=-1"], "speed = -1 is not allowed: it must be > 0"),
    (["run", "{ssp}", "--out", "{tmp}", "--set", "planner.x_goal=10", "--set", "planner.y_goal=1"],
     "planner: x_goal, y_goal = (10, 1) is not allowed: it is on the start (10, 1)"),
    (["run", "{ssp}", "--out", "{tmp}", "--set", "pifc_v.beta=1e308"],
     "pifc_v: beta = 1e+308, T_sigma = 1, k_p = 1, h = 0.1, B_e = 0.3 are not allowed together"),
    (["run", "{ssp}", "--out", "{tmp}", "--order", "plant,planner"], "must name every element once"),
    (["run", "{ssp}", "--out", "{tmp}", "--step", "0.2"], "step size 0.2 s differs from planner.h = 0.1 s"),
])
def test_user_errors_exit_2_with_one_line(paper_run, tmp_path, args, message, capsys, monkeypatch):
    out, _ = paper_run
    args = [a.format(tmp=tmp_path / "o", ssp=out / "fmus" / "paper_case.ssp") for a in args]
    monkeypatch.chdir(tmp_path)
    status, _, stderr = wmr_here(capsys, *args)
    assert status == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / "o" / "results.csv").exists()


def test_a_user_error_is_the_exit_status_of_the_process(tmp_path):
    r = wmr("run", "missing.ssp", "--out", tmp_path / "o", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing.ssp" in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert r.stdout == "" and not (tmp_path / "o" / "results.csv").exists()


def test_a_bad_ssp_is_refused_before_the_figures_library_is_imported(tmp_path):
    """A refusal comes in a tenth of a second, not after matplotlib's import (0.3 s): a run that draws
    imports it once its system is checked."""
    code = ("import sys\n"
            "from wmr_cosim.cli import main\n"
            "status = main(sys.argv[1:])\n"
            "print(status, 'matplotlib' in sys.modules)\n")
    refused = subprocess.run([sys.executable, "-c", code, "run", "missing.ssp", "--out", str(tmp_path / "o")],
                             capture_output=True, text=True, cwd=tmp_path)
    assert refused.stdout.split() == ["2", "False"], refused.stderr
    assert "missing.ssp: no such file or folder" in refused.stderr


@pytest.mark.parametrize("command", ["build", "run", "tune", "design", "sensitivity"])
def test_every_subcommand_has_help(command, capsys):
    status, stdout, _ = wmr_here(capsys, command, "--help")
    assert status == 0 and "usage: wmr-cosim " + command in stdout


def test_progress_bar_on_a_terminal(paper_run, tmp_path):
    """stderr a terminal: a progress bar (with --quiet nothing at all: the test below)."""
    out, _ = paper_run
    ssp = out / "fmus" / "paper_case.ssp"
    controller, terminal = os.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))  # a terminal has a size
    try:
        r = subprocess.run([sys.executable, "-m", "wmr_cosim", "run", str(ssp), "--out", str(tmp_path),
                            "--no-plots", "--stop-time", "600"], stdout=subprocess.PIPE, stderr=terminal)
        os.close(terminal)
        shown = b""
        while True:
            try:
                chunk = os.read(controller, 65536)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
    finally:
        os.close(controller)
    assert r.returncode == 0
    assert b"co-simulation" in shown and b"step" in shown

def test_quiet_prints_nothing_at_all(paper_run, tmp_path, capsys):
    out, _ = paper_run
    assert wmr_here(capsys, "run", out / "fmus" / "paper_case.ssp", "--out", tmp_path, "--no-plots",
                    "--stop-time", 10, "--quiet") == (0, "", "")
