"""``simulate_ssp`` from several threads of one process: each run has its own instances and
gives, bit for bit, what it gives alone.  The first runs in a fresh process are the ones that
unpack the FMUs and load their libraries (shared, locked), so each try is a new process."""

import subprocess
import sys

import pytest

from wmr_cosim.ssp.paper_case import write_paper_case

SCRIPT = """
import sys, threading
import numpy as np
from wmr_cosim.orchestrator import simulate_ssp

ssp = sys.argv[1]
speeds = (0.02, 0.03)
results, errors = {}, []

def run(speed):
    try:
        results[speed] = simulate_ssp(ssp, stop_time=5, overrides=[f"planner.speed={speed}"])
    except BaseException as e:
        errors.append(repr(e))

threads = [threading.Thread(target=run, args=(s,)) for s in speeds]
for t in threads:
    t.start()
for t in threads:
    t.join()
assert not errors, errors
for speed in speeds:
    alone = simulate_ssp(ssp, stop_time=5, overrides=[f"planner.speed={speed}"])
    assert np.array_equal(results[speed].data, alone.data), speed
assert not np.array_equal(results[speeds[0]].data, results[speeds[1]].data)
print("same")
"""


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir):
    return write_paper_case(fmu_dir).path


ATTEMPTS = 3


@pytest.fixture(scope="module")
def attempts(paper_ssp):
    """The tries, each in a fresh process, started together (the machine's cores take them side by side)."""
    processes = [subprocess.Popen([sys.executable, "-c", SCRIPT, str(paper_ssp)], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for _ in range(ATTEMPTS)]
    done = []
    for p in processes:
        out, err = p.communicate(timeout=120)
        done.append(subprocess.CompletedProcess(p.args, p.returncode, out, err))
    return done


@pytest.mark.parametrize("attempt", range(ATTEMPTS))
def test_two_threads_in_a_fresh_process_give_the_sequential_results(attempts, attempt):
    r = attempts[attempt]
    assert r.returncode == 0 and r.stdout == "same\n", r.stderr[-2000:]
