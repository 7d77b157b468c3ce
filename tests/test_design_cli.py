"""The tune, design and sensitivity subcommands: output, files, exit status 0 / 2, one-line errors."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAPER_TUNE = ["tune", "--beta", "4", "--t-sigma", "1", "--k-p", "1", "--h", "0.1", "--b-e", "0.3"]


def run(capsys, argv):
    """Run the command line in-process: ``(status, stdout, stderr)``, argparse exits included."""
    try:
        status = main(argv)
    except SystemExit as e:
        status = e.code
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status, out, err, *fragments):
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0]


def test_tune_table_has_the_paper_numbers_with_more_digits(capsys):
    status, out, err = run(capsys, PAPER_TUNE)
    assert status == 0 and err == ""
    for fragment in ("0.125", "0.49375", "0.0125", "0.0253165", "0.00759494", "0.00375", "s", "PB"):
        assert fragment in out


def test_tune_json_is_one_object_with_the_keys(capsys):
    status, out, _ = run(capsys, PAPER_TUNE + ["--json"])
    assert status == 0
    data = json.loads(out)
    assert {"k_c", "T_c", "K_P", "K_I", "lambda", "B_de", "B_du"} <= set(data)
    assert data["K_P"] == pytest.approx(0.49375)
    assert data["lambda"] == pytest.approx(0.2 / 7.9)
    assert data["singletons"]["PB"] == pytest.approx(1.4 * 0.00375)


@pytest.mark.parametrize("change, fragments", [
    (["--beta", "25"], ["beta = 25", "Fig. 5 diagrams stop at beta = 20"]),
    (["--beta", "20"], ["beta = 20", "1 < beta < 20"]),
    (["--beta", "1"], ["beta = 1", "needs beta > 1"]),
    (["--h", "8"], ["h = 8 s", "< 2 T_c = 8 s"]),
    (["--t-sigma", "0"], ["T_sigma = 0", "> 0"]),
    (["--k-p", "-2"], ["k_p = -2", "> 0"]),
    (["--h", "-0.1"], ["h = -0.1", "> 0"]),
    (["--b-e", "0"], ["B_e = 0", "> 0"]),
    (["--m", "1.3"], ["m, n, p = 1.3, 1.2, 1.4"]),
    (["--beta", "four"], ["--beta", "'four' is not a finite number"]),
])
def test_tune_refuses_bad_values_on_one_line(capsys, change, fragments):
    argv = list(PAPER_TUNE)
    if change[0] in argv:
        argv[argv.index(change[0]) + 1] = change[1]
    else:
        argv += change
    assert_one_line_error(*run(capsys, argv), *fragments)


def finished(process, timeout=60):
    out, err = process.communicate(timeout=timeout)
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


def test_tune_as_a_real_process():
    # the two processes side by side (tune imports neither python-control nor matplotlib)
    started = [subprocess.Popen([sys.executable, "-m", "wmr_cosim", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
               for argv in (PAPER_TUNE + ["--json"], PAPER_TUNE[:1] + ["--beta", "25"] + PAPER_TUNE[3:])]
    done, bad = (finished(p) for p in started)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["B_de"] == pytest.approx(0.3 * 0.2 / 7.9)
    assert bad.returncode == 2
    assert bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1
    assert "beta = 25 is not allowed" in bad.stderr


def test_design_writes_the_csv_and_the_png(capsys, tmp_path):
    status, out, err = run(capsys, ["design", "--out", str(tmp_path / "d"), "--points", "6", "--beta-min", "2",
                                    "--beta-max", "8"])
    assert status == 0, err
    assert "at beta = 4: overshoot 43.41 %" in out and "phase margin 36.87 deg" in out
    with open(tmp_path / "d" / "design.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["beta", "overshoot_pct", "settling_time", "first_settling_time", "phase_margin_deg"]
    assert len(rows) == 7 and float(rows[1][0]) == pytest.approx(2.0) and float(rows[-1][0]) == pytest.approx(8.0)
    assert (tmp_path / "d" / "design.png").read_bytes()[:4] == b"\x89PNG"


def test_design_with_filter_16_starts_above_2_618(capsys, tmp_path):
    status, out, _ = run(capsys, ["design", "--out", str(tmp_path), "--filter", "16", "--points", "3"])
    assert status == 0
    assert "starts at beta = 2.65" in out
    with open(tmp_path / "design.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert float(rows[1][0]) == pytest.approx(2.65) and float(rows[1][1]) == 0.0
    status, out, err = run(capsys, ["design", "--out", str(tmp_path), "--filter", "16", "--beta-min", "1.05"])
    assert_one_line_error(status, out, err, "beta_min = 1.05", "reference filter (16)", "2.618")


@pytest.mark.parametrize("args, fragments", [
    (["--beta-max", "25"], ["beta_max = 25", "stop at beta = 20"]),
    (["--band", "0"], ["band = 0"]),
    (["--points", "1"], ["points = 1"]),
])
def test_design_refuses_bad_values(capsys, tmp_path, args, fragments):
    status, out, err = run(capsys, ["design", "--out", str(tmp_path), *args])
    assert_one_line_error(status, out, err, *fragments)


def test_output_folder_that_is_a_file_is_refused(capsys, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    status, out, err = run(capsys, ["design", "--out", str(target), "--points", "2", "--beta-min", "3", "--beta-max", "4"])
    assert_one_line_error(status, out, err, "exists and is not a folder")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs a folder where no file can be created")
def test_output_folder_that_cannot_hold_files_is_refused(capsys):
    status, out, err = run(capsys, ["sensitivity", "--param", "k_p", "--input", "reference", "--points", "5",
                                    "--out", "/proc"])
    assert_one_line_error(status, out, err, "--out /proc: cannot write")


def test_sensitivity_with_a_prediction(capsys, tmp_path):
    status, out, err = run(capsys, ["sensitivity", "--param", "k_p", "--input", "reference", "--delta", "0.2",
                                    "--points", "401", "--out", str(tmp_path)])
    assert status == 0, err
    assert "max |y_predicted - y_perturbed| = 0.036" in out
    with open(tmp_path / "sensitivity.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", "y", "sigma", "lambda_1", "lambda_2", "lambda_3", "y_predicted", "y_perturbed"]
    assert len(rows) == 402 and float(rows[-1][0]) == pytest.approx(40.0)
    assert (tmp_path / "sensitivity.png").exists()


def test_sensitivity_refuses_bad_values(capsys, tmp_path):
    status, out, err = run(capsys, ["sensitivity", "--param", "T_sigma", "--input", "disturbance",
                                    "--beta", "30", "--out", str(tmp_path)])
    assert_one_line_error(status, out, err, "beta = 30")
    status, out, err = run(capsys, ["sensitivity", "--param", "T_sigma", "--input", "disturbance",
                                    "--stop-time", "-1", "--out", str(tmp_path)])
    assert_one_line_error(status, out, err, "stop_time = -1")
    status, out, err = run(capsys, ["sensitivity", "--param", "h", "--input", "reference", "--out", str(tmp_path)])
    assert_one_line_error(status, out, err, "--param", "invalid choice")


@pytest.mark.parametrize("command, fragments", [
    ("tune", ["in s", "default 0.8", "--json"]),
    ("design", ["design.csv", "phase margin is that of the open", "default 200", "2.618"]),
    ("sensitivity", ["sensitivity.csv", "y_predicted", "default 10 B T", "(26)"]),
])
def test_help_says_units_defaults_and_files(capsys, command, fragments):
    status, out, _ = run(capsys, [command, "--help"])
    assert status == 0
    out = " ".join(out.split())
    for fragment in fragments:
        assert fragment in out
