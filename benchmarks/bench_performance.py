"""The performance of a run beside its peers, in one table: loops, whole processes, scaling.

    python benchmarks/bench_performance.py [--repeat R] [--rounds P] [--skip-processes] [--json]

Builds the FMUs, paper_case.ssp and a system of two robots (the paper case twice, ten elements,
in one SSP) into a temporary folder, then prints, each figure the median and the minimum of R
runs:

1. **Loops**, the paper case's 12 000 macro steps, set-up excluded unless said: wall seconds,
   µs per macro step and the ratio to ours (Gauss-Seidel, compiled loop):
   the in-process floor (the core math, no FMUs); ours, Gauss-Seidel with the compiled loop,
   the Python loop (what a user without a C compiler gets), without the FMUs' loader in front
   of pythonfmu, and Jacobi; a minimal loop over fmpy's ``FMU2Slave``; fmpy's own
   ``fmpy.ssp.simulation.simulate_ssp`` (set-up included: it has no other entry; it gives
   every input 0 before the first exchange, so its run differs from the paper case and its
   planner's divergence bound is raised for it to finish); libcosim (``simulate_until``),
   ecos (``step``) and OMSimulator's Python API (``simulate``, in a process of its own, where
   ``WMR_COSIM_HOSTS`` names ``../shared/hosts``) on the same archive.
2. **Whole processes** (:mod:`bench_process`, P rounds): what a user waits for, with the peers'.
3. **Scaling**: ours at 120, 1200 and 12 000 s of the paper case and of the two robots; the
   cost per macro step and per element-step should stay flat (linear growth in stop time and
   in the number of instances).

The machine's load moves every figure; compare the figures of one invocation.  Results, with
the machine they came from: benchmarks/notes/performance.md.
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_macro_step as loops  # noqa: E402
import bench_process as processes  # noqa: E402

STEPS = 12_000
H = 0.1


def two_robots(folder):
    """The paper case twice in one SSP (elements ``a_...`` and ``b_...``): ten FMU instances."""
    from wmr_cosim.ssp.paper_case import PAPER_CASE
    from wmr_cosim.ssp.systems import replicated, write_system

    return write_system(replicated(PAPER_CASE, ("a", "b"), "two_robots.ssp", "two_robots"), folder).path


def time_fmpy_simulate_ssp(ssp, steps):
    """fmpy's SSP simulation, set-up included, with the SSP's parameter bindings given as its parameter set."""
    import zipfile

    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, read_ssd, read_ssv

    ssd = read_ssd(str(ssp))
    parameters = []
    with tempfile.TemporaryDirectory() as folder:
        zipfile.ZipFile(ssp).extractall(folder)
        for element in ssd.system.elements:
            for p in read_ssv(os.path.join(folder, "resources", f"{element.name}.ssv")).parameters:
                p.name = f"{element.name}.{p.name}"  # fmpy finds a component's parameters by its path
                # its inputs start at 0 (the robot at the origin): a bound the outer loop then never meets
                if p.name == "planner.max_tracking_error":
                    p.value = 1e9
                parameters.append(p)
    parameter_set = ParameterSet(version="1.0", name="all", parameters=parameters)
    t0 = time.perf_counter()
    simulate_ssp(str(ssp), stop_time=steps * H, step_size=H, parameter_set=parameter_set)
    return (time.perf_counter() - t0) / steps * 1e6


def time_libcosim(ssp, steps):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp))
    t0 = time.perf_counter()
    assert execution.simulate_until(round(steps * H * 1e9))
    return (time.perf_counter() - t0) / steps * 1e6


def time_ecos(ssp, steps):
    import ecospy
    from wmr_cosim.ssp.paper_case import PARAMETER_SET

    ecospy.EcosLib.set_log_level("warn")
    with ecospy.EcosSimulation(ssp_path=str(ssp), step_size=H) as sim:
        sim.init(parameter_set=PARAMETER_SET)
        t0 = time.perf_counter()
        sim.step(steps)
        elapsed = time.perf_counter() - t0
        sim.terminate()
    return elapsed / steps * 1e6


# OMSimulator's Python API in a process of its own (its library beside fmpy's in one process is not what a
# user has): prints the µs per macro step of simulate().
OMSIMULATOR = """
import sys, time
from OMSimulator import SSP
instance = SSP(sys.argv[1]).instantiate()
instance.setResultFile(sys.argv[3])
instance.setStopTime(int(sys.argv[2]) * 0.1)
instance.setFixedStepSize(0.1)
instance.initialize()
t0 = time.perf_counter()
instance.simulate()
print((time.perf_counter() - t0) / int(sys.argv[2]) * 1e6)
instance.terminate()
instance.delete()
"""


def time_omsimulator(ssp, steps):
    import subprocess

    python_path = processes.omsimulator("python")
    env = {**os.environ, "PYTHONPATH": str(python_path)}
    with tempfile.TemporaryDirectory() as folder:
        done = subprocess.run([sys.executable, "-c", OMSIMULATOR, str(ssp), str(steps), str(Path(folder) / "oms.csv")],
                              env=env, cwd=folder, capture_output=True, text=True, check=True)
    return float(done.stdout.split()[-1])


def _stats(samples):
    return {"median": statistics.median(samples), "min": min(samples)}


def measure_loops(ssp, bare, repeat):
    variants = {
        "in-process floor (core math, no FMUs)": lambda: loops.time_in_process(STEPS),
        "ours, Gauss-Seidel, compiled loop": lambda: loops.time_orchestrator(ssp, STEPS, "gauss-seidel"),
        "ours, Gauss-Seidel, Python loop": lambda: loops.time_orchestrator(ssp, STEPS, "gauss-seidel", "python"),
        "ours, Gauss-Seidel, no loader": lambda: loops.time_orchestrator(bare, STEPS, "gauss-seidel"),
        "ours, Jacobi, compiled loop": lambda: loops.time_orchestrator(ssp, STEPS, "jacobi"),
        "fmpy FMU2Slave, minimal loop": lambda: loops.time_fmpy_minimal(ssp, STEPS),
        "fmpy simulate_ssp (set-up included)": lambda: time_fmpy_simulate_ssp(ssp, STEPS),
        "libcosim (libcosimpy)": lambda: time_libcosim(ssp, STEPS),
        "ecos (ecospy)": lambda: time_ecos(ssp, STEPS),
    }
    if processes.omsimulator("python"):
        variants["OMSimulator (its Python API)"] = lambda: time_omsimulator(ssp, STEPS)
    samples = {name: [] for name in variants}
    for _ in range(repeat):  # round-robin: a change of the machine's load touches every variant alike
        for name, run in variants.items():
            samples[name].append(run())
    return {name: _stats(s) for name, s in samples.items()}


def measure_scaling(ssp, two, repeat):
    rows = {}
    for label, archive, elements in (("paper case", ssp, 5), ("two robots", two, 10)):
        for stop in (120.0, 1200.0, 12_000.0):
            steps = round(stop / H)
            us = _stats([loops.time_orchestrator(archive, steps, "gauss-seidel") for _ in range(repeat)])
            rows[f"{label}, {stop:g} s"] = {"steps": steps, "elements": elements, **us}
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each loop (default 5)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the whole processes (default 3)")
    parser.add_argument("--skip-processes", action="store_true", help="only the loops and the scaling")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    report = {"machine": {"cpus": os.cpu_count(), "load_average": os.getloadavg(), "python": sys.version.split()[0]}}
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        ssp = loops._paper_case(folder)
        bare = loops._without_loader(ssp, folder)
        two = two_robots(folder)
        report["loops_us_per_step"] = measure_loops(ssp, bare, args.repeat)
        report["scaling_us_per_step"] = measure_scaling(ssp, two, max(3, args.repeat // 2))
        if not args.skip_processes:
            report["processes_s"] = processes.measure(folder, args.rounds)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"machine: {report['machine']['cpus']} cpus, load average {report['machine']['load_average'][0]:.2f}, "
          f"Python {report['machine']['python']}")
    figures = report["loops_us_per_step"]
    ours = figures["ours, Gauss-Seidel, compiled loop"]["median"]
    print(f"\n1. loops, paper case, {STEPS} macro steps, median (min) of {args.repeat}")
    print(f"   {'':42} {'wall s':>15} {'us per step':>17} {'x ours':>7}")
    for name, f in figures.items():
        print(f"   {name:42} {f['median'] * STEPS * 1e-6:7.3f} ({f['min'] * STEPS * 1e-6:5.3f}) "
              f"{f['median']:8.1f} ({f['min']:6.1f}) {f['median'] / ours:7.2f}")
    print("\n3. scaling, ours (Gauss-Seidel, compiled loop), median (min)")
    print(f"   {'':26} {'steps':>7} {'us per step':>17} {'us per element-step':>20}")
    for name, f in report["scaling_us_per_step"].items():
        print(f"   {name:26} {f['steps']:7d} {f['median']:8.1f} ({f['min']:6.1f}) {f['median'] / f['elements']:20.2f}")
    if "processes_s" in report:
        print(f"\n2. whole processes, median (min) of {args.rounds} rounds")
        processes.print_table(report["processes_s"], args.rounds, indent="   ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
