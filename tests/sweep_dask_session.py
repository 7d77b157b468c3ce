"""What tests/test_sweep_dask.py asks of a local Dask cluster, in a process of its own.

    python tests/sweep_dask_session.py SSP OUT

Starts two worker processes (one thread each, as ``wmr-cosim sweep --workers 2`` does) and
prints one JSON object:

* ``monte_carlo``: OUT/two/sweep.csv written by the Monte Carlo sweep of
  ``test_sweep_dask.MONTE_CARLO`` on the cluster;
* ``memory``: the anonymous resident size of one worker (after a full collection) before and after 300
  short runs in 30 tasks, after 50 warm-up runs;
* ``cli``: ``wmr-cosim sweep --scheduler ADDRESS`` against this cluster: exit status and stderr.

Then it ends with ``os._exit``, as the ``wmr-cosim`` command does: a process that ran FMUs and
a Dask client aborted at exit now and then in a native library's exit handler (pythonfmu's second
release of its state, which the FMUs' loader now prevents: README, "Aborts at exit"), and that
must not be the test's process.
"""

import contextlib
import gc
import io
import json
import os
import sys
import traceback


def resident():
    """Anonymous resident memory after a full collection, bytes (``RssAnon``: not the pages of the libraries'
    files, which come and go with the page cache of the machine)."""
    gc.collect()
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("RssAnon:"))


def main(ssp, out):
    import distributed

    from test_sweep_dask import MONTE_CARLO
    from wmr_cosim.cli import main as cli
    from wmr_cosim.sweep import sweep
    from wmr_cosim.sweep.worker import RunConfig, run_batch

    report = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        sweep(ssp, out=os.path.join(out, "two"), scheduler=client, batch_size=1, **MONTE_CARLO)
        report["monte_carlo"] = os.path.join(out, "two", "sweep.csv")

        worker = sorted(client.nthreads())[0]
        config = RunConfig(ssp, stop_time=0.2, overrides=("planner.x_goal=9.8", "planner.y_goal=1.2"))

        def runs(start, n):
            futures = [client.submit(run_batch, config, [(k, {"plant.k_p1": 1.0 + 1e-4 * k})
                                                         for k in range(i, i + 10)], pure=False, workers=[worker])
                       for i in range(start, start + n, 10)]
            return [row[1] for f in futures for row in f.result()]

        warm = runs(0, 50)
        before = client.run(resident, workers=[worker])[worker]
        statuses = runs(1000, 300)
        after = client.run(resident, workers=[worker])[worker]
        report["memory"] = {"statuses": sorted(set(warm + statuses)), "runs": len(statuses), "before": before,
                            "after": after}

        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            status = cli(["sweep", ssp, "--out", os.path.join(out, "cli"), "--grid", "pifc_v.beta=3,5",
                          "--stop-time", "1", "--scheduler", client.scheduler.address, "--no-plots"])
        report["cli"] = {"status": status, "stderr": err.getvalue(), "address": client.scheduler.address}
    print(json.dumps(report))


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    code = 1
    try:
        main(sys.argv[1], sys.argv[2])
        code = 0
    except BaseException:
        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
