"""The report's figures, laid out with fixed margins, keep every text inside and apart.

The margins of :mod:`control_design.plotting.layout` are set in inches, not
measured; this test measures, on every figure that ``hpamd reproduce``
writes: each axes' labels, tick labels and title lie inside the figure, do
not run into another axes or its texts, and the figure title overlaps none
of them.
"""

from __future__ import annotations

import itertools

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from control_design.plotting.layout import Margins, grid_figure
from control_design.report import document, tables
from control_design.report import limits as report_limits
from control_design.report import response as report_response
from control_design.report import time_scale as report_time_scale

#: Overlap allowed between two boxes, in pixels (antialiasing of glyph edges).
SLACK = 1.0


def _overlap(a, b) -> bool:
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > SLACK
            and min(a.y1, b.y1) - max(a.y0, b.y0) > SLACK)


def layout_problems(fig: Figure) -> list[str]:
    """Every text of ``fig`` that leaves the figure or runs into another axes (empty: none)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    page = fig.bbox
    problems = []
    texts = {}  # axes index -> its boxes of text: axis labels and tick labels, title
    for i, ax in enumerate(fig.axes):
        boxes = [b for b in (ax.xaxis.get_tightbbox(renderer),
                             ax.yaxis.get_tightbbox(renderer)) if b is not None]
        if ax.get_title():
            boxes.append(ax.title.get_window_extent(renderer))
        texts[i] = boxes
        for b in boxes:
            if (b.x0 < page.x0 - SLACK or b.y0 < page.y0 - SLACK
                    or b.x1 > page.x1 + SLACK or b.y1 > page.y1 + SLACK):
                problems.append(f"axes {i}: a text leaves the figure ({b.bounds})")
    for i, j in itertools.permutations(range(len(fig.axes)), 2):
        other = fig.axes[j]
        for b in texts[i]:
            if _overlap(b, other.bbox):
                problems.append(f"axes {i}: a text runs into axes {j}")
            if i < j and any(_overlap(b, c) for c in texts[j]):
                problems.append(f"axes {i} and {j}: their texts overlap")
    title = fig._suptitle  # no public getter of the figure title's artist
    if title is not None and title.get_text():
        box = title.get_window_extent(renderer)
        if box.y1 > page.y1 + SLACK:
            problems.append("the figure title leaves the figure")
        for i, ax in enumerate(fig.axes):
            if _overlap(box, ax.bbox) or any(_overlap(box, b) for b in texts[i]):
                problems.append(f"the figure title runs into axes {i}")
    return problems


def test_the_check_finds_a_clipped_label_and_a_collision():
    # Margins far too small: the y tick labels and labels leave the figure and
    # a row's x labels run into the row below.
    fig, axes = grid_figure((6, 4), 2, 1, Margins(left=0.05, bottom=0.05, hspace=0.02))
    for ax in axes:
        ax.plot([0, 1], [0, 12345.0])
        ax.set_xlabel("time (s)")
        ax.set_ylabel("force (N)")
        ax.set_title("a title", y=1.0)
    problems = layout_problems(fig)
    assert any("leaves the figure" in p for p in problems)
    assert any("runs into axes 1" in p or "overlap" in p for p in problems)


def test_grid_margins_are_the_requested_inches():
    # Independent of subplots_adjust's fractions: positions read back in inches.
    m = Margins(left=0.7, right=0.2, bottom=0.5, top=0.4, wspace=0.9, hspace=0.3)
    fig, axes = grid_figure((10, 6), 2, 3, m)
    w, h = fig.get_size_inches()
    boxes = [[ax.get_position() for ax in row] for row in axes]
    assert boxes[0][0].x0 * w == pytest.approx(0.7, abs=1e-12)
    assert (1 - boxes[0][2].x1) * w == pytest.approx(0.2, abs=1e-12)
    assert boxes[1][0].y0 * h == pytest.approx(0.5, abs=1e-12)
    assert (1 - boxes[0][0].y1) * h == pytest.approx(0.4, abs=1e-12)
    assert (boxes[0][1].x0 - boxes[0][0].x1) * w == pytest.approx(0.9, abs=1e-12)
    assert (boxes[0][0].y0 - boxes[1][0].y1) * h == pytest.approx(0.3, abs=1e-12)
    with pytest.raises(ValueError, match="leave no room for 1 x 3 axes"):
        grid_figure((2, 2), 1, 3, m)


@pytest.mark.slow
def test_every_report_figure_keeps_its_texts_inside_and_apart(tmp_path, monkeypatch):
    found = {}

    def check_and_save(fig, out, name):
        found[name] = layout_problems(fig)
        return tables.save_figure(fig, out, name)

    for module in (report_response, report_limits, report_time_scale):
        monkeypatch.setattr(module, "save_figure", check_and_save)
    document._run_sections(document.SECTIONS, tmp_path, False, workers=1)
    assert len(found) == 14
    assert {name: p for name, p in found.items() if p} == {}
