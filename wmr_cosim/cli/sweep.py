"""``wmr-cosim sweep``: an SSP (by default the paper case) over a grid, ranges or Monte Carlo draws, on Dask."""

import signal
import sys
from pathlib import Path

from . import add_command
from ..archive import parse_limits
from ..numerals import count, finite_number

__all__ = ["add_commands"]


def add_commands(subparsers):
    p = add_command(
        subparsers, "sweep", sweep,
        help="run an SSP (default: the paper case) over many parameter values on Dask; write DIR/sweep.csv",
        description="Co-simulate the system of an SSP over a table of parameter values: a grid (--grid, --range; "
        "several combine as their outer product) and/or Monte Carlo draws around the nominal values (--monte-carlo, "
        "--samples, --seed; several parameters are drawn independently). Without --scheduler a local Dask cluster "
        "of worker processes runs them (one per core, or --workers); with it, the cluster of that scheduler (every "
        "worker must reach the SSP at the same path). Writes DIR/sweep.csv (one row per run: the parameters, "
        "status ok/diverged/failed with the reason, and the metrics), DIR/sweep.json and the figures. The same "
        "seed gives the same table whatever the number of workers. Exit status: 0 done (whatever the runs' "
        "statuses), 2 bad input, 128 + the signal number when stopped (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP: the "
        "finished rows are kept; --resume continues), 1 internal fault.",
    )
    p.add_argument("ssp", nargs="?", metavar="SSP", help="an .ssp archive, a folder with SystemStructure.ssd, "
                   "or an .ssd file (default: the paper case, built into DIR/fmus if needed)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--grid", action="append", default=[], metavar="ELEMENT.PARAMETER=V1,V2,...",
                   help="sweep a parameter over these values; repeatable (outer product)")
    p.add_argument("--range", dest="ranges", action="append", default=[], metavar="ELEMENT.PARAMETER=START:STOP:COUNT",
                   help="sweep a parameter over COUNT evenly spaced values from START to STOP; repeatable")
    p.add_argument("--monte-carlo", action="append", default=[],
                   metavar="ELEMENT.PARAMETER=normal:REL_SD|uniform:REL_HALF_WIDTH",
                   help="draw a parameter around its nominal value: nominal (1 + REL_SD z), z standard normal, or "
                   "nominal (1 + W u), u uniform on [-1, 1]; repeatable (independent draws)")
    p.add_argument("--samples", type=count, metavar="N", help="number of Monte Carlo samples")
    p.add_argument("--seed", type=count, default=0, metavar="S", help="seed of the Monte Carlo draws (default 0)")
    p.add_argument("--stop-time", type=finite_number, metavar="T", help="stop time in s (default: the SSP's)")
    p.add_argument("--step", type=finite_number, metavar="H", help="communication step in s (default: the SSP's)")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), help="master algorithm (default: the SSP's, "
                   "else gauss-seidel)")
    p.add_argument("--order", metavar="E1,E2,...", help="Gauss-Seidel stepping order, every element once")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="ELEMENT.PARAMETER=VALUE",
                   help="override a parameter in every run; repeatable")
    p.add_argument("--bound", type=finite_number, default=None, metavar="B",
                   help="a run whose signal's magnitude exceeds B has diverged (default 1e6)")
    p.add_argument("--workers", type=count, metavar="N", help="worker processes of the local cluster "
                   "(default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786) to run on instead "
                   "of a local cluster; 'synchronous': in this process, one run after the other")
    p.add_argument("--resume", action="store_true", help="keep the rows of an interrupted sweep of the same plan "
                   "in DIR and run only the others")
    p.add_argument("--batch", type=count, metavar="N", help="runs per Dask task (default: the runs over 8 tasks "
                   "per worker, 1 to 32)")
    p.add_argument("--worst", type=count, default=5, metavar="K", help="runs drawn over the nominal one in "
                   "sweep_worst.png (default 5; 0: none)")
    p.add_argument("--unpack-limits", metavar="member=SIZE,total=SIZE,ratio=R",
                   help="bounds on unpacking the SSP archive and each FMU (as for run)")
    p.add_argument("--no-plots", action="store_true", help="do not write the figures")
    p.add_argument("--quiet", action="store_true", help="print only errors")


def _progress_bar(enabled):
    """``(update(done, total), close())`` of a progress bar over the whole sweep on a terminal; no-ops otherwise."""
    if not enabled:
        return None, lambda: None
    bars = []

    def update(done, total):
        if not bars:  # made at the first report, once the total is known
            from tqdm import tqdm

            bars.append(tqdm(total=total, unit="run", file=sys.stderr, mininterval=0.5, desc="sweep"))
        bars[0].update(done - bars[0].n)

    return update, lambda: bars and bars[0].close()


def sweep(args):
    from ..orchestrator.interrupt import StopSignals

    # SIGINT, SIGTERM and SIGHUP stop the sweep: what is in flight is cancelled, the finished rows are kept.
    with StopSignals((signal.SIGINT, signal.SIGTERM, signal.SIGHUP)) as stop:
        return _sweep(args, stop)


def _sweep(args, stop):
    from ..fileio import ensure_output_dir
    from ..orchestrator.master import DEFAULT_BOUND
    from ..sweep import SweepInterrupted
    from ..sweep import sweep as run_sweep

    limits = parse_limits(args.unpack_limits) if args.unpack_limits is not None else None
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    if args.ssp:
        ssp = Path(args.ssp)
    else:
        from .run import _paper_case

        ssp = _paper_case(ensure_output_dir(args.out), True)
    order = [s.strip() for s in args.order.split(",")] if args.order else None
    progress, close_progress = _progress_bar(not args.quiet and sys.stderr.isatty())
    try:
        table = run_sweep(ssp, out=args.out, grid=args.grid, ranges=args.ranges, monte_carlo=args.monte_carlo,
                          samples=args.samples, seed=args.seed, stop_time=args.stop_time, step_size=args.step,
                          algorithm=args.algorithm, order=order, overrides=args.overrides,
                          bound=args.bound if args.bound is not None else DEFAULT_BOUND, workers=args.workers,
                          scheduler=args.scheduler, resume=args.resume, batch_size=args.batch,
                          plots=not args.no_plots, worst=args.worst, progress=progress, say=say, limits=limits,
                          stop=stop)
    except SweepInterrupted as e:
        close_progress()
        print(f"wmr-cosim sweep: interrupted ({e.signal_name}): {len(e.table)} of {e.total} runs finished, kept in "
              f"{Path(args.out) / 'sweep.csv'}; --resume runs the others", file=sys.stderr)
        return e.exit_status
    close_progress()
    counts = table["status"].value_counts()
    say(f"{len(table)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in ("ok", "diverged", "failed")))
    return 0
