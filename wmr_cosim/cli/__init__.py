"""The ``wmr-cosim`` command line: one module per group of subcommands, this one only dispatches.

Exit status: 0 success; 1 internal fault (a bug: the traceback is printed);
2 user error (bad file, flag or parameter: one line on stderr); 3 the simulation
failed (a diverging loop, a component that stopped), also one line; 128 + the signal
number when stopped by a signal (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).
"""

import argparse
import atexit
import os
import sys
import traceback

from ..core.errors import SimulationError, UserError

__all__ = ["main", "console", "build_parser", "add_command", "EXIT_OK", "EXIT_INTERNAL", "EXIT_USER", "EXIT_SIMULATION",
           "EXIT_INTERRUPTED"]

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USER = 2
EXIT_SIMULATION = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT; SIGTERM gives 143 and SIGHUP 129 (wmr_cosim.orchestrator.interrupt)

# Subcommand modules, each with ``add_commands(subparsers)``.
_COMMAND_MODULES = ("build", "run", "design", "validate", "sweep")


class ArgumentParser(argparse.ArgumentParser):
    """argparse with usage errors on one line and exit status 2."""

    def error(self, message):
        self.exit(EXIT_USER, f"{self.prog}: error: {message} (see --help)\n")


def add_command(subparsers, name, func, help, description=None):
    """Register subcommand ``name`` running ``func(args)``; return its parser for the options."""
    p = subparsers.add_parser(name, help=help, description=description or help)
    p.set_defaults(func=func, command=name)
    return p


def build_parser():
    parser = ArgumentParser(
        prog="wmr-cosim",
        description="PI-fuzzy tracking control of a wheeled mobile robot as FMI co-simulation components.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"wmr-cosim {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=ArgumentParser)
    import importlib

    for name in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").add_commands(sub)
    return parser


def main(argv=None):
    """Entry point of the ``wmr-cosim`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help(sys.stderr)
        return EXIT_USER
    try:
        status = args.func(args)
    except UserError as e:
        print(f"wmr-cosim {args.command}: error: {e}", file=sys.stderr)
        return EXIT_USER
    except SimulationError as e:
        print(f"wmr-cosim {args.command}: simulation failed: {e}", file=sys.stderr)
        return EXIT_SIMULATION
    except KeyboardInterrupt as e:  # Ctrl-C, or a RunInterrupted (SIGINT, SIGTERM, SIGHUP): 128 + signal
        where = f" at t = {e.time:g} s" if getattr(e, "time", None) is not None else ""
        kept = "; the results so far are in results.partial.csv" if getattr(e, "partial", None) is not None else ""
        print(f"wmr-cosim {args.command}: interrupted ({getattr(e, 'signal_name', 'SIGINT')}){where}{kept}",
              file=sys.stderr)
        return getattr(e, "exit_status", EXIT_INTERRUPTED)
    except BrokenPipeError:
        return EXIT_OK
    except Exception:
        traceback.print_exc()
        print(f"wmr-cosim {args.command}: internal error (this is a bug; the traceback is above)", file=sys.stderr)
        return EXIT_INTERNAL
    return EXIT_OK if status is None else status


def console():
    """The ``wmr-cosim`` process: :func:`main`, then an exit that tears no native library down.

    Once everything is written, the exit handlers run (temporary folders go) and the streams
    are flushed; then the process ends with ``os._exit``.  A normal interpreter exit would
    also run the finalizers of the native libraries loaded (OpenBLAS's thread pool, the
    FMUs' pythonfmu library), which the results do not need: the process once aborted
    there in about one run in three on a terminal ("corrupted double-linked list"), after the
    run had succeeded, from pythonfmu's library releasing its state twice at exit.  The FMUs'
    loader now prevents that (README, "Aborts at exit"), and for an FMU without one the
    orchestrator's exit function does (wmr_cosim.orchestrator.slave).
    """
    status = main()
    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe: nothing more to say
                pass
        os._exit(status)
