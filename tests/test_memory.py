"""Many runs in one process: what a run leaves behind stays under 8 kB.

``benchmarks/bench_memory.py`` runs ``simulate_ssp`` on the paper case in a fresh process:
after a warm-up, three windows of runs, measuring in each the growth of the anonymous resident size
(``RssAnon``, after a full collection at every run), of the objects the garbage
collector tracks, of the memory blocks Python's allocator has handed out, of ``sys.path`` and
of the references to the FMUs' entry modules' globals.
Before the FMUs' entry modules became bare imports (wmr_cosim.components.build._entry_module)
and the slave undid pythonfmu's traces (wmr_cosim.components.fmi2), a run left about 55 kB,
79 tracked objects (the slave classes pythonfmu 0.7 made and kept at every instantiation),
five entries in ``sys.path`` and four references per entry module; now it leaves under
1 kB (see benchmarks/notes/memory.md).

The limit is the one of the issue, 8 kB per run.  A leak repeats, so it shows in every
window; the interpreter's one-off growth (its table of interned strings doubling once, a
new allocator arena) shows in one at most: the median of the three windows is held to the
limit.  Runs are short (2 steps; the planner's goal near its start, so that its reference
path takes a few samples) to keep the test near two seconds; the memory a run leaves does
not depend on its length.  Python's heap under ``tracemalloc`` is left to the benchmark: over
a few runs tracemalloc mostly sees its own warm-up.
"""

import json
import statistics
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from wmr_cosim.ssp.paper_case import write_paper_case

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_memory.py"
LIMIT_KB = 8.0


@pytest.fixture(scope="module")
def paper_folder(fmu_dir, tmp_path_factory):
    """The paper case as an SSP folder (the archive form unpacks it at every run: slower, same memory)."""
    folder = tmp_path_factory.mktemp("paper_case")
    with zipfile.ZipFile(write_paper_case(fmu_dir).path) as z:
        z.extractall(folder)
    return folder


def test_a_run_leaves_less_than_8_kB_in_the_process(paper_folder):
    done = subprocess.run([sys.executable, str(BENCH), "--ssp", str(paper_folder), "--warmup", "15", "--runs", "20",
                           "--windows", "3", "--stop-time", "0.2", "--set", "planner.x_goal=9.8",
                           "--set", "planner.y_goal=1.2", "--trace-runs", "0", "--json"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    windows = json.loads(done.stdout)["windows"]
    growth = [w["rss_kB_per_run"] for w in windows]
    assert statistics.median(growth) <= LIMIT_KB, windows
    for w in windows:
        assert w["entry_modules"] == 4, w  # plant, pifc (two instances), planner, disturbance
        assert abs(w["gc_objects_per_run"]) < 0.5, w
        assert w["sys_path_growth"] == 0, w
        assert w["namespace_ref_growth"] == 0, w
    # Python's blocks in use, tracked or not: pythonfmu still leaks one str per instantiation (the
    # resources folder it puts in sys.path, about 100 bytes), five a run, and caches that come and go
    # move a 20-run window by a few (2 to 12 a run measured); before, 415 a run.
    assert statistics.median(w["blocks_per_run"] for w in windows) <= 20, windows
