"""Writing the results of a long run: results.csv and results.npy at 120 000 steps, time and memory.

    python benchmarks/bench_results.py [--ssp FILE] [--stop-time T] [--repeat N]

Runs the paper case for T s (default 12 000 s: 120 000 macro steps) once, then writes its results
N times each way and prints the median (minimum) wall time of

* ``results.csv`` as ``wmr-cosim run`` writes it (pyarrow's CSV writer, a block of rows at a time);
* ``results.npy`` (the result table viewed as a structured array);
* for comparison, what the CSV cost before: ``np.savetxt`` with 17 significant digits of
  ``np.column_stack([times, data])``;

and the memory each took beyond the result table: numpy's allocations (tracemalloc) and
pyarrow's pool, against the size of the table.  Figures go to benchmarks/notes/performance.md.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pyarrow as pa

from wmr_cosim.orchestrator import results
from wmr_cosim.orchestrator.simulate import simulate_ssp


def _savetxt(path, result):
    table = np.column_stack([result.times, result.data])
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(["time"] + result.columns) + "\n")
        np.savetxt(f, table, delimiter=",", fmt="%.17g")


def _measure(write, path, result, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        write(path, result)
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    write(path, result)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # pyarrow's pool: its peak over the whole process so far, a bound on any one write's
    return statistics.median(times), min(times), peak, pa.default_memory_pool().max_memory(), path.stat().st_size


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path)
    parser.add_argument("--stop-time", type=float, default=12_000.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ssp = args.ssp
        if ssp is None:
            subprocess.run([sys.executable, "-m", "wmr_cosim", "build", "--out", str(tmp / "fmus")], check=True,
                           capture_output=True)
            ssp = tmp / "fmus" / "paper_case.ssp"
        result = simulate_ssp(ssp, stop_time=args.stop_time)
        table = result.table
        print(f"{len(table)} rows x {table.shape[1]} columns, table {table.nbytes / 2**20:.1f} MiB; "
              f"median (min) of {args.repeat} writes")
        print(f"{'file':<36} {'s':>16} {'numpy peak MiB':>15} {'pyarrow peak':>12} {'file MiB':>9}")
        for label, write, name in [("results.csv (pyarrow, in blocks)", results._write_csv, "results.csv"),
                                   ("results.npy", results._write_npy, "results.npy"),
                                   ("np.savetxt %.17g (before)", _savetxt, "savetxt.csv")]:
            median, low, peak, pool, size = _measure(write, tmp / name, result, args.repeat)
            print(f"{label:<36} {median:7.3f} ({low:6.3f}) {peak / 2**20:15.1f} {pool / 2**20:12.1f} "
                  f"{size / 2**20:9.1f}")


if __name__ == "__main__":
    main()
