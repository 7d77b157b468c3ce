"""Memory of one process over many runs of ``simulate_ssp``: what stays behind per run.

    python benchmarks/bench_memory.py [--ssp FILE] [--warmup W] [--runs N] [--windows K]
                                      [--stop-time T] [--set element.parameter=value ...]
                                      [--trace-runs M] [--json]

Builds the FMUs and paper_case.ssp into a temporary folder with ``wmr-cosim build`` in a
separate process (or uses ``--ssp``), runs
``simulate_ssp(ssp, stop_time=T)`` W times to warm up, then K windows of N runs, and
reports for each window the growth per run of

* the anonymous resident size (``RssAnon`` of ``/proc/self/status``: the heap and the like, what a
  run can leave behind; the resident pages of the libraries' files come and go with what other
  processes of the machine have in the page cache), from the smallest of the first five samples to
  the smallest of the last five, one sample after every run and a full collection
  (transient peaks, such as a result array not yet returned to the system, drop out);
* the peak resident size (``ru_maxrss``);
* the number of objects the garbage collector tracks, of memory blocks Python's allocator
  has handed out (``sys.getallocatedblocks``: every object, tracked or not), the length of
  ``sys.path`` and the
  reference count of every FMU entry module's globals (each must stay flat: pythonfmu
  0.7 leaked a list per slave class, a ``sys.path`` entry per instance, and released a
  reference to the entry module's globals per instance; see wmr_cosim.components.build);

then M more runs under ``tracemalloc`` (one frame), which gives the growth of Python's
heap per run and the lines that grew most.  A leak repeats: it shows in every window;
the interpreter's one-off growth (its table of interned strings doubling once, a new
allocator arena) shows in one.  Figures go to benchmarks/notes/memory.md by hand;
``--json`` prints them as one JSON object (what tests/test_memory.py reads).
"""

import argparse
import gc
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc

ENTRY_MODULE = re.compile(r"^wmr_[a-z]+(_[0-9a-f]{12})?$")  # pythonfmu's slave modules of our FMUs (and older ones)


def _is_entry(name, module):
    where = os.path.dirname(getattr(module, "__file__", None) or "")
    return bool(ENTRY_MODULE.match(name)) and os.path.basename(where) == "resources"


def resident():
    """Anonymous resident memory, bytes (``RssAnon``)."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("RssAnon:"))


def peak():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux


def counters():
    """What must stay flat from run to run, after a full collection."""
    gc.collect()
    entries = {name: sys.getrefcount(vars(module)) for name, module in list(sys.modules.items())
               if _is_entry(name, module)}
    return {"gc_objects": len(gc.get_objects()), "blocks": sys.getallocatedblocks(), "sys_path": len(sys.path),
            "namespace_refs": entries}


def window(run, n):
    before, peak_before = counters(), peak()
    samples = []
    t0 = time.perf_counter()
    for _ in range(n):
        run()
        gc.collect()  # what a run leaves, not the garbage the collector has yet to reach
        samples.append(resident())
    seconds = time.perf_counter() - t0
    after = counters()
    edge = min(5, max(1, n // 4))
    refs = [after["namespace_refs"].get(k, 0) - v for k, v in before["namespace_refs"].items()]
    return {
        "rss_kB_per_run": (min(samples[-edge:]) - min(samples[:edge])) / (n - edge) / 1024,
        "maxrss_kB_per_run": (peak() - peak_before) / n / 1024,
        "gc_objects_per_run": (after["gc_objects"] - before["gc_objects"]) / n,
        "blocks_per_run": (after["blocks"] - before["blocks"]) / n,
        "sys_path_growth": after["sys_path"] - before["sys_path"],
        "entry_modules": len(after["namespace_refs"]),
        "namespace_ref_growth": max(refs, default=0),
        "ms_per_run": seconds / n * 1000,  # with the collection
        "rss_MB": samples[-1] / 2**20,
    }


def traced(run, n):
    tracemalloc.start(1)
    try:
        run()  # tracemalloc's own tables settle
        gc.collect()
        first, start = tracemalloc.take_snapshot(), tracemalloc.get_traced_memory()[0]
        for _ in range(n):
            run()
        gc.collect()
        grown = tracemalloc.get_traced_memory()[0] - start
        top = tracemalloc.take_snapshot().compare_to(first, "lineno")[:5]
    finally:
        tracemalloc.stop()
    return {"traced_kB_per_run": grown / n / 1024,
            "traced_top": [(str(s.traceback[0]), s.size_diff / n) for s in top]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp")
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--windows", type=int, default=1)
    parser.add_argument("--stop-time", type=float, default=1.0)
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    parser.add_argument("--trace-runs", type=int, default=20)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from wmr_cosim.orchestrator import simulate_ssp

    with tempfile.TemporaryDirectory() as folder:
        ssp = args.ssp
        if ssp is None:  # built by another process: this one only runs, as a notebook or a sweep would
            subprocess.run([sys.executable, "-m", "wmr_cosim", "build", "--out", folder], check=True,
                           stdout=subprocess.DEVNULL)
            ssp = os.path.join(folder, "paper_case.ssp")

        def run():
            simulate_ssp(ssp, stop_time=args.stop_time, overrides=args.overrides)

        for _ in range(args.warmup):
            run()
        report = {"warmup": args.warmup, "runs": args.runs, "stop_time": args.stop_time,
                  "overrides": args.overrides, "windows": [window(run, args.runs) for _ in range(args.windows)]}
        if args.trace_runs:
            report.update(traced(run, args.trace_runs))
    if args.json:
        print(json.dumps(report))
        return
    print(f"{args.warmup} warm-up runs, then windows of {args.runs} runs of simulate_ssp(stop_time={args.stop_time:g})"
          + (f" with {' '.join(args.overrides)}" if args.overrides else ""))
    for k, w in enumerate(report["windows"], 1):
        print(f"window {k}: resident {w['rss_kB_per_run']:+.2f} kB/run, peak {w['maxrss_kB_per_run']:+.2f} kB/run, "
              f"gc objects {w['gc_objects_per_run']:+.2f}/run, blocks {w['blocks_per_run']:+.2f}/run, "
              f"sys.path {w['sys_path_growth']:+d}, "
              f"entry-module globals refs {w['namespace_ref_growth']:+d} ({w['entry_modules']} modules), "
              f"{w['ms_per_run']:.1f} ms/run, resident {w['rss_MB']:.1f} MB")
    if args.trace_runs:
        print(f"tracemalloc over {args.trace_runs} runs: {report['traced_kB_per_run']:+.3f} kB/run; grew most:")
        for line, size in report["traced_top"]:
            print(f"    {size:+8.0f} B/run  {line}")


if __name__ == "__main__":
    sys.exit(main())
