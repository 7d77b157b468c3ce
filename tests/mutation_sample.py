"""A seeded random sample of mutmut's mutants per package, and a mutation run of it (docs/mutation.md).

Usage, from the repository root, once mutmut has made the mutants (``mutants/`` exists)::

    python tests/mutation_sample.py [--seed 13] [--run] PATTERN=N [PATTERN=N ...]

``PATTERN`` is a shell pattern of mutant names (``wmr_cosim.ssp.*``); ``N`` the sample size
(``all``: every mutant). The mutants are listed by ``mutmut results --all true``, sorted by name,
and each pattern's sample drawn with ``random.Random(f"{seed} {PATTERN}")``, so the same seed,
patterns and source give the same names. The names are written to ``mutants/mutation_sample.txt``
(one a line, which ``tests/mutation_score.py`` reads) and printed; ``--run`` then passes them to
``mutmut run --max-children 1``.
"""

import argparse
import fnmatch
import random
import subprocess
import sys
from pathlib import Path

SAMPLE_FILE = Path("mutants") / "mutation_sample.txt"


def mutant_names():
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], capture_output=True,
                         text=True, check=True).stdout
    return sorted({line.strip().rpartition(": ")[0] for line in out.splitlines() if "__mutmut_" in line})


def sample(names, pattern, size, seed):
    matching = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
    if size == "all" or int(size) >= len(matching):
        return matching
    return sorted(random.Random(f"{seed} {pattern}").sample(matching, int(size)))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", default="13")
    parser.add_argument("--run", action="store_true", help="run mutmut on the sample (one child)")
    parser.add_argument("scopes", nargs="+", metavar="PATTERN=N")
    args = parser.parse_args(argv)
    names = mutant_names()
    chosen = []
    for scope in args.scopes:
        pattern, _, size = scope.rpartition("=")
        picked = sample(names, pattern, size, args.seed)
        print(f"{pattern}: {len(picked)} of {sum(fnmatch.fnmatchcase(n, pattern) for n in names)}", file=sys.stderr)
        chosen += [n for n in picked if n not in chosen]
    SAMPLE_FILE.write_text("".join(n + "\n" for n in chosen))
    print("\n".join(chosen))
    if args.run:
        return subprocess.run([str(Path(sys.executable).with_name("mutmut")), "run", "--max-children", "1",
                               *chosen]).returncode
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
