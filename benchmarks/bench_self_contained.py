"""The budgets of self-contained FMUs (wmr_cosim/components/loader/bundle.py), measured beside the small ones.

    python benchmarks/bench_self_contained.py [--repeat R]

1. **Size**: every FMU, FMI 2.0 and FMI 3.0, at most 4 MiB.
2. **Build**: ``build_all`` of the six FMUs into a new folder with the user's cache warm (the
   bundle made once per interpreter and set of modules), self-contained and small side by side:
   at most 1 s more.
3. **A run in a Python host**: the paper case by our orchestrator on the self-contained FMUs and on
   the small ones: the same cost (the loader uses the host's interpreter; the bundle is not unpacked).
4. **A host without Python** (``first_step_host.c``, the system's C compiler): from loading an FMU's
   binary to its first finished step, each FMU in turn in one process: at most 0.3 s for the first
   (it starts the interpreter it carries) and 0.05 s for each further one (which runs on it).

Median and minimum of R rounds, the variants of a figure alternating within each round (the
machine's load moves every figure; compare figures of one invocation).  Results:
benchmarks/notes/self_contained.md.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import read_model_description

HERE = Path(__file__).resolve().parent
MiB = 1024 * 1024


def sizes(folder):
    from wmr_cosim.components.build import FMI3_FOLDER, build_all

    build_all(folder)
    build_all(folder / FMI3_FOLDER, fmi=3)
    return {str(p.relative_to(folder)): p.stat().st_size for p in sorted(folder.rglob("*.fmu"))}


def time_build(folder, self_contained):
    from wmr_cosim.components.build import build_all

    start = time.perf_counter()
    build_all(folder, self_contained=self_contained)
    return time.perf_counter() - start


def time_run(folder):
    from wmr_cosim.orchestrator.simulate import simulate_ssp
    from wmr_cosim.ssp.paper_case import write_paper_case

    ssp = write_paper_case(folder).path
    start = time.perf_counter()
    simulate_ssp(ssp)
    return time.perf_counter() - start


def first_steps(folder, work):
    """Seconds from dlopen to the first step for each FMU of ``folder`` in turn, in one C host process."""
    from wmr_cosim.components import loader
    from wmr_cosim.components.registry import COMPONENTS

    host = work / "first_step_host"
    if not host.exists():
        subprocess.run([loader.loader_plan().compiler, "-O1", "-std=c11", f"-I{loader.fmi_headers()}",
                        f"-I{HERE.parent / 'tests' / 'c_host'}", "-o", str(host), str(HERE / "first_step_host.c"),
                        "-ldl"], check=True)
    args = []
    unpacked = work / f"unpacked_{folder.name}"
    for name in COMPONENTS:
        fmu = folder / f"{COMPONENTS[name].model_name}.fmu"
        target = unpacked / fmu.stem
        if not target.exists():
            zipfile.ZipFile(fmu).extractall(target)
        args += [str(target), fmu.stem, read_model_description(str(fmu)).guid]
    done = subprocess.run([str(host), *args], capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"},
                          check=True)
    return [float(line.split()[1]) for line in done.stdout.splitlines()]


def _stats(samples):
    return f"{statistics.median(samples):.3f} ({min(samples):.3f})"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f}, Python {sys.version.split()[0]}")
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        print("\n1. sizes, MiB (budget 4)")
        for name, size in sizes(work / "sizes").items():
            print(f"   {name:32} {size / MiB:6.2f}{'' if size <= 4 * MiB else '  OVER'}")
        builds = {True: [], False: []}
        for k in range(args.repeat):  # warm: the first round of each fills the cache
            for self_contained in (True, False):
                builds[self_contained].append(time_build(work / f"build_{self_contained}_{k}", self_contained))
        print(f"\n2. build of the six FMI 2.0 FMUs into a new folder, warm cache, median (min) of {args.repeat}, s")
        print(f"   self-contained {_stats(builds[True])}   small {_stats(builds[False])}   "
              f"difference of medians {statistics.median(builds[True]) - statistics.median(builds[False]):+.3f} "
              "(budget +1)")
        runs = {True: [], False: []}
        for _ in range(args.repeat):
            for self_contained in (True, False):
                runs[self_contained].append(time_run(work / f"build_{self_contained}_0"))
        print(f"\n3. the paper case in our orchestrator (a Python host), median (min) of {args.repeat}, s")
        print(f"   self-contained {_stats(runs[True])}   small {_stats(runs[False])}   ratio "
              f"{statistics.median(runs[True]) / statistics.median(runs[False]):.3f}")
        firsts = [first_steps(work / "build_True_0", work) for _ in range(args.repeat)]
        print(f"\n4. a C host without Python: dlopen to the first finished step, median (min) of {args.repeat}, s")
        print(f"   first FMU {_stats([f[0] for f in firsts])} (budget 0.3)   each further one "
              f"{_stats([max(f[1:]) for f in firsts])} (the slowest of them; budget 0.05)")
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
