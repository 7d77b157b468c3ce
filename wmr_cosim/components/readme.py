"""Keep the interface tables in the components' READMEs equal to their ``VARIABLES``.

``python -m wmr_cosim.components.readme`` rewrites the table between the markers of
each ``<name>_fmu/README.md``; a test fails when a table is out of date.
"""

import importlib
import re
import sys
from pathlib import Path

from .interface import interface_table

__all__ = ["BEGIN", "END", "readme_path", "expected_readme", "main"]

BEGIN = "<!-- interface table: generated from interface.py by `python -m wmr_cosim.components.readme` -->"
END = "<!-- end of interface table -->"
NAMES = ("plant", "pifc", "planner", "disturbance")


def readme_path(name):
    return Path(__file__).resolve().parent / f"{name}_fmu" / "README.md"


def expected_readme(name):
    """The README of component ``name`` with its interface table regenerated."""
    interface = importlib.import_module(f"wmr_cosim.components.{name}_fmu.interface")
    text = readme_path(name).read_text()
    table = f"{BEGIN}\n{interface_table(interface.VARIABLES)}{END}"
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise ValueError(f"{readme_path(name)} has no interface table markers")
    return pattern.sub(lambda _: table, text)


def main(argv=None):
    for name in NAMES:
        readme_path(name).write_text(expected_readme(name))
        print(f"updated {readme_path(name)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
