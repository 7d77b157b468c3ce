"""Cost of one macro step of the paper case, in microseconds.

    python benchmarks/bench_macro_step.py [--steps N] [--repeat R] [--json]

Builds the FMUs and paper_case.ssp into a temporary folder, then times, R times each
(median reported, minimum too):

* ``orchestrator``: the Gauss-Seidel loop of ``wmr_cosim.orchestrator`` (setup and
  initialization excluded), as ``wmr-cosim run`` uses it: the compiled loop where a C
  compiler is (``orchestrator/compiled.py``);
* ``orchestrator, Python loop``: the same with ``WMR_COSIM_LOOP=python``, what a user
  without a compiler gets;
* ``orchestrator jacobi``: the same with the Jacobi algorithm;
* ``orchestrator, no loader``: Gauss-Seidel on copies of the FMUs whose binary is
  pythonfmu's library itself, without the FMUs' loader in front: the loader's cost;
* ``fmpy minimal loop``: the same five FMUs stepped by a plain loop over fmpy's
  ``FMU2Slave`` methods (setReal / doStep / getReal per element and step), the
  baseline a user would write;
* ``in-process``: the loop of Fig. 3 from the core math, no FMUs.

The machine's load changes the figures; compare numbers from one invocation.
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _paper_case(folder):
    from wmr_cosim.components.build import build_all
    from wmr_cosim.ssp.paper_case import write_paper_case

    build_all(folder)
    return write_paper_case(folder).path


def _without_loader(ssp, folder):
    """A copy of ``ssp`` whose FMUs load pythonfmu's library directly (Python hosts only)."""
    import zipfile

    def strip(fmu_bytes):
        import io

        out = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as z, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as w:
            names = z.namelist()
            real = {n for n in names if n.endswith("_pythonfmu.so")}
            for n in names:
                if n in real or n == "resources/wmr_cosim_loader.json":
                    continue
                data = z.read(n)
                if n.startswith("binaries/linux64/") and n.endswith(".so"):
                    data = z.read(n[:-3] + "_pythonfmu.so")
                w.writestr(n, data)
        return out.getvalue()

    target = Path(folder) / "no_loader.ssp"
    with zipfile.ZipFile(ssp) as z, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as w:
        for n in z.namelist():
            data = z.read(n)
            w.writestr(n, strip(data) if n.endswith(".fmu") else data)
    return target


def time_orchestrator(ssp, steps, algorithm, loop=""):
    import os

    os.environ["WMR_COSIM_LOOP"] = loop
    from wmr_cosim.orchestrator.master import Execution
    from wmr_cosim.orchestrator.simulate import resolve_settings
    from wmr_cosim.orchestrator.system import load_system
    from wmr_cosim.ssp.read import open_ssp

    with open_ssp(ssp) as package:
        system = load_system(package)
        s = resolve_settings(system, stop_time=steps * 0.1, algorithm=algorithm)
        ex = Execution(system, s.step_size, s.start_time, s.stop_time, s.algorithm, s.order)
        try:
            ex.setup()
            ex.initialize()
            t0 = time.perf_counter()
            ex.run()
            return (time.perf_counter() - t0) / steps * 1e6
        finally:
            ex.close()


def time_fmpy_minimal(ssp, steps):
    """Five FMU2Slave instances wired as Fig. 3, stepped by the most direct fmpy code."""
    from wmr_cosim.orchestrator.simulate import resolve_settings
    from wmr_cosim.orchestrator.slave import FmiLog, FmuSlave
    from wmr_cosim.orchestrator.system import load_system
    from wmr_cosim.ssp.read import open_ssp

    with open_ssp(ssp) as package:
        system = load_system(package)
        order = resolve_settings(system).order
        log, slaves = FmiLog(), {}
        try:
            for e in system.elements:
                s = FmuSlave(e.name, e.fmu_path, e.md, log)
                s.instantiate()
                s.fmu.setupExperiment(startTime=0.0)
                s.fmu.enterInitializationMode()
                if e.parameters:
                    s.set_values(e.parameters)
                s.fmu.exitInitializationMode()
                slaves[e.name] = s
            vr = {e.name: {v.name: v.valueReference for v in e.md.modelVariables} for e in system.elements}
            outputs = {e.name: [vr[e.name][o] for o in e.outputs] for e in system.elements}
            feeds = {}
            for link in system.links:
                feeds.setdefault(link.target[0], []).append((vr[link.target[0]][link.target[1]], link.source))
            values = {e.name: dict(zip(e.outputs, slaves[e.name].fmu.getReal(outputs[e.name])))
                      for e in system.elements}
            out_names = {e.name: e.outputs for e in system.elements}
            t0 = time.perf_counter()
            for k in range(steps):
                t = k * 0.1
                for name in order:
                    fmu = slaves[name].fmu
                    if name in feeds:
                        fmu.setReal([v for v, _ in feeds[name]], [values[s][o] for _, (s, o) in feeds[name]])
                    fmu.doStep(t, 0.1)
                    values[name] = dict(zip(out_names[name], fmu.getReal(outputs[name])))
            return (time.perf_counter() - t0) / steps * 1e6
        finally:
            for s in slaves.values():
                s.close()


def time_in_process(steps):
    from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop

    t0 = time.perf_counter()
    simulate_closed_loop(paper_case_setup(), steps * 0.1, 0.1)
    return (time.perf_counter() - t0) / steps * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=12000, help="macro steps per run (default: the paper case)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per loop; the median is reported")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        ssp = _paper_case(Path(folder))
        bare = _without_loader(ssp, folder)
        loops = {
            "orchestrator gauss-seidel": lambda: time_orchestrator(ssp, args.steps, "gauss-seidel"),
            "orchestrator, no loader": lambda: time_orchestrator(bare, args.steps, "gauss-seidel"),
            "orchestrator, Python loop": lambda: time_orchestrator(ssp, args.steps, "gauss-seidel", "python"),
            "orchestrator jacobi": lambda: time_orchestrator(ssp, args.steps, "jacobi"),
            "fmpy minimal loop": lambda: time_fmpy_minimal(ssp, args.steps),
            "in-process (no FMUs)": lambda: time_in_process(args.steps),
        }
        figures = {}
        for name, loop in loops.items():
            samples = [loop() for _ in range(args.repeat)]
            figures[name] = {"median_us": statistics.median(samples), "min_us": min(samples)}
    if args.json:
        print(json.dumps({"steps": args.steps, "repeat": args.repeat, "us_per_macro_step": figures}, indent=2))
    else:
        print(f"us per macro step, paper case, {args.steps} steps, median (min) of {args.repeat} runs")
        for name, f in figures.items():
            print(f"  {name:28s} {f['median_us']:7.1f} ({f['min_us']:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
