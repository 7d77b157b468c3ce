"""``wmr-cosim build``: the FMUs and the systems' SSPs into a folder, as FMI 2.0, FMI 3.0 or both."""

import sys

from . import add_command
from ..fileio import ensure_output_dir

__all__ = ["add_commands", "FMI_CHOICES"]

FMI_CHOICES = {"2": (2,), "3": (3,), "both": (2, 3)}


def add_commands(subparsers):
    p = add_command(
        subparsers, "build", build,
        help="build the FMUs and the paper-case SSP",
        description="Build the six co-simulation FMUs wmr_plant, wmr_pifc, wmr_planner, "
        "wmr_disturbance, wmr_is_positioning and wmr_pedestrians into --out, the archives "
        "paper_case.ssp (the system of Fig. 3) and intelligent_space.ssp holding them, and next to "
        "each FMU its reference results as the FMI cross-check rules keep them (<model>_in.csv, "
        "<model>_ref.csv, <model>_ref.opt). Each FMU carries the Python interpreter its code runs on "
        "(about 3 MB), so that it runs in any host on any Linux x86-64 machine with glibc as new as "
        "this one's, Python installed or not; --machine-python builds the small FMUs (0.3 MB) that "
        "use the Python of the machine that runs them. --fmi 2 (the default): FMI 2.0 FMUs "
        "(pythonfmu) and SSP 1.0 archives in --out; --fmi 3: FMI 3.0 FMUs (pythonfmu3) and SSP 2.0 "
        "archives in the subfolder fmi3 of --out; --fmi both: both. Files that are up to date are "
        "kept.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--fmi", choices=sorted(FMI_CHOICES), default="2",
                   help="FMI version of the FMUs: 2 (into DIR), 3 (into DIR/fmi3) or both (default: 2)")
    p.add_argument("--force", action="store_true", help="rebuild even what is up to date")
    p.add_argument("--machine-python", action="store_true",
                   help="FMUs without an interpreter of their own: they use the Python 3.11+ (with its shared "
                        "library) of the machine that runs them")


def build(args):
    from ..components.build import FMI3_FOLDER, build_all
    from ..components.reference import write_reference_results
    from ..ssp.intelligent_space import write_intelligent_space
    from ..ssp.paper_case import write_paper_case

    out = ensure_output_dir(args.out)
    results, reasons = [], set()
    for fmi in FMI_CHOICES[args.fmi]:
        folder = out if fmi == 2 else ensure_output_dir(out / FMI3_FOLDER)
        fmus = build_all(folder, force=args.force, fmi=fmi, self_contained=not args.machine_python)
        results += fmus
        results += write_reference_results(folder, force=args.force)
        results.append(write_paper_case(folder, force=args.force, fmi=fmi))
        results.append(write_intelligent_space(folder, force=args.force, fmi=fmi))
        # why the FMUs are not what was asked (what they need, the reason after the FMU's name): one line for all
        reasons |= {("run only in hosts that run Python" if r.warning else "use the Python of the machine that runs "
                     "them", (r.warning or r.note).split(": ", 1)[1]) for r in fmus if r.warning or r.note}
    for result in results:
        kind = f" ({result.kind()})" if result.path.suffix == ".fmu" else ""
        print(f"{'wrote' if result.built else 'up to date'} {result.path}{kind}")
    for needs, reason in sorted(reasons):
        print(f"warning: the FMUs {needs}: {reason}", file=sys.stderr)
    return 0
