"""Size and cost of the FMU state of each instance of the paper case, through fmpy.

    python benchmarks/bench_fmu_state.py [--seconds T] [--repeat R]

Builds the FMUs and paper_case.ssp into a temporary folder, runs the paper case with the
orchestrator to T seconds (default 300), then times for every instance (median over R
calls, in microseconds): fmi2GetFMUstate, fmi2SetFMUstate of a state of the same
instance (a roll-back), fmi2SerializeFMUstate (size and bytes) of a fresh state, and
fmi2DeSerializeFMUstate + fmi2SetFMUstate into an instance that was never initialized
(which builds the core objects from the state's parameters: for the planner that is
recomputing its reference path).  Results go to benchmarks/notes/fmu_state.md by hand.
"""

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _median_us(function, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        function()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args(argv)

    from wmr_cosim.components.build import build_all
    from wmr_cosim.orchestrator.master import Execution
    from wmr_cosim.orchestrator.simulate import resolve_settings
    from wmr_cosim.orchestrator.slave import FmuSlave
    from wmr_cosim.orchestrator.system import load_system
    from wmr_cosim.ssp.paper_case import write_paper_case
    from wmr_cosim.ssp.read import open_ssp

    with tempfile.TemporaryDirectory() as folder:
        build_all(folder)
        with open_ssp(write_paper_case(folder).path) as package:
            system = load_system(package)
            s = resolve_settings(system, stop_time=args.seconds)
            ex = Execution(system, s.step_size, s.start_time, s.stop_time, s.algorithm, s.order)
            fresh = []
            try:
                ex.setup()
                ex.initialize()
                ex.run()
                print(f"paper case at t = {args.seconds:g} s; median of {args.repeat} calls")
                print(f"{'instance':12} {'bytes':>6} {'get us':>8} {'set us':>8} {'serialize us':>13} "
                      f"{'deserialize+set fresh us':>25}")
                for e in system.elements:
                    fmu = ex.slaves[e.name].fmu
                    state = fmu.getFMUstate()
                    get = _median_us(lambda: fmu.freeFMUstate(fmu.getFMUstate()), args.repeat)
                    roll_back = _median_us(lambda: fmu.setFMUstate(state), args.repeat)
                    blob = fmu.serializeFMUstate(state)
                    serialize = _median_us(lambda: fmu.serializeFMUstate(fmu.getFMUstate()), args.repeat)
                    other = FmuSlave(e.name + "_fresh", e.fmu_path, e.md, ex.log)
                    other.instantiate()
                    fresh.append(other)

                    uninitialized = other.fmu.getFMUstate()

                    def into_fresh():
                        restored = other.fmu.deSerializeFMUstate(blob)
                        other.fmu.setFMUstate(restored)
                        other.fmu.freeFMUstate(restored)
                        other.fmu.setFMUstate(uninitialized)  # never initialized again, for the next call

                    load = _median_us(into_fresh, max(3, args.repeat // 20))
                    fmu.freeFMUstate(state)
                    other.fmu.freeFMUstate(uninitialized)
                    print(f"{e.name:12} {len(blob):6d} {get:8.1f} {roll_back:8.1f} {serialize:13.1f} {load:25.1f}")
            finally:
                for other in fresh:
                    other.close()
                ex.close()
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.exit(main())
