"""Matplotlib figure of the time-scale evidence (no computation).

Like :mod:`control_design.plotting.paper`: a :class:`matplotlib.figure.Figure`
built directly (no pyplot), returned to the caller.
"""

from __future__ import annotations

from matplotlib.figure import Figure

from ..studies.time_factor import TimeFactorSweep
from .layout import TITLE_Y, Margins, grid_figure

__all__ = ["time_factor_figure"]


def time_factor_figure(sweep: TimeFactorSweep, marked_scale: float = 0.5) -> Figure:
    """Stroke-to-force ratio and peak force against the record's time scale.

    The paper's values are dashed horizontal lines; ``marked_scale`` (the
    1/4-scale similitude) a dotted vertical one.

    Parameters
    ----------
    sweep : TimeFactorSweep
        The time-factor sweep.
    marked_scale : float, default 0.5
        The time scale marked (dimensionless).

    Returns
    -------
    matplotlib.figure.Figure
    """
    # No figure title: the report's caption is its title.
    fig, (ax1, ax2) = grid_figure((11, 3.9), 1, 2, Margins(left=0.6, right=0.06, top=0.26,
                                                          wspace=0.8), sharex=True)
    label = f"ours (α = {sweep.alpha:g}, R = {sweep.r_paper:g}, zoh, PGA {sweep.pga_g:.3f} g)"
    ax1.plot(sweep.time_scale, 1e3 * sweep.stroke_to_force_cm_per_kgf, ".-", color="tab:blue",
             label=label)
    ax1.axhline(1e3 * sweep.paper_stroke_to_force, color="k", ls="--", lw=1,
                label=f"paper: {1e3 * sweep.paper_stroke_to_force:.2f}")
    ax1.set_ylabel("AMD stroke / peak force (10⁻³ cm/kgf)")
    ax1.set_title("stroke-to-force ratio (independent of the PGA)", fontsize=10, y=TITLE_Y)
    ax2.plot(sweep.time_scale, sweep.force_kgf, ".-", color="tab:orange", label=label)
    ax2.axhline(sweep.paper_force_kgf, color="k", ls="--", lw=1,
                label=f"paper: u_max ≈ {sweep.paper_force_kgf:.0f} kgf")
    ax2.set_ylabel("peak actuator force (kgf)")
    ax2.set_title(f"peak force at the paper's R = {sweep.r_paper:g}", fontsize=10, y=TITLE_Y)
    for ax in (ax1, ax2):
        ax.axvline(marked_scale, color="tab:red", lw=0.9, ls=":",
                   label=f"time scale {marked_scale:g} (1/4-scale model)")
        ax.set_xlabel("time scale S of the record (1: real time)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7.5)
    return fig
