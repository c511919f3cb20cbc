"""The report's tick locator: Matplotlib's automatic ticks, without those it would not draw."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.ticker import AutoLocator

from control_design.plotting.layout import Margins, ViewTickLocator, grid_figure

# Views of the report's kinds: an edge on a round value (0, 15 s), data
# limits with margins, a small range, a negative one, a reversed one.
VIEWS = [(0.0, 15.0), (-1.523, 31.5), (2.1e-4, 3.7e-3), (-1520.0, -3.0), (8.0, -2.0)]


def _figure(view, default_ticks: bool):
    fig, axes = grid_figure((8, 3), 1, 2, Margins(), sharex=True)
    t = np.linspace(*sorted(view), 200)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin((k + 1) * t / (t[-1] - t[0] + 1e-30)) * view[1], label="a curve")
        ax.set_xlim(*view)
        ax.set_ylabel("y (m)")
        ax.grid(True, alpha=0.3)
        ax.legend()
        if default_ticks:
            ax.xaxis.set_major_locator(AutoLocator())
            ax.yaxis.set_major_locator(AutoLocator())
    return fig


@pytest.mark.parametrize("view", VIEWS)
def test_the_drawn_ticks_are_those_matplotlib_draws(view):
    # Independent: Matplotlib's own choice of the ticks to draw (from the
    # default locator's ticks, its edge tolerance) against the locator's ticks.
    ours, theirs = _figure(view, False), _figure(view, True)
    for fig in (ours, theirs):
        FigureCanvasAgg(fig).draw()
    undrawn = 0  # ticks of the default locator that Matplotlib does not draw
    for ax_ours, ax_theirs in zip(ours.axes, theirs.axes, strict=True):
        for a, b in ((ax_ours.xaxis, ax_theirs.xaxis), (ax_ours.yaxis, ax_theirs.yaxis)):
            drawn = [tick.get_loc() for tick in b._update_ticks()]  # no public getter
            undrawn += len(b.get_majorticklocs()) - len(drawn)
            np.testing.assert_array_equal(a.get_majorticklocs(), drawn)
            assert [t.get_text() for t in a.get_ticklabels()] == [
                t.get_text() for t in b.get_ticklabels()
                if t.get_position()[a.axis_name == "y"] in drawn]
    assert undrawn > 0  # the views do have ticks to leave out


@pytest.mark.parametrize("view", VIEWS)
def test_the_picture_is_that_of_matplotlibs_default_ticks(view):
    # Exact: the same pixels with the locator as with Matplotlib's default one.
    pictures = []
    for default_ticks in (False, True):
        canvas = FigureCanvasAgg(_figure(view, default_ticks))
        canvas.draw()
        pictures.append(np.asarray(canvas.buffer_rgba()).copy())
    assert np.array_equal(*pictures)


def test_grid_figures_place_ticks_with_the_view_locator():
    fig, axes = grid_figure((8, 3), 1, 2, Margins(), sharex=True)
    assert all(isinstance(axis.get_major_locator(), ViewTickLocator)
               for ax in axes for axis in (ax.xaxis, ax.yaxis))
    axes[1].set_yscale("log")  # a log axis gets Matplotlib's log locator, as before
    assert not isinstance(axes[1].yaxis.get_major_locator(), ViewTickLocator)
