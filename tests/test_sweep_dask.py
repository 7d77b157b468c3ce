"""Sweeps on Dask worker processes: the same table as in one process, memory per run, a scheduler's address.

One local cluster of two worker processes, one thread each (as ``wmr-cosim sweep --workers 2``
starts them), for the module.  This process runs no FMU while the cluster's client is alive
(beside a Dask client's threads the FMUs corrupted the heap of the process now and then, which
aborted it at exit): the table of one process is made first, and the cluster closes with the
module.
"""

import gc
import os

import pytest

from wmr_cosim.cli import main
from wmr_cosim.sweep import read_sweep_csv, sweep
from wmr_cosim.sweep.worker import RunConfig, forget_runners, run_batch

distributed = pytest.importorskip("distributed")

SHORT = 5.0  # s of the paper case: the robot is under way, both loops act
MONTE_CARLO = dict(monte_carlo=["plant.k_p1=normal:0.1", "plant.T_sigma2=uniform:0.2"], samples=12, seed=3,
                   stop_time=SHORT, plots=False)


@pytest.fixture(scope="module")
def one_process(paper_ssp, tmp_path_factory):
    """The Monte Carlo sweep in this process, before the cluster exists; its instances freed after."""
    out = tmp_path_factory.mktemp("one")
    table = sweep(paper_ssp, out=out, scheduler="synchronous", **MONTE_CARLO)
    forget_runners()
    return out, table


@pytest.fixture(scope="module")
def client(one_process):
    """Two worker processes, one thread each, as ``wmr-cosim sweep --workers 2`` starts them."""
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_the_same_seed_gives_the_same_table_on_one_process_and_on_two_workers(paper_ssp, one_process, client,
                                                                             tmp_path):
    out_one, one = one_process
    two = sweep(paper_ssp, out=tmp_path / "two", scheduler=client, batch_size=1, **MONTE_CARLO)
    assert (out_one / "sweep.csv").read_bytes() == (tmp_path / "two" / "sweep.csv").read_bytes()
    assert one.equals(two) and (one["status"] == "ok").all()
    assert read_sweep_csv(tmp_path / "two" / "sweep.csv").equals(two)  # floats read back bit for bit
    assert len(set(one["effort_v"])) == 12  # every run its own


def test_300_runs_in_one_worker_leave_less_than_8_kB_each(paper_ssp, client):
    """Resident size of the worker (after a collection), over 300 runs in 30 tasks after 50 warm-up runs."""
    worker = list(client.nthreads())[0]
    config = RunConfig(str(paper_ssp), stop_time=0.2,
                       overrides=("planner.x_goal=9.8", "planner.y_goal=1.2"))

    def runs(start, n):
        futures = [client.submit(run_batch, config, [(k, {"plant.k_p1": 1.0 + 1e-4 * k}) for k in range(i, i + 10)],
                                 pure=False, workers=[worker]) for i in range(start, start + n, 10)]
        rows = [row for f in futures for row in f.result()]
        assert [r[1] for r in rows] == ["ok"] * n, rows[:1]

    runs(0, 50)
    before = client.run(_resident, workers=[worker])[worker]
    runs(1000, 300)
    after = client.run(_resident, workers=[worker])[worker]
    assert (after - before) / 300 < 8 * 1024, (after - before) / 300


def _resident():
    gc.collect()
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_help_and_an_existing_scheduler(paper_ssp, client, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "--help"])
    assert exit_.value.code == 0 and "usage: wmr-cosim sweep" in capsys.readouterr().out
    status = main(["sweep", str(paper_ssp), "--out", str(tmp_path), "--grid", "pifc_v.beta=3,5", "--stop-time", "1",
                   "--scheduler", client.scheduler.address, "--no-plots"])
    err = capsys.readouterr().err
    assert status == 0 and f"Dask scheduler {client.scheduler.address}" in err and "2 runs: 2 ok" in err, err
    assert main(["sweep", str(paper_ssp), "--out", str(tmp_path), "--grid", "pifc_v.beta=3", "--stop-time", "1",
                 "--scheduler", "nonsense", "--no-plots"]) == 2
    assert capsys.readouterr().err.strip().endswith("missing port number in address 'nonsense')")
