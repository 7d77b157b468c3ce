"""``wmr-cosim validate``: check FMUs and SSP archives without running any FMU code."""

import sys

from . import EXIT_OK, EXIT_USER, add_command
from ..core.errors import UserError

__all__ = ["add_commands", "EXIT_PROBLEMS"]

EXIT_PROBLEMS = 1


def add_commands(subparsers):
    p = add_command(
        subparsers, "validate", validate,
        help="check FMUs and SSP archives without running them",
        description="Check FMUs (fmpy's validation; an FMI 2.0 co-simulation FMU with a linux64 binary; units; "
        "for this project's FMUs the interpreter loader) and SSP archives (the SSP 1.0 schemas, every source "
        "present, every FMU in it, every connection and parameter binding resolved against the FMUs' model "
        "descriptions, with causality, type and unit). No FMU code runs. Prints each problem as 'FILE: "
        "problem', or one 'FILE: OK' line per file. Exit status: 0 no problem; 1 problems found; 2 a path "
        "that does not exist or is not an FMU or SSP archive.",
    )
    p.add_argument("paths", nargs="*", metavar="PATH", default=["."],
                   help="an .fmu or .ssp file, or a folder: its .fmu and .ssp files (default: the current folder)")


def validate(args):
    from ..validation import artefacts
    from ..validation import validate as check

    status = EXIT_OK
    files = []
    for path in args.paths:
        try:
            files += artefacts(path)
        except UserError as e:
            print(f"wmr-cosim validate: error: {e}", file=sys.stderr)
            status = EXIT_USER
    for path in files:
        report = check(path)
        for problem in report.problems:
            print(f"{path}: {problem}")
        if not report.problems:
            print(f"{path}: OK ({report.summary})")
        elif status == EXIT_OK:
            status = EXIT_PROBLEMS
    return status
