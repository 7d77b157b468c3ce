"""What a user waits for: whole processes on the paper case, ours and the peers', side by side.

    python benchmarks/bench_process.py [--repeat R] [--out DIR] [--json]

Builds the FMUs and paper_case.ssp into DIR (default: a temporary folder), warms the user's
cache (unpacked FMUs, the compiled loop: every later process of the user finds them), then
times R rounds, each command once per round in turn (median and minimum reported):

* ``import numpy, fmpy``: the floor of any process of ours;
* ``run --no-plots, 0.1 s``: one macro step, i.e. the fixed cost of a run;
* ``run --no-plots``: the paper case, 1200 s;
* ``run``: the same with its four figures;
* ``libcosim``: libcosimpy running the archive (a Python process driving libcosim's C++), 1200 s;
* ``ecos``: ecos's command-line executable (C++, no Python but the FMUs' loaders bring), 1200 s;
* ``OMSimulator``: OMSimulator's command line (C++, likewise), 1200 s, where ``WMR_COSIM_HOSTS``
  names a folder with ``bin/OMSimulator`` (``../shared/hosts``);
* ``design``, ``sensitivity --param k_p --input reference``, ``tune`` (the paper's loop): the
  design tools.

Each process runs with ``PYTHONDONTWRITEBYTECODE`` unset, as a user's does.  The machine's
load moves every figure; compare figures of one invocation.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LIBCOSIM = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(sys.argv[1])  # its step from the archive's OSP annotation
assert execution.simulate_until(round(float(sys.argv[2]) * 1e9))
"""


def _ecos_command(ssp, folder):
    """The ecos executable of the installed ecospy wheel, copied runnable into ``folder``; or None."""
    try:
        import ecospy
    except ImportError:
        return None, None
    shipped = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not shipped.exists():
        return None, None
    executable = Path(folder) / "ecos"
    shutil.copyfile(shipped, executable)
    executable.chmod(0o755)
    libraries = sorted({str(p.parent) for p in Path(ecospy.__file__).parent.rglob("libecos*.so*")})
    env = {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": os.pathsep.join(libraries)}
    from wmr_cosim.ssp.paper_case import PARAMETER_SET

    command = [str(executable), "simulate", "--path", str(ssp), "--stepSize", "0.1", "--stopTime", "1200",
               "--parameterSet", PARAMETER_SET, "-l", "warn"]
    return command, env


def _commands(ssp, out, folder):
    python = sys.executable
    run = [python, "-m", "wmr_cosim", "run", str(ssp), "--out", str(out), "--quiet"]
    commands = {
        "import numpy, fmpy": ([python, "-c", "import numpy, fmpy.fmi2"], None),
        "run --no-plots, 0.1 s": (run + ["--no-plots", "--stop-time", "0.1"], None),
        "run --no-plots": (run + ["--no-plots"], None),
        "run": (run, None),
        "libcosim": ([python, "-c", LIBCOSIM, str(ssp), "1200"], None),
        "design": ([python, "-m", "wmr_cosim", "design", "--out", str(Path(folder) / "design")], None),
        "sensitivity": ([python, "-m", "wmr_cosim", "sensitivity", "--param", "k_p", "--input", "reference",
                         "--out", str(Path(folder) / "sens")], None),
        "tune": ([python, "-m", "wmr_cosim", "tune", "--beta", "4", "--t-sigma", "1", "--k-p", "1", "--h", "0.1",
                  "--b-e", "0.3"], None),
    }
    ecos, env = _ecos_command(ssp, folder)
    if ecos:
        commands["ecos"] = (ecos, env)
    oms = omsimulator("bin/OMSimulator")
    if oms:
        commands["OMSimulator"] = ([str(oms), "--stopTime=1200", f"--resultFile={Path(folder) / 'oms.csv'}", str(ssp)],
                                   None)
    return commands


def omsimulator(member):
    """``member`` of the folder ``WMR_COSIM_HOSTS`` names (OMSimulator's bin/OMSimulator or python/), or None."""
    hosts = os.environ.get("WMR_COSIM_HOSTS")
    path = Path(hosts) / member if hosts else None
    return path if path is not None and path.exists() else None


def _time(command, env, cwd):
    environment = dict(env if env is not None else os.environ)
    environment.pop("PYTHONDONTWRITEBYTECODE", None)
    start = time.perf_counter()
    done = subprocess.run(command, env=environment, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command[:4])} ... failed: {done.stderr[-500:]}")
    return elapsed


def measure(folder, rounds):
    """Build the paper case into ``folder`` if needed, warm the caches, then time ``rounds`` rounds of every
    command: ``{name: {"median_s", "min_s"}}``."""
    from wmr_cosim.components.build import build_all
    from wmr_cosim.ssp.paper_case import write_paper_case

    folder = Path(folder)
    build_all(folder)
    ssp = write_paper_case(folder).path
    commands = _commands(ssp, folder / "run", folder)
    for name, (command, env) in commands.items():  # warm the cache and the disk once
        _time(command, env, folder)
    samples = {name: [] for name in commands}
    for _ in range(rounds):
        for name, (command, env) in commands.items():
            samples[name].append(_time(command, env, folder))
    return {name: {"median_s": statistics.median(s), "min_s": min(s)} for name, s in samples.items()}


def print_table(figures, rounds, indent="  "):
    print(f"{indent}whole process, paper case, median (min) of {rounds} rounds, s")
    for name, f in figures.items():
        print(f"{indent}  {name:24s} {f['median_s']:6.3f} ({f['min_s']:.3f})")
    floor = figures["import numpy, fmpy"]["median_s"]
    fixed = figures["run --no-plots, 0.1 s"]["median_s"]
    print(f"{indent}  fixed cost of a run beyond the imports of numpy and fmpy: {fixed - floor:.3f} s")
    for peer in ("libcosim", "ecos", "OMSimulator"):
        if peer in figures:
            ratio = figures["run --no-plots"]["median_s"] / figures[peer]["median_s"]
            print(f"{indent}  run --no-plots / {peer}: {ratio:.3f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    folder = args.out or Path(tempfile.mkdtemp(prefix="wmr_process_"))
    figures = measure(folder, args.repeat)
    if args.json:
        print(json.dumps({"repeat": args.repeat, "seconds": figures}, indent=2))
        return 0
    print_table(figures, args.repeat, indent="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
