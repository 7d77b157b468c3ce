"""``wmr-cosim build``: the four FMUs and the paper-case SSP into a folder."""

from . import add_command
from ..fileio import ensure_output_dir

__all__ = ["add_commands"]


def add_commands(subparsers):
    p = add_command(
        subparsers, "build", build,
        help="build the FMUs and the paper-case SSP",
        description="Build the four FMI 2.0 co-simulation FMUs wmr_plant, wmr_pifc, wmr_planner, "
        "wmr_disturbance with pythonfmu into --out, and the SSP 1.0 archive paper_case.ssp of the "
        "system of Fig. 3 holding them, and next to each FMU its reference results as the FMI "
        "cross-check rules keep them (<model>_in.csv, <model>_ref.csv, <model>_ref.opt). Files that "
        "are up to date are kept.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--force", action="store_true", help="rebuild even what is up to date")


def build(args):
    from ..components.build import build_all
    from ..components.reference import write_reference_results
    from ..ssp.intelligent_space import write_intelligent_space
    from ..ssp.paper_case import write_paper_case

    out = ensure_output_dir(args.out)
    results = build_all(out, force=args.force)
    results += write_reference_results(out, force=args.force)
    results.append(write_paper_case(out, force=args.force))
    results.append(write_intelligent_space(out, force=args.force))
    for result in results:
        print(f"{'wrote' if result.built else 'up to date'} {result.path}")
    return 0
