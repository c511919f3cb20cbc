"""The report's figure files: the same pixels as matplotlib's savefig."""

import numpy as np
from matplotlib.figure import Figure
from matplotlib.image import imread

from control_design.report.tables import FIGURE_DPI, save_figure


def _figure() -> Figure:
    fig = Figure(figsize=(6, 3.5), layout="constrained")
    axes = fig.subplots(1, 2)
    t = np.linspace(0, 10, 400)
    axes[0].plot(t, np.sin(t), label="sin")
    axes[0].set(xlabel="time (s)", ylabel="displacement (m)", title="response")
    axes[0].legend()
    axes[1].semilogy(t, 1 + t ** 2)
    axes[1].set(xlabel="R (paper's units)", ylabel="peak", title="efficiency")
    fig.suptitle("a constrained figure")
    return fig


def test_saved_figure_has_savefig_pixels(tmp_path):
    # Exact: the decoded pixels and the size of save_figure's PNG equal those
    # of Figure.savefig at the same dpi (matplotlib's own path, laid out twice).
    # The figure is opaque (savefig's alpha is 1 everywhere): save_figure
    # stores it as RGB, the same picture.
    link = save_figure(_figure(), tmp_path, "a.png")
    reference = tmp_path / "reference.png"
    _figure().savefig(reference, dpi=FIGURE_DPI)
    ours, theirs = imread(tmp_path / link), imread(reference)
    assert theirs.shape == (int(3.5 * FIGURE_DPI), 6 * FIGURE_DPI, 4)
    assert np.all(theirs[..., 3] == 1.0)
    assert ours.shape == theirs.shape[:2] + (3,)
    assert np.array_equal(ours, theirs[..., :3])


def test_a_transparent_figure_keeps_its_alpha_channel(tmp_path):
    # A figure with a see-through background is written RGBA, as savefig writes it.
    def see_through():
        fig = _figure()
        fig.patch.set_alpha(0.5)
        return fig

    link = save_figure(see_through(), tmp_path, "a.png")
    reference = tmp_path / "reference.png"
    see_through().savefig(reference, dpi=FIGURE_DPI)
    ours, theirs = imread(tmp_path / link), imread(reference)
    assert ours.shape[-1] == 4 and np.any(theirs[..., 3] < 1.0)
    assert np.array_equal(ours, theirs)
