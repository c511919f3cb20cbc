"""The peak labels of the response histories do not sit on any curve (Fig. 8, 9)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from control_design.constants import DEFAULT_DT, PAPER_TIME_SCALE  # noqa: E402
from control_design.plotting.paper import figure8, figure9  # noqa: E402
from control_design.records import load_record  # noqa: E402
from control_design.response import prepare_record  # noqa: E402
from control_design.studies.paper_cases import paper_case_responses  # noqa: E402
from control_design.studies.paper_response import history_peaks  # noqa: E402


@pytest.mark.parametrize(("figure", "quantity"), [(figure8, "roof_abs_accel"),
                                                  (figure9, "roof_displacement")])
def test_no_peak_label_overlaps_a_curve(figure, quantity):
    record = prepare_record(load_record(), DEFAULT_DT, PAPER_TIME_SCALE)
    responses, bare = paper_case_responses("zoh", record)
    fig = figure(responses, bare, history_peaks(responses)[quantity])
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # the layout (constrained) places the axes only when drawn
    renderer = canvas.get_renderer()
    checked = 0
    for ax in fig.axes:
        labels = [t for t in ax.texts if t.get_text().startswith("peak ")]
        assert len(labels) == 1
        # The text's own box (an Annotation's would include its leader line).
        box = Text.get_window_extent(labels[0], renderer).expanded(1.05, 1.2)
        for line in ax.get_lines():
            xy = ax.transData.transform(np.column_stack(line.get_data()))
            # The curves densely sampled: a vertex inside the box is a curve under the text.
            inside = ((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1)
                      & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1))
            assert not inside.any(), f"{labels[0].get_text()!r} overlaps {line.get_label()!r}"
            checked += 1
    assert checked >= 6
