"""Matplotlib figures of the paper's Figures 4-11, one function per figure.

The figures are built with :class:`matplotlib.figure.Figure` directly (no
pyplot, so no GUI backend and no global state); ``fig.savefig(path)``
renders them with Agg.  Every function returns the figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from matplotlib.figure import Figure

from ..constants import PAPER_NUMBERS, newton_to_kgf
from ..studies.efficiency import CURVE_KEYS, EfficiencyCurve
from .layout import TITLE_Y, Margins, figure_title, grid_figure

if TYPE_CHECKING:  # annotations only: importing Response loads python-control
    from ..response_data import Response

__all__ = [
    "efficiency_figure",
    "figure4",
    "figure5",
    "figure6",
    "figure7",
    "figure8",
    "figure9",
    "figure10",
    "figure11",
]

_CURVE_TITLES = {
    "roof_absolute_acceleration_peak_m_s2": "peak roof absolute acceleration",
    "roof_displacement_peak_m": "peak roof displacement",
    "sri": "SRI (∫ strain + kinetic energy dt)",
}
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
_BARE = dict(color="0.6", lw=0.9, label="uncontrolled")
# Margins (inches) of each figure's grid: room for its tick labels, titles and axis labels.
_EFFICIENCY = Margins(left=0.56, wspace=0.68)
_FIGURE5 = Margins(left=0.76, right=0.06, hspace=0.36)
_FIGURE6 = Margins(left=0.7, right=0.06, wspace=0.78)
# Rows share the time axis and carry no titles: the figure title alone sits above them.
_HISTORY = Margins(left=0.76, right=0.06, top=0.3, hspace=0.15)


def efficiency_figure(curves: Sequence[EfficiencyCurve], title: str,
                      paper_points: Sequence[tuple[str, float, Sequence[float]]] = ()
                      ) -> Figure:
    """Reductions of the three measures against the peak actuator force.

    Parameters
    ----------
    curves : sequence of EfficiencyCurve
        Curves of the same evaluation share a colour per configuration; a
        second evaluation is drawn dashed.
    title : str
    paper_points : sequence of (label, force_kgf, (acc, disp, sri))
        The paper's quoted points (reductions as fractions, None if not
        quoted), drawn as black markers.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = grid_figure((12, 4.0), 1, 3, _EFFICIENCY, sharex=True)
    labels = list(dict.fromkeys(c.config.label for c in curves))
    evaluations = list(dict.fromkeys(c.evaluation for c in curves))
    for curve in curves:
        color = _COLORS[labels.index(curve.config.label) % len(_COLORS)]
        style = "-" if curve.evaluation == evaluations[0] else "--"
        force = curve.actuator_force_peak_kgf
        for ax, key in zip(axes, CURVE_KEYS, strict=True):
            ax.plot(force, 100 * curve.reductions_of(key), style, color=color, marker=".",
                    ms=4, lw=1.4, label=f"{curve.config.label} ({curve.evaluation})")
    for ax, key in zip(axes, CURVE_KEYS, strict=True):
        ax.set_title(_CURVE_TITLES[key], fontsize=10, y=TITLE_Y)
        ax.set_xlabel("peak actuator force u_max (kgf)")
        ax.set_ylabel("reduction (%)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        # Far past the optimum the reductions turn strongly negative; the
        # interesting part is above -20 %.
        ax.set_ylim(bottom=max(-20.0, ax.get_ylim()[0]))
        ax.axhline(0, color="0.3", lw=0.6)
    for i, (label, force, reds) in enumerate(paper_points):
        marker = ("o", "s", "^", "D")[i % 4]
        for ax, red in zip(axes, reds, strict=True):
            if red is not None:
                ax.plot([force], [100 * red], marker, mfc="none", mec="k", ms=8, mew=1.5,
                        label=f"paper: {label}")
    handles, names = axes[2].get_legend_handles_labels()
    axes[2].legend(handles, names, fontsize=7.5, loc="lower right")
    figure_title(fig, title, fontsize=11)
    return fig


def _paper_alpha4_point():
    p = PAPER_NUMBERS
    return ("α = 4, R = 6e-7", p["alpha4_force_kgf"],
            (p["alpha4_reduction_roof_absolute_acceleration"],
             p["alpha4_reduction_roof_displacement"], p["alpha4_reduction_sri"]))


def figure4(curves: Sequence[EfficiencyCurve]) -> Figure:
    """Fig. 4: efficiency curves, output vs state feedback (m_a = 400 kg, α = 4).

    Parameters
    ----------
    curves : sequence of EfficiencyCurve
        The curves drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return efficiency_figure(curves, "Fig. 4: efficiency of control, output vs state "
                             "feedback (m_a = 400 kg, α = 4)", [_paper_alpha4_point()])


def figure7(curves: Sequence[EfficiencyCurve]) -> Figure:
    """Fig. 7: efficiency curves for α = 1, 2, 4 (m_a = 400 kg).

    Parameters
    ----------
    curves : sequence of EfficiencyCurve
        The curves drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = PAPER_NUMBERS
    points = [(f"α = {a}", p["u_max_kgf"][a], (None, None, p["reduction_sri"][a]))
              for a in (1, 2)] + [_paper_alpha4_point()]
    return efficiency_figure(curves, "Fig. 7: efficiency of control, effect of the stroke "
                             "amplification α (m_a = 400 kg)", points)


def figure11(curves: Sequence[EfficiencyCurve]) -> Figure:
    """Fig. 11: efficiency curves for m_a = 100, 400, 800 kg (α = 4).

    Parameters
    ----------
    curves : sequence of EfficiencyCurve
        The curves drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return efficiency_figure(curves, "Fig. 11: efficiency of control, effect of the damper "
                             "mass (α = 4)", [_paper_alpha4_point()])


def _annotate_peak(ax, t, y, i: int, unit: str, fmt: str = "{:.3g}",
                   headroom: bool = False) -> None:
    """Mark sample ``i`` of ``y``, its peak; with ``headroom``, label it above the data.

    Beside the point, the label sits on the curves of a dense history (Fig. 8);
    :func:`_add_headroom` leaves a band above every curve for it, and an arrow
    points to the peak.
    """
    ax.plot([t[i]], [y[i]], "o", color="k", ms=4)
    text = f"peak {fmt.format(abs(y[i]))} {unit} at {t[i]:.2f} s"
    if headroom:
        ax.annotate(text, (t[i], y[i]), xytext=(0.01, 0.96), textcoords="axes fraction",
                    va="top", ha="left", fontsize=8,
                    arrowprops={"arrowstyle": "-", "color": "k", "lw": 0.6,
                                "shrinkB": 3})
    else:
        ax.annotate(text, (t[i], y[i]), xytext=(8, -12 if y[i] > 0 else 8),
                    textcoords="offset points", fontsize=8)


def _add_headroom(ax, fraction: float = 0.45) -> None:
    """Raise the top of ``ax``'s y-range by ``fraction`` of it: a band no curve reaches."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + fraction * (hi - lo))


def figure5(resp: Response, peaks: dict) -> Figure:
    """Fig. 5: (a) AMD stroke and (b) actuator force (α = 4, R = 6e-7).

    ``peaks``: the samples of the peak stroke and force,
    ``{"amd_stroke": i, "force": j}`` (:attr:`ResponseStudy.history_peaks`).

    Parameters
    ----------
    resp : ResponseHistory
        The response of the α = 4 design.
    peaks : dict
        Samples of the peaks marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax1, ax2) = grid_figure((10, 5.5), 2, 1, _FIGURE5, sharex=True)
    t = resp.time
    stroke = 100 * resp.amd_stroke
    ax1.plot(t, stroke, lw=0.9, color=_COLORS[0], label="AMD stroke x_a - x_5")
    ax1.plot(t, stroke / resp.model.alpha, lw=0.9, color=_COLORS[1],
             label=f"actuator stroke (÷ α = {resp.model.alpha:g})")
    _annotate_peak(ax1, t, stroke, peaks["amd_stroke"], "cm")
    p = PAPER_NUMBERS
    ax1.axhline(100 * p["alpha4_amd_stroke_m"], color="k", ls=":", lw=1,
                label=f"paper's peak AMD stroke ±{100 * p['alpha4_amd_stroke_m']:.2f} cm")
    ax1.axhline(-100 * p["alpha4_amd_stroke_m"], color="k", ls=":", lw=1)
    ax1.set_ylabel("stroke (cm)")
    ax1.set_title("(a) AMD stroke", fontsize=10, y=TITLE_Y)
    ax1.legend(fontsize=8, loc="upper right")
    force = newton_to_kgf(resp.force)
    ax2.plot(t, force, lw=0.9, color=_COLORS[2], label="actuator force u")
    _annotate_peak(ax2, t, force, peaks["force"], "kgf", "{:.0f}")
    ax2.axhline(p["alpha4_force_kgf"], color="k", ls=":", lw=1,
                label=f"paper's u_max ≈ {p['alpha4_force_kgf']:.0f} kgf")
    ax2.axhline(-p["alpha4_force_kgf"], color="k", ls=":", lw=1)
    ax2.set_ylabel("force (kgf)")
    ax2.set_xlabel("time (s)")
    ax2.set_title("(b) control force from the actuator", fontsize=10, y=TITLE_Y)
    ax2.legend(fontsize=8, loc="upper right")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    figure_title(fig, f"Fig. 5: {resp.label()}, El Centro 1940 N-S", fontsize=11)
    return fig


def figure6(tf: dict) -> Figure:
    """Fig. 6: transfer functions of roof acceleration and displacement.

    Parameters
    ----------
    tf : dict
        ``frequency_hz`` and ``curves``, ``label -> (acceleration, displacement)`` magnitudes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax1, ax2) = grid_figure((12, 4.2), 1, 2, _FIGURE6)
    f = tf["frequency_hz"]
    for i, (label, (acc, disp)) in enumerate(tf["curves"].items()):
        style = _BARE | {"label": label} if label == "uncontrolled" else dict(
            color=_COLORS[(i - 1) % len(_COLORS)], lw=1.3, label=label)
        ax1.semilogy(f, acc, **style)
        ax2.semilogy(f, disp, **style)
    ax1.set_ylabel("|ẍ_5 + ẍ_g| / |ẍ_g|  (–)")
    ax1.set_title("(a) roof absolute acceleration", fontsize=10, y=TITLE_Y)
    ax2.set_ylabel("|x_5| / |ẍ_g|  (s²)")
    ax2.set_title("(b) roof displacement", fontsize=10, y=TITLE_Y)
    for ax in (ax1, ax2):
        ax.set_xlabel("frequency (Hz)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    figure_title(fig, f"Fig. 6: transfer functions from the ground acceleration (m_a = 400 kg, "
                 f"paper's R; {tf['evaluation']} closed loop)", fontsize=11)
    return fig


def _history_figure(responses: dict, bare: Response | None, quantity: str, peaks: dict,
                    ylabel: str, scale: float, unit: str, title: str,
                    paper: dict | None = None, fmt: str = "{:.3g}") -> Figure:
    fig, axes = grid_figure((10, 7.5), len(responses), 1, _HISTORY, sharex=True, sharey=True,
                            squeeze=False)
    axes = axes[:, 0]
    for i, (ax, (_, resp)) in enumerate(zip(axes, responses.items(), strict=True)):
        if bare is not None:
            ax.plot(resp.time, scale * getattr(bare, quantity), **_BARE)
        ax.plot(resp.time, scale * getattr(resp, quantity), color=_COLORS[i], lw=0.9,
                label=resp.label())
    _add_headroom(axes[0])  # the axes share y: one band above every curve of all three
    for ax, (alpha, resp) in zip(axes, responses.items(), strict=True):
        t, y = resp.time, scale * getattr(resp, quantity)
        _annotate_peak(ax, t, y, peaks[alpha], unit, fmt, headroom=True)
        if paper is not None and alpha in paper:
            ax.axhline(scale * paper[alpha], color="k", ls=":", lw=1,
                       label=f"paper's peak {fmt.format(scale * paper[alpha])} {unit}")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    figure_title(fig, title, fontsize=11)
    return fig


def figure8(responses: dict, bare: Response, peaks: dict) -> Figure:
    """Fig. 8: roof absolute acceleration, uncontrolled and α = 1, 2, 4.

    ``peaks``: α -> sample of each response's peak (:attr:`ResponseStudy.history_peaks`).

    Parameters
    ----------
    responses : dict
        ``alpha -> ResponseHistory`` of the paper's designs.
    bare : ResponseHistory
        The uncontrolled frame's response.
    peaks : dict
        Samples of the peaks marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _history_figure(responses, bare, "roof_abs_accel", peaks, "ẍ_5 + ẍ_g (m/s²)", 1.0,
                           "m/s²", "Fig. 8: roof absolute acceleration (m_a = 400 kg), "
                           "El Centro 1940 N-S")


def figure9(responses: dict, bare: Response, peaks: dict) -> Figure:
    """Fig. 9: roof displacement, uncontrolled and α = 1, 2, 4 (``peaks`` as Fig. 8).

    Parameters
    ----------
    responses : dict
        ``alpha -> ResponseHistory`` of the paper's designs.
    bare : ResponseHistory
        The uncontrolled frame's response.
    peaks : dict
        Samples of the peaks marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _history_figure(responses, bare, "roof_displacement", peaks, "x_5 (cm)", 100.0, "cm",
                           "Fig. 9: roof displacement relative to the ground "
                           "(m_a = 400 kg), El Centro 1940 N-S")


def figure10(responses: dict, peaks: dict) -> Figure:
    """Fig. 10: hydraulic power u (ẋ_a - ẋ_5)/α for α = 1, 2, 4 (``peaks`` as Fig. 8).

    Parameters
    ----------
    responses : dict
        ``alpha -> ResponseHistory`` of the paper's designs.
    peaks : dict
        Samples of the peaks marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _history_figure(responses, None, "power", peaks, "power (W)", 1.0, "W",
                           "Fig. 10: power demand of the actuator, u (ẋ_a − ẋ_5)/α "
                           "(m_a = 400 kg)", paper=PAPER_NUMBERS["power_w"], fmt="{:.0f}")
