"""``wmr-cosim run``: co-simulate an SSP (by default the paper case) and write results and figures."""

import signal
import sys
import argparse
from pathlib import Path

from . import add_command
from ..archive import parse_limits
from ..core.errors import SimulationError
from ..fileio import ensure_output_dir
from ..numerals import finite_number
from ..orchestrator.algorithms import ALGORITHMS, DEFAULT_ALGORITHM

__all__ = ["add_commands"]


def add_commands(subparsers):
    p = add_command(
        subparsers, "run", run,
        help="co-simulate an SSP (default: the paper case) and write results.csv, summary.json and figures",
        description="Co-simulate the system of an SSP 1.0 archive (or a folder with SystemStructure.ssd) with "
        "the FMUs it contains. Without SSP the paper case is run: its FMUs and paper_case.ssp are built into "
        "DIR/fmus if needed. Writes DIR/results.csv (time, then <element>.<variable> for every output; "
        "--results npy or both for results.npy), "
        "DIR/summary.json and the paper's Figs. 7-10. Exit status: 0 done, 2 bad input, 3 the simulation "
        "failed (e.g. the loop diverged; DIR/failure.json says why), 1 internal fault.",
    )
    p.add_argument("ssp", nargs="?", metavar="SSP", help="an .ssp archive, a folder with SystemStructure.ssd, "
                   "or an .ssd file (default: the paper case)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--stop-time", type=finite_number, metavar="T", help="stop time in s (default: the SSP's DefaultExperiment)")
    p.add_argument("--step", type=finite_number, metavar="H", help="communication step in s (default: the SSP's master "
                   "annotation, else the sampling period h of the sampled elements)")
    p.add_argument("--algorithm", choices=tuple(ALGORITHMS),
                   help="master algorithm: " + "; ".join(f"{name}, {a.description}" for name, a in ALGORITHMS.items())
                   + f" (default: the SSP's, else {DEFAULT_ALGORITHM})")
    p.add_argument("--order", metavar="E1,E2,...", help="Gauss-Seidel stepping order, every element once "
                   "(default: derived from the connections: planner, controllers, then plant)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="ELEMENT.PARAMETER=VALUE",
                   help="override a parameter (or an input's start value) after the SSP's bindings; repeatable")
    p.add_argument("--bound", type=finite_number, default=None, metavar="B",
                   help="stop the run as diverged when a signal's magnitude exceeds B (default 1e6)")
    p.add_argument("--unpack-limits", metavar="member=SIZE,total=SIZE,ratio=R",
                   help="bounds on unpacking the SSP archive and each FMU: size of one member, of all members "
                   "of one archive, and expansion ratio of a member over 1 MiB (default member=512M,total=2G,"
                   "ratio=200; SIZE in bytes or with k, M, G)")
    p.add_argument("--in-process", action="store_true",
                   help="run the system from the core math of its components, without FMUs (same parameters, order "
                   "and columns)")
    p.add_argument("--results", choices=("csv", "npy", "both"), default="csv",
                   help="results file: results.csv, results.npy (a NumPy structured array, time first: np.load "
                   "gives what fmpy.util.plot_result draws and pandas.DataFrame takes), or both (default csv)")
    p.add_argument("--no-plots", action="store_true", help="do not write the figures")
    p.add_argument("--animate", nargs="?", const=ANIMATION_FRAMES, type=_frames, metavar="FRAMES",
                   help="also write animation.gif, the run as an animation (the robot, its trail and the people) "
                   f"in FRAMES frames, 2 to {MAX_FRAMES} (default {ANIMATION_FRAMES})")
    p.add_argument("--quiet", action="store_true", help="print only errors")


ANIMATION_FRAMES = 120
MAX_FRAMES = 5000


def _frames(text):
    """The number of frames of ``--animate``: a whole number from 2 to MAX_FRAMES."""
    try:
        frames = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of frames") from None
    if not 2 <= frames <= MAX_FRAMES:
        raise argparse.ArgumentTypeError(f"{frames} frames is not allowed: from 2 to {MAX_FRAMES}")
    return frames


def _listing(inputs):
    """``element.input, ...``; an element's run of more than four as its first and last and how many."""
    by_element = {}
    for element, name in inputs:
        by_element.setdefault(element, []).append(name)
    parts = []
    for element, names in by_element.items():
        if len(names) > 4:
            parts.append(f"{element}.{names[0]} ... {element}.{names[-1]} ({len(names)} inputs)")
        else:
            parts += [f"{element}.{name}" for name in names]
    return ", ".join(parts)


def _paper_case(out, quiet):
    from ..components.build import build_all
    from ..ssp.intelligent_space import write_intelligent_space
    from ..ssp.paper_case import write_paper_case

    fmus = out / "fmus"
    fmus.mkdir(exist_ok=True)
    results = build_all(fmus)
    paper = write_paper_case(fmus)
    results += [paper, write_intelligent_space(fmus)]  # the scenario beside it, for a run of its own
    if not quiet:
        for r in results:
            if r.built:
                print(f"built {r.path}")
    return paper.path


class _Progress:
    """A progress bar on a terminal; nothing otherwise."""

    def __init__(self, enabled):
        self.bar = None
        self.enabled = enabled

    def __call__(self, done, total):
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", file=sys.stderr, mininterval=0.5, leave=False,
                            desc="co-simulation")
        self.bar.update(done - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run(args):
    from ..orchestrator.interrupt import StopSignals

    # SIGINT, SIGTERM and SIGHUP stop a run at the next macro step and clean up like Ctrl-C.
    with StopSignals((signal.SIGINT, signal.SIGTERM, signal.SIGHUP)) as stop:
        return _run(args, stop)


def _run(args, stop):
    from ..orchestrator.interrupt import RunInterrupted, deferring
    from ..orchestrator.master import DEFAULT_BOUND
    from ..orchestrator.results import FAILURE, FORMATS, PARTIAL, RESULTS, RESULTS_NPY, SUMMARY, write_failure, write_results
    from ..orchestrator.simulate import simulate_ssp

    limits = parse_limits(args.unpack_limits) if args.unpack_limits is not None else None
    drawn = []  # what the figures may write, replaced with the results as one set
    if not args.no_plots or args.animate:
        from ..figures import run as run_figures  # the figures' names; matplotlib once the system is checked

        drawn = [*(() if args.no_plots else run_figures.FIGURES.values()),
                 *((run_figures.ANIMATION,) if args.animate else ())]
    out = ensure_output_dir(args.out, (RESULTS, RESULTS_NPY, SUMMARY, FAILURE, PARTIAL, *drawn))
    quiet = args.quiet
    ssp = Path(args.ssp) if args.ssp else _paper_case(out, quiet)
    order = [s.strip() for s in args.order.split(",")] if args.order else None
    say = (lambda *a: None) if quiet else print

    def on_ready(system, settings):
        if drawn:  # a bad SSP is refused without it (0.3 s), a broken install before the run, not after it
            import matplotlib.figure  # noqa: F401
        for w in system.warnings:
            print(f"warning: {w}", file=sys.stderr)
        if system.unconnected and not quiet:
            print(f"unconnected inputs (keep their start values): {_listing(system.unconnected)}", file=sys.stderr)
        steps = round((settings.stop_time - settings.start_time) / settings.step_size)
        how = "in process (core math, no FMUs)" if args.in_process else settings.algorithm
        say(f"{ssp}: {len(system.elements)} elements, {steps} steps of {settings.step_size:g} s, {how}"
            + (f", order {' '.join(settings.order)}" if ALGORITHMS[settings.algorithm].ordered else ""))

    progress = _Progress(enabled=not quiet and sys.stderr.isatty())
    try:
        result = simulate_ssp(ssp, stop_time=args.stop_time, step_size=args.step, algorithm=args.algorithm,
                              order=order, overrides=args.overrides,
                              bound=args.bound if args.bound is not None else DEFAULT_BOUND,
                              progress=progress, in_process=args.in_process, on_ready=on_ready, limits=limits,
                              stop=stop)
    except (SimulationError, RunInterrupted) as error:
        progress.close()
        if getattr(error, "partial", None) is not None:  # interrupted before the run began: nothing to report
            write_failure(error, out, ssp)
        raise
    progress.close()
    figures = []
    if drawn:
        def more():
            if not args.no_plots:
                figures.extend(run_figures.write_figures(result, out))
            if args.animate:
                figures.append(run_figures.write_animation(result, out / run_figures.ANIMATION,
                                                           frames=args.animate))
    # results.csv, the figures and summary.json replace the earlier ones together: a signal before the
    # last is written leaves all of them as they were, one during the renames takes effect after them.
    # While they are written a signal is only noted and acted on between two files (raised inside
    # matplotlib's drawing it came out as "Invalid bounding box", exit 1).
    def checkpoint():
        if stop.is_set():
            raise RunInterrupted(stop.signum)

    with deferring(stop):
        summary = write_results(result, out, ssp, in_process=args.in_process,
                                more=more if drawn else None,
                                checkpoint=checkpoint, results=args.results)
    checkpoint()  # a signal during the renames
    written = [*(out / name for name in FORMATS[args.results]), out / SUMMARY, *figures]
    say("wrote " + ", ".join(str(p) for p in written))
    if summary["final_distance_to_goal"] is not None:
        say(f"final distance to goal {summary['final_distance_to_goal']:.4f} m, tracking error max "
            f"{summary['max_tracking_error']:.4f} m, rms {summary['rms_tracking_error']:.4f} m")
    if summary["min_clearance"] is not None:
        c = summary["min_clearance"]
        say(f"closest approach {c['distance']:.3f} m, to {c['what']} at t = {c['time']:.1f} s")
    say(f"{summary['steps']} steps in {summary['wall_time_s']:.2f} s ({summary['us_per_step']:.1f} us per macro step)")
    return 0
