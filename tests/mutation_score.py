"""The score of the last mutation run per package (docs/mutation.md).

Usage, from the repository root after ``mutmut run``::

    python tests/mutation_score.py [docs/mutation.md]

Reads ``mutmut results --all true`` and prints, per package, killed / survived / equivalent /
timeouts / crashed (mutmut's "segfault") / no tests and the score: killed (timeouts and crashes
included) over the non-equivalent mutants.
A survivor counts as equivalent when a section "### Equivalent..." of docs/mutation.md names it
(in backquotes, with or without its leading ``wmr_cosim.<package>.``). The survivors not named
there are listed.

When ``mutants/mutation_sample.txt`` exists (written by ``tests/mutation_sample.py``), only the
mutants it names are counted, and a package of which only a sample was drawn gets the score's
exact (Clopper-Pearson) 95 % interval: an estimate of the package's score that holds because the
sample is a uniform random one (a run stopped before its end is no such sample: no interval).
"""

import re
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

PACKAGES = ("wmr_cosim.core", "wmr_cosim.figures", "wmr_cosim.figures.run", "wmr_cosim.design", "wmr_cosim.ssp",
            "wmr_cosim.orchestrator")
SAMPLE_FILE = Path("mutants") / "mutation_sample.txt"


def package_of(name):
    """The longest of PACKAGES that holds mutant ``name``."""
    return max((p for p in PACKAGES if name.startswith(p + ".")), key=len, default=name.rsplit(".", 2)[0])


def interval(killed, alive):
    """The exact binomial 95 % interval of the score killed / (killed + alive)."""
    from scipy.stats import binomtest

    ci = binomtest(killed, killed + alive).proportion_ci(0.95, method="exact")
    return f"[{ci.low:.1%}, {ci.high:.1%}]"


def main(argv):
    doc = Path(argv[0] if argv else "docs/mutation.md")
    text = doc.read_text(encoding="utf-8") if doc.exists() else ""
    # every section headed "### Equivalent..." (one per group of packages)
    sections = [part.partition("\n## ")[0] for part in text.split("\n### ")[1:] if part.startswith("Equivalent")]
    named = set(re.findall(r"`([\w.ǁ]+__mutmut_\d+)`", "\n".join(sections)))
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], capture_output=True,
                         text=True, check=True).stdout
    sample = set(SAMPLE_FILE.read_text().split()) if SAMPLE_FILE.exists() else None
    counts = defaultdict(Counter)
    unexplained = []
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if not sep or "__mutmut_" not in name:
            continue
        if sample is not None and name not in sample:
            status = "not sampled"
        if status == "survived" and any(name == n or name.endswith("." + n) for n in named):
            status = "equivalent"
        elif status in ("survived", "no tests"):
            unexplained.append(f"{name}: {status}")
        counts[package_of(name)][status] += 1
    print(f"{'package':<24} {'killed':>7} {'survived':>8} {'equiv.':>7} {'timeout':>7} {'crashed':>7} {'no tests':>8} "
          f"{'score':>7}")
    for package, c in sorted(counts.items()):
        if c["not sampled"] == sum(c.values()):
            continue  # none of it in the sample
        killed = c["killed"] + c["timeout"] + c["segfault"]  # a crash of the tests' process detects it too
        live = c["survived"] + c["no tests"] + c["suspicious"]
        score = f"{killed / (killed + live):.1%}" if killed + live else "-"
        print(f"{package:<24} {c['killed']:>7} {c['survived']:>8} {c['equivalent']:>7} {c['timeout']:>7} "
              f"{c['segfault']:>7} {c['no tests']:>8} {score:>7}")
        if c["not checked"]:
            print(f"{'':<24} ({c['not checked']} not checked)")
        if c["not sampled"]:  # an estimate only where a random sample was drawn, not for a run cut short
            if killed + live:
                checked = sum(c.values()) - c["not sampled"] - c["not checked"]
                print(f"{'':<24} ({checked} of its {sum(c.values())} mutants checked: "
                      f"95 % interval of the score {interval(killed, live)})")
    for line in unexplained:
        print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
