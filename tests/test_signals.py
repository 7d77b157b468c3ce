"""Signals during a run: the run stops at the next macro step, not inside an FMU call, keeps the
results so far, says so in failure.json, exits 128 + the signal number and leaves no temporary
folder behind; and the stop request of the Python API."""

import json
import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

from wmr_cosim.fileio import atomic_write
from wmr_cosim.orchestrator import simulate_ssp
from wmr_cosim.orchestrator.interrupt import RunInterrupted
from wmr_cosim.orchestrator.results import read_results_csv
from wmr_cosim.ssp.paper_case import write_paper_case

EARLIER = {"results.csv": b"time\n0\n", "summary.json": b"{}\n"}


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir):
    return write_paper_case(fmu_dir).path


def _cpu_time(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _wait_for_cpu(pid, seconds, timeout=60.0):
    """Until the process has used ``seconds`` more of CPU time (however loaded the machine is)."""
    until = _cpu_time(pid) + seconds
    wait = threading.Event()
    for _ in range(int(timeout / 0.02)):
        if _cpu_time(pid) >= until:
            return
        wait.wait(0.02)
    raise AssertionError(f"process {pid} used less than {seconds} s of CPU in {timeout} s")


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_stops_the_run_and_keeps_what_it_computed(paper_ssp, tmp_path, signum, status):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir(), tmp.mkdir()
    for name, data in EARLIER.items():
        (out / name).write_bytes(data)
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONUNBUFFERED": "1"}
    process = subprocess.Popen([sys.executable, "-m", "wmr_cosim", "run", str(paper_ssp), "--out", str(out),
                                "--stop-time", "100000", "--no-plots"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert "1000000 steps" in process.stdout.readline()  # printed once the FMUs are unpacked and checked
        assert any(tmp.glob("wmr_ssp_*"))  # the SSP is unpacked for the run (the FMUs in the user's cache)
        # instantiating the FMUs takes about 0.05 s of CPU after that line, then it steps (20 us a step)
        _wait_for_cpu(process.pid, 0.15)
        process.send_signal(signum)
        _, err = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == status, err
    name = signal.Signals(signum).name
    assert err.count("\n") == 1 and "Traceback" not in err and "failed" not in err, err
    assert f"wmr-cosim run: interrupted ({name}) at t = " in err
    failure = json.loads((out / "failure.json").read_text())
    assert failure["status"] == "interrupted" and failure["signal"] == name and failure["time"] > 0
    times, columns, data = read_results_csv(out / "results.partial.csv")
    assert times[-1] == failure["time"] and np.isfinite(data).all() and "plant.x" in columns
    assert {n: (out / n).read_bytes() for n in EARLIER} == EARLIER  # no result is reported for it
    assert list(tmp.iterdir()) == []  # wmr_ssp_* removed


def test_the_api_stops_at_the_next_macro_step_on_request(paper_ssp):
    stop = threading.Event()

    def progress(done, total):
        if done >= 300:
            stop.set()

    with pytest.raises(RunInterrupted) as e:
        simulate_ssp(paper_ssp, stop_time=100, progress=progress, stop=stop)
    assert isinstance(e.value, KeyboardInterrupt) and e.value.exit_status == 130
    # progress is called every 100 steps; the request is seen right after step 300
    assert e.value.time == pytest.approx(30.1) and len(e.value.partial.times) == 302
    full = simulate_ssp(paper_ssp, stop_time=100)
    np.testing.assert_array_equal(e.value.partial.data, full.data[:302])


def test_temporary_files_of_killed_writers_do_not_accumulate(tmp_path):
    target = tmp_path / "results.csv"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()  # an id no process has any more
    stale = tmp_path / f".results.csv.{dead}.abc123.part"
    live = tmp_path / f".results.csv.{os.getpid()}.def456.part"  # a writer still at work
    other = tmp_path / f".summary.json.{dead}.abc123.part"  # another file's: not this write's business
    for p in (stale, live, other):
        p.write_text("half")
    with atomic_write(target) as f:
        f.write("new\n")
    assert target.read_text() == "new\n"
    assert not stale.exists() and live.exists() and other.exists()
