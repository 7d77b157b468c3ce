"""Cost of a sweep: runs per second on 1 and 2 Dask workers, and the per-run overhead.

    python benchmarks/bench_sweep.py [--ssp FILE] [--stop-time 60] [--runs 60] [--repeat 3] [--json]

Builds the FMUs and paper_case.ssp into a temporary folder (or uses ``--ssp``), then, all on
the paper case cut at ``--stop-time`` and swept over ``plant.k_p1`` (a parameter the planner's
off-line reference does not depend on):

* ``bare``: ``simulate_ssp`` in this warm process (unpacking cached, libraries loaded): the
  whole call per run, and the stepping loop alone (``RunResult.wall_time_s``);
* ``reset``: the sweep's runner in this process: FMU states put back, parameters, initialization,
  the loop, the metrics;
* ``reset, new path``: the same with ``planner.speed`` changed at every run, so that the planner
  computes its off-line reference every time (what the cache saves);
* ``dask N``: :func:`wmr_cosim.sweep.sweep` on a local cluster of N = 1 and 2 worker
  processes, timed after a warm-up sweep on the same cluster (every worker has loaded the
  system): runs per second; and from ``sweep.json`` the time a run took in its worker and its
  stepping loop alone, so the overhead per run in the worker (reset, parameters,
  initialization, metrics) and in all (with Dask's dispatch and the client's table).

Each figure is the median of ``--repeat`` tries (one try per cluster size).  The machine's
other load moves them; the ratios of one invocation are what to compare.  Figures go to
benchmarks/notes/sweep.md by hand.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def _per_run(function, n):
    t0 = time.perf_counter()
    for k in range(n):
        function(k)
    return (time.perf_counter() - t0) / n


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp")
    parser.add_argument("--stop-time", type=float, default=60.0)
    parser.add_argument("--runs", type=int, default=60, help="runs per worker per try")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    import distributed

    from wmr_cosim.orchestrator import simulate_ssp
    from wmr_cosim.sweep import sweep
    from wmr_cosim.sweep.worker import RunConfig, Runner

    with tempfile.TemporaryDirectory() as folder:
        ssp = args.ssp
        if ssp is None:
            subprocess.run([sys.executable, "-m", "wmr_cosim", "build", "--out", folder], check=True,
                           stdout=subprocess.DEVNULL)
            ssp = os.path.join(folder, "paper_case.ssp")
        T, n = args.stop_time, args.runs

        def gain(k):
            return 1.0 + 0.001 * (k % 50)

        loops = []

        def bare(k):
            loops.append(simulate_ssp(ssp, stop_time=T, overrides=[f"plant.k_p1={gain(k)!r}"]).wall_time_s)

        bare(0)
        report = {"stop_time": T, "runs": n, "repeat": args.repeat, "cpus": os.cpu_count()}
        report["bare_s"] = statistics.median(_per_run(bare, n) for _ in range(args.repeat))
        report["loop_s"] = statistics.median(loops[1:])
        runner = Runner(RunConfig(str(ssp), stop_time=T))
        runner.run({})
        report["reset_s"] = statistics.median(_per_run(lambda k: runner.run({"plant.k_p1": gain(k)}), n)
                                              for _ in range(args.repeat))
        report["reset_new_path_s"] = statistics.median(
            _per_run(lambda k: runner.run({"planner.speed": 0.02 * (1.0 + 1e-3 * (k + 1 + 1000 * r))}), n)
            for r in range(args.repeat))
        runner.close()
        for workers in (1, 2):
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
            client = distributed.Client(cluster)
            try:
                common = dict(stop_time=T, scheduler=client, plots=False)
                sweep(ssp, ranges=[f"plant.k_p1=0.9:1.1:{4 * workers}"], batch_size=1, **common)  # warm-up
                rates, in_worker, loop = [], [], []
                for r in range(args.repeat):
                    out = os.path.join(folder, f"sweep{workers}_{r}")
                    t0 = time.perf_counter()
                    sweep(ssp, out=out, ranges=[f"plant.k_p1={0.9 + 0.01 * r}:1.1:{n * workers}"], **common)
                    rates.append(n * workers / (time.perf_counter() - t0))
                    with open(os.path.join(out, "sweep.json")) as f:
                        record = json.load(f)
                    in_worker.append(record["worker_s_per_run"])
                    loop.append(record["loop_s_per_run"])
            finally:
                client.close()
                cluster.close()
            report[f"dask{workers}_runs_per_s"] = statistics.median(rates)
            report[f"dask{workers}_worker_s_per_run"] = statistics.median(in_worker)
            report[f"dask{workers}_loop_s_per_run"] = statistics.median(loop)
        per_run_1 = 1.0 / report["dask1_runs_per_s"]
        report["speedup_2_over_1"] = report["dask2_runs_per_s"] / report["dask1_runs_per_s"]
        loop_1 = report["dask1_loop_s_per_run"]
        report["dask1_overhead_in_worker"] = (report["dask1_worker_s_per_run"] - loop_1) / loop_1
        report["dask1_overhead_over_loop"] = (per_run_1 - loop_1) / loop_1
        report["dask1_over_bare"] = per_run_1 / report["bare_s"]
    if args.json:
        print(json.dumps(report))
        return
    ms = 1000.0
    print(f"paper case, {T:g} s per run, {n} runs per worker per try, median of {args.repeat} tries, "
          f"{report['cpus']} CPUs")
    print(f"bare simulate_ssp (warm process):   {report['bare_s'] * ms:7.1f} ms/run, of which the loop "
          f"{report['loop_s'] * ms:.1f} ms")
    print(f"sweep runner, reset between runs:   {report['reset_s'] * ms:7.1f} ms/run")
    print(f"  the same, new planner path each run: {report['reset_new_path_s'] * ms:7.1f} ms/run")
    print(f"Dask, 1 worker:  {report['dask1_runs_per_s']:6.2f} runs/s ({per_run_1 * ms:.1f} ms/run, "
          f"{report['dask1_over_bare']:.2f} x a bare simulate_ssp); in the worker "
          f"{report['dask1_worker_s_per_run'] * ms:.1f} ms/run, of which the loop {loop_1 * ms:.1f} ms: "
          f"{100 * report['dask1_overhead_in_worker']:.0f} % beyond the loop in the worker, "
          f"{100 * report['dask1_overhead_over_loop']:.0f} % in all")
    print(f"Dask, 2 workers: {report['dask2_runs_per_s']:6.2f} runs/s (x {report['speedup_2_over_1']:.2f})")


if __name__ == "__main__":
    sys.exit(main())
