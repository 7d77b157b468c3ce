"""``wmr-cosim build``: the four FMUs and the paper-case SSP into a folder, as FMI 2.0, FMI 3.0 or both."""

from . import add_command
from ..fileio import ensure_output_dir

__all__ = ["add_commands", "FMI_CHOICES"]

FMI_CHOICES = {"2": (2,), "3": (3,), "both": (2, 3)}


def add_commands(subparsers):
    p = add_command(
        subparsers, "build", build,
        help="build the FMUs and the paper-case SSP",
        description="Build the four co-simulation FMUs wmr_plant, wmr_pifc, wmr_planner, "
        "wmr_disturbance into --out, the archive paper_case.ssp of the system of Fig. 3 holding "
        "them, and next to each FMU its reference results as the FMI cross-check rules keep them "
        "(<model>_in.csv, <model>_ref.csv, <model>_ref.opt). --fmi 2 (the default): FMI 2.0 FMUs "
        "(pythonfmu) and an SSP 1.0 archive in --out; --fmi 3: FMI 3.0 FMUs (pythonfmu3) and an "
        "SSP 2.0 archive in the subfolder fmi3 of --out; --fmi both: both. Files that are up to "
        "date are kept.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--fmi", choices=sorted(FMI_CHOICES), default="2",
                   help="FMI version of the FMUs: 2 (into DIR), 3 (into DIR/fmi3) or both (default: 2)")
    p.add_argument("--force", action="store_true", help="rebuild even what is up to date")


def build(args):
    from ..components.build import FMI3_FOLDER, build_all
    from ..components.reference import write_reference_results
    from ..ssp.intelligent_space import write_intelligent_space
    from ..ssp.paper_case import write_paper_case

    out = ensure_output_dir(args.out)
    results = []
    for fmi in FMI_CHOICES[args.fmi]:
        folder = out if fmi == 2 else ensure_output_dir(out / FMI3_FOLDER)
        results += build_all(folder, force=args.force, fmi=fmi)
        results += write_reference_results(folder, force=args.force)
        results.append(write_paper_case(folder, force=args.force, fmi=fmi))
        results.append(write_intelligent_space(folder, force=args.force, fmi=fmi))
    for result in results:
        print(f"{'wrote' if result.built else 'up to date'} {result.path}")
    return 0
