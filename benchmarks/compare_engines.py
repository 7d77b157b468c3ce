"""Run paper_case.ssp in ecos and libcosim and in our Jacobi master; print max |difference| and wall times.

    python benchmarks/compare_engines.py [--stop-time 300] [--out DIR]

Builds the FMUs and the archive into DIR (default: a temporary folder) and runs each engine as
tests/test_engines.py does: ecos given the archive's parameter set by name, and once with a plain
init() (which applies no SSP parameter set), libcosim with its default set (the first binding of
each component).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import ecospy
import numpy as np

from wmr_cosim.components.build import build_all
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.paper_case import PARAMETER_SET, write_paper_case

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_engines import SIGNALS, ecos_run, libcosim_run  # noqa: E402  the runs the tests check


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=300.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="wmr_engines_"))
    build_all(out)
    ssp = write_paper_case(out).path
    h = 0.1
    start = time.perf_counter()
    ours = simulate_ssp(ssp, stop_time=args.stop_time, step_size=h, algorithm="jacobi")
    print(f"wmr-cosim jacobi: {time.perf_counter() - start:.2f} s wall for {args.stop_time:g} s simulated")
    reference = np.column_stack([ours.signal(f"{e}.{v}") for e, v in SIGNALS])
    runs = {f"ecos init(parameter_set={PARAMETER_SET!r})": lambda: (ecos_run(ecospy, ssp, args.stop_time, h)[0], 0),
            "ecos init()": lambda: (ecos_run(ecospy, ssp, args.stop_time, h, parameter_set=None)[0], 0),
            "libcosim": lambda: (libcosim_run(ssp, args.stop_time, h), 1)}
    for name, run in runs.items():
        start = time.perf_counter()
        rows, first = run()
        wall = time.perf_counter() - start
        difference = np.abs(rows - reference[first:]).max(axis=0)
        print(f"{name}: {wall:.2f} s wall; max |diff| " +
              ", ".join(f"{e}.{v} {d:.1e}" for (e, v), d in zip(SIGNALS, difference)))


if __name__ == "__main__":
    main()
