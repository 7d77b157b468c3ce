"""``wmr-cosim build``: the four FMUs into a folder."""

from . import add_command
from ..fileio import ensure_output_dir

__all__ = ["add_commands"]


def add_commands(subparsers):
    p = add_command(
        subparsers, "build", build,
        help="build the FMUs wmr_plant, wmr_pifc, wmr_planner, wmr_disturbance",
        description="Build the four FMI 2.0 co-simulation FMUs with pythonfmu into --out. "
        "FMUs that are up to date are kept.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--force", action="store_true", help="rebuild even what is up to date")


def build(args):
    from ..components.build import build_all

    out = ensure_output_dir(args.out)
    for result in build_all(out, force=args.force):
        print(f"{'wrote' if result.built else 'up to date'} {result.path}")
    return 0
