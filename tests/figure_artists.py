"""What the figure tests read from a matplotlib Figure: its one Axes, and a line by its label."""


def the_axes(fig):
    """The figure's one Axes (an error when it has none or several)."""
    (ax,) = fig.axes
    return ax


def labelled(ax, label):
    """The one line of ``ax`` labelled ``label`` (an error when there is none or several)."""
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return found
