"""Sweeps on Dask worker processes: the same table as in one process, memory per run, a scheduler's address.

The cluster (two worker processes, one thread each, as ``wmr-cosim sweep --workers 2`` starts
them) lives in a process of its own, ``tests/sweep_dask_session.py``, run once for the module:
a process that ran FMUs and held a Dask client aborted at exit now and then (in a native
library's exit handler: pythonfmu's second release of its state, README "Aborts at exit"), and
this one runs FMUs.
"""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_cosim.cli import main
from wmr_cosim.sweep import read_sweep_csv, sweep

# distributed (0.3 s to import) is looked for, not imported, when pytest collects this file
pytestmark = pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="distributed is not installed")

SESSION = Path(__file__).resolve().parent / "sweep_dask_session.py"
SHORT = 5.0  # s of the paper case: the robot is under way, both loops act
MONTE_CARLO = dict(monte_carlo=["plant.k_p1=normal:0.1", "plant.T_sigma2=uniform:0.2"], samples=12, seed=3,
                   stop_time=SHORT, plots=False)
LIMIT_KB = 8.0


@pytest.fixture(scope="module")
def cluster(paper_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("dask")
    done = subprocess.run([sys.executable, str(SESSION), str(paper_ssp), str(out)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_same_seed_gives_the_same_table_on_one_process_and_on_two_workers(paper_ssp, cluster, tmp_path):
    one = sweep(paper_ssp, out=tmp_path, scheduler="synchronous", **MONTE_CARLO)
    two = Path(cluster["monte_carlo"])
    assert (tmp_path / "sweep.csv").read_bytes() == two.read_bytes()
    assert read_sweep_csv(two).equals(one)  # floats read back bit for bit
    assert (one["status"] == "ok").all() and len(set(one["effort_v"])) == 12  # every run its own


def test_300_runs_in_one_worker_leave_less_than_8_kB_each(cluster):
    memory = cluster["memory"]
    assert memory["statuses"] == ["ok"] and memory["runs"] == 300
    growth = (memory["after"] - memory["before"]) / 300 / 1024
    assert growth < LIMIT_KB, growth


def test_a_sweep_on_an_existing_scheduler(cluster):
    cli = cluster["cli"]
    assert cli["status"] == 0, cli["stderr"]
    assert f"Dask scheduler {cli['address']}" in cli["stderr"] and "2 runs: 2 ok" in cli["stderr"], cli["stderr"]


def test_help_and_a_scheduler_address_that_is_none(paper_ssp, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "--help"])
    assert exit_.value.code == 0 and "usage: wmr-cosim sweep" in capsys.readouterr().out
    assert main(["sweep", str(paper_ssp), "--out", str(tmp_path), "--grid", "pifc_v.beta=3", "--stop-time", "1",
                 "--scheduler", "nonsense", "--no-plots"]) == 2
    assert capsys.readouterr().err.strip().endswith("missing port number in address 'nonsense')")
