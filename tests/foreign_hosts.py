"""FMI hosts nobody on this project wrote: fmusim, the FMU Compliance Checker, OMSimulator.

They are found in the folder named by ``WMR_COSIM_HOSTS`` (``bin/`` with the programs,
``python/`` with OMSimulator's Python package; ``.ci/run`` points it at ``../shared/hosts``),
else on PATH.  A test that needs one skips, saying why, where it cannot be had.
"""

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PROGRAMS = {"fmusim": "fmusim", "fmuCheck": "fmuCheck.linux64", "OMSimulator": "OMSimulator"}
_WHERE = "set WMR_COSIM_HOSTS to a folder with bin/ and python/ as ../shared/hosts (.ci/run does)"


def hosts_folder():
    folder = os.environ.get("WMR_COSIM_HOSTS")
    return Path(folder) if folder else None


def program(name):
    """The path of host program ``name`` (a key of :data:`PROGRAMS`), or a skip saying why there is none."""
    file = PROGRAMS[name]
    folder = hosts_folder()
    if folder is not None and (folder / "bin" / file).is_file():
        return folder / "bin" / file
    found = shutil.which(file)
    if found is None:
        pytest.skip(f"{file} is neither in $WMR_COSIM_HOSTS/bin nor on PATH: {_WHERE}")
    return Path(found)


def omsimulator_python():
    """The folder holding OMSimulator's Python package, or a skip saying why there is none."""
    folder = hosts_folder()
    if folder is None or not (folder / "python" / "OMSimulator" / "__init__.py").is_file():
        pytest.skip(f"OMSimulator's Python package is not in $WMR_COSIM_HOSTS/python: {_WHERE}")
    return folder / "python"


def run(args, timeout=300, env=None, cwd=None):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)


def run_python(script, args, python_path, cwd, timeout=300):
    """``script`` (Python source) run by this interpreter in a fresh process with ``python_path`` first."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(python_path), os.environ.get("PYTHONPATH", "")])}
    return run([sys.executable, "-c", script, *args], timeout=timeout, env=env, cwd=cwd)


def read_csv(path, decimals=6):
    """A host's CSV file: ``(names, {time: row})``, the last row for each time (times rounded to ``decimals``).

    OMSimulator writes a row before and after each step at the same time; fmuCheck accumulates its time,
    so its times are a few ulps off the grid.
    """
    with open(path, newline="") as f:
        reader = csv.reader(f, skipinitialspace=True)
        names = next(reader)
        rows = {}
        for row in reader:
            if row:
                values = [float(x) for x in row]
                rows[round(values[0], decimals)] = values
    return names, rows


def largest_difference(a, b, columns=None):
    """The largest difference of the columns two host CSVs share (or ``columns``), at the times they share:
    ``(difference, time, column, number of common times)``."""
    names_a, rows_a = a
    names_b, rows_b = b
    columns = columns or [n for n in names_a[1:] if n in names_b[1:]]
    times = sorted(set(rows_a) & set(rows_b))
    assert times and columns, (names_a, names_b)
    ia = {n: names_a.index(n) for n in columns}
    ib = {n: names_b.index(n) for n in columns}
    worst = max((abs(rows_a[t][ia[n]] - rows_b[t][ib[n]]), t, n) for t in times for n in columns)
    return (*worst, len(times))
