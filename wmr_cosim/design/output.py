"""Result files of the design tools: CSV columns and PNG figures, written atomically.

The figures are drawn by :mod:`wmr_cosim.figures.design`; both kinds of file go through
:func:`wmr_cosim.fileio.atomic_write`, so a failed run never leaves a partial file.
"""

import csv
from pathlib import Path

import numpy as np

from ..core.errors import UserError
from ..fileio import atomic_write, ensure_output_dir

__all__ = ["write_columns_csv", "write_results"]


def write_columns_csv(path, columns):
    """Write ``columns`` (a dict name -> 1-D array, all of one length) as a CSV file.

    Numbers are written with 12 significant digits, so they read back to the
    precision of the computation that matters for the diagrams and the tests.
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    with atomic_write(path, "w", encoding="utf-8", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        w.writerows([f"{v:.12g}" for v in row] for row in data)
    return path


def write_results(out_dir, stem, columns, fig):
    """Create ``out_dir`` and write ``stem.csv`` (the columns) and ``stem.png`` (the figure) in it.

    Returns
    -------
    (csv_path, png_path) : tuple of pathlib.Path
    """
    from ..figures import save_figure  # matplotlib: imported by the figure's drawing anyway

    out = Path(ensure_output_dir(out_dir))
    try:
        return write_columns_csv(out / f"{stem}.csv", columns), save_figure(fig, out / f"{stem}.png")
    except OSError as e:  # a folder that cannot hold files: the user's to fix, not a bug
        raise UserError(f"--out {out}: cannot write {stem}.csv and {stem}.png there ({e.strerror})") from None
