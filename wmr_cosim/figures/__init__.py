"""Every figure the project draws, in one style: the paper's run figures and the design diagrams.

* :mod:`.run`: Figs. 7-10 from a co-simulation run (``wmr-cosim run``);
* :mod:`.design`: the Fig. 5 diagrams and the sensitivity responses (``wmr-cosim design``).

Each figure function returns its :class:`matplotlib.figure.Figure`, drawn on a bare
figure (:func:`new_figure`: the Agg canvas, no display, no pyplot state), so that what
is drawn can be read back from the artists; :func:`save_figure` writes it as a PNG file
at :data:`DPI`, atomically, so that a failed run never leaves a partial file.
"""

from ..fileio import atomic_write

__all__ = ["DPI", "new_figure", "save_figure"]

DPI = 120  # of every PNG written


def new_figure(width, height, rows=1, cols=1, constrained=False):
    """A bare figure ``width`` x ``height`` inches with a ``rows`` x ``cols`` grid of axes: ``(fig, axes)``.

    ``axes`` is always 2-D (``axes[0, 0]`` for a single one); ``constrained`` lays the
    figure out with matplotlib's constrained layout.
    """
    from matplotlib.figure import Figure  # here: the names of the figures are known without matplotlib (0.3 s)

    fig = Figure(figsize=(width, height), layout="constrained" if constrained else None)
    return fig, fig.subplots(rows, cols, squeeze=False)


def save_figure(fig, path):
    """Write ``fig`` as a PNG file at ``path``, atomically; return ``path``."""
    with atomic_write(path, "wb") as f:
        # zlib's fastest level: a third less time than the default for 5 % more bytes
        fig.savefig(f, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})
    return path
