"""Geometry of the report's figures: grids of axes with margins fixed in inches.

Matplotlib's constrained layout measures every tick label, title and legend
of every axes before each drawing, and again inside the drawing: about 30 % of
the time to save one of these figures (``python benchmarks/bench_figure_saving.py``).
The figures here are regular grids whose texts are known (axis labels of one
line, tick labels of a few digits, a title per axes, a figure title), so
their margins are set once, in inches, and nothing is measured.  The margins
leave room for y tick labels of up to six characters at the default font.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import AutoLocator

__all__ = ["Margins", "ViewTickLocator", "grid_figure", "figure_title", "TITLE_Y"]

#: Height of the axes titles (axes fraction).  An explicit height keeps
#: Matplotlib from measuring the axes' tick labels again at every drawing to
#: lift the title above them, which only top ticks would need.
TITLE_Y = 1.0

#: Gap between the figure's edge and its title or outermost labels (inches).
EDGE = 0.04


class ViewTickLocator(AutoLocator):
    """Matplotlib's automatic ticks of a linear axis, only those inside the view.

    :class:`~matplotlib.ticker.AutoLocator` also returns the round values just
    outside the view; the axis makes a tick (five artists) for each and draws
    none of them, a quarter of the ticks of the report's figures.  Their
    labels are formatted from the same step, so the drawn ticks are the same.
    """

    def __call__(self):
        locs = super().__call__()
        low, high = sorted(self.axis.get_view_interval())
        # The tolerance with which the axis keeps a tick at the view's edge.
        slack = 1e-10 * (high - low)
        return locs[(locs >= low - slack) & (locs <= high + slack)]


@dataclass(frozen=True)
class Margins:
    """Space around and between a grid's axes, in inches.

    ``left``, ``right``, ``bottom``, ``top``: from the figure's edges to the
    outer axes (their tick labels, axis labels, titles and the figure title
    lie in it); ``wspace``, ``hspace``: between neighbouring axes.

    Attributes
    ----------
    left, right, bottom, top : float
        From the figure's edges to the outer axes (in).
    wspace, hspace : float
        Between neighbouring axes (in).
    """

    left: float = 0.62
    right: float = 0.1
    bottom: float = 0.5
    top: float = 0.5
    wspace: float = 0.7
    hspace: float = 0.35

    def with_(self, **changes: float) -> Margins:
        """These margins with some of them changed.

        Parameters
        ----------
        **changes : float
            New values of some margins, by name (in).

        Returns
        -------
        Margins
        """
        return replace(self, **changes)


def grid_figure(figsize: tuple[float, float], nrows: int, ncols: int,
                margins: Margins = Margins(), **subplots) -> tuple[Figure, np.ndarray]:
    """A figure of ``nrows`` x ``ncols`` axes placed with ``margins``.

    ``subplots`` go to :meth:`matplotlib.figure.Figure.subplots` (``sharex``,
    ``squeeze``, ...).  Returns the figure and its axes, as ``subplots`` does.

    Parameters
    ----------
    figsize : tuple of float
        Width and height of the figure (in).
    nrows, ncols : int
        Rows and columns of axes.
    margins : Margins, optional
        Space around and between the axes.
    **subplots
        Options of :meth:`matplotlib.figure.Figure.subplots`.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray of matplotlib.axes.Axes
    """
    width, height = figsize
    m = margins
    ax_width = (width - m.left - m.right - (ncols - 1) * m.wspace) / ncols
    ax_height = (height - m.bottom - m.top - (nrows - 1) * m.hspace) / nrows
    if ax_width <= 0 or ax_height <= 0:
        raise ValueError(f"margins {m} leave no room for {nrows} x {ncols} axes "
                         f"in a {width} x {height} in figure")
    fig = Figure(figsize=figsize)
    fig.subplots_adjust(left=m.left / width, right=1 - m.right / width,
                        bottom=m.bottom / height, top=1 - m.top / height,
                        wspace=m.wspace / ax_width, hspace=m.hspace / ax_height)
    axes = fig.subplots(nrows, ncols, **subplots)
    for ax in np.ravel(axes):
        ax.xaxis.set_major_locator(ViewTickLocator())
        ax.yaxis.set_major_locator(ViewTickLocator())
    return fig, axes


def figure_title(fig: Figure, text: str, fontsize: float = 11) -> None:
    """The figure's title, centred, :data:`EDGE` below its top edge.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    text : str
        The title.
    fontsize : float, default 11
        Font size (pt).
    """
    fig.suptitle(text, fontsize=fontsize, y=1 - EDGE / fig.get_size_inches()[1], va="top")
