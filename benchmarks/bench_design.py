"""Whole-process times of the design tools, this tree against an older commit, and how far their numbers differ.

    python benchmarks/bench_design.py [--old REF] [--runs N]

REF (default ``bb4e74f``, the last commit that computed with python-control) is unpacked
with ``git archive`` into a temporary folder and run with ``PYTHONPATH`` pointing at it;
this tree runs as installed.  Each run times, one process after the other, old and new
alternately: ``wmr-cosim design --out D`` (200 beta), ``design --filter 16``,
``sensitivity --param k_p --input reference --delta 0.2`` and ``tune ... --json``.
It prints the median and the minimum wall seconds of each and the ratios old/new, then
the largest differences between the two trees' numbers, computed in full precision in
each tree (not read back from the 12-digit CSV files): the Fig. 5 indices for the three
filters and a narrow band, and the four sensitivity sets with their prediction.
Results go to benchmarks/notes/design.md by hand.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMANDS = {
    "design (200 beta)": ["design", "--out", "{out}"],
    "design --filter 16": ["design", "--filter", "16", "--out", "{out}"],
    "sensitivity --delta 0.2": ["sensitivity", "--param", "k_p", "--input", "reference", "--delta", "0.2",
                                "--out", "{out}"],
    "tune": ["tune", "--beta", "4", "--t-sigma", "1", "--k-p", "1", "--h", "0.1", "--b-e", "0.3", "--json"],
}

# Run in each tree: every number the two trees should agree on, as JSON lists (repr: all digits).
NUMBERS = r"""
import json, sys
import numpy as np
from wmr_cosim.design.fig5 import beta_grid, design_diagrams
from wmr_cosim.design.sensitivity import NominalLoop, sensitivity_response
out = {}
for kind, band, points in (("none", 0.02, 200), ("15", 0.05, 200), ("16", 0.02, 200), ("none", 1e-4, 50)):
    d = design_diagrams(beta_grid(points=points, ref_filter=kind, band=band), kind, band)
    for name, values in d.columns().items():
        out[f"design {kind} band {band:g}: {name}"] = np.asarray(values).tolist()
for param in ("k_p", "T_sigma"):
    for input in ("reference", "disturbance"):
        r = sensitivity_response(NominalLoop(), param, input, delta=0.2)
        for name, values in r.columns().items():
            out[f"sensitivity {param} {input}: {name}"] = np.asarray(values).tolist()
json.dump(out, sys.stdout)
"""


def _unpack(ref, folder):
    archive = subprocess.run(["git", "archive", ref, "wmr_cosim"], cwd=ROOT, check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def _env(tree):
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    return env


def _time(argv, tree, out):  # cwd: out, for the same reason as in _numbers
    args = [sys.executable, "-m", "wmr_cosim", *[a.format(out=out) for a in argv]]
    t0 = time.perf_counter()
    subprocess.run(args, env=_env(tree), cwd=out, check=True, capture_output=True)
    return time.perf_counter() - t0


def _numbers(tree, out):
    done = subprocess.run([sys.executable, "-c", NUMBERS], env=_env(tree), cwd=out, check=True, capture_output=True,
                          text=True)  # cwd: not this tree, which "-c" would put first on sys.path
    return json.loads(done.stdout)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default="bb4e74f", help="the commit to compare with (default bb4e74f)")
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)

    import numpy as np

    with tempfile.TemporaryDirectory() as folder:
        old = _unpack(args.old, Path(folder) / "old")
        out = Path(folder) / "out"
        out.mkdir()
        times = {(name, tree): [] for name in COMMANDS for tree in ("old", "new")}
        for _ in range(args.runs):
            for name, command in COMMANDS.items():
                for tree, path in (("old", old), ("new", None)):
                    times[name, tree].append(_time(command, path, out))
        print(f"whole process, wall seconds over {args.runs} runs (old = {args.old}, alternated with new)")
        print(f"{'command':26} {'old median':>10} {'old min':>8} {'new median':>10} {'new min':>8} "
              f"{'ratio med':>9} {'ratio min':>9}")
        for name in COMMANDS:
            o, n = times[name, "old"], times[name, "new"]
            print(f"{name:26} {statistics.median(o):10.3f} {min(o):8.3f} {statistics.median(n):10.3f} "
                  f"{min(n):8.3f} {statistics.median(o) / statistics.median(n):9.2f} {min(o) / min(n):9.2f}")
        print("every run, new:", "; ".join(f"{name} " + " ".join(f"{t:.2f}" for t in times[name, "new"])
                                           for name in COMMANDS))

        a, b = _numbers(old, out), _numbers(None, out)
        print("\nlargest differences, old against new, full precision")
        print("(relative: to the largest |value| of the column, and value by value where the value is not 0)")
        print(f"{'quantity':60} {'max |diff|':>10} {'to column':>9} {'by value':>9}")
        for key in a:
            x, y = np.asarray(a[key]), np.asarray(b[key])
            diff = np.abs(x - y)
            scale = float(np.max(np.abs(x)))
            nonzero = x != 0.0
            by_value = float(np.max(diff[nonzero] / np.abs(x[nonzero]))) if nonzero.any() else 0.0
            print(f"{key:60} {diff.max():10.2g} {diff.max() / scale if scale else 0.0:9.2g} {by_value:9.2g}")


if __name__ == "__main__":
    main()
