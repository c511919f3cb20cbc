"""Matplotlib summary figure of a study.
"""

from __future__ import annotations

__all__ = ["summary_plot"]


def summary_plot(percentiles: dict, n_cases: int, path, title: str = "") -> None:
    """Median and 84th percentile reductions against R, one line per α.

    ``percentiles``: :func:`control_design.sweep.results.reduction_percentiles`
    of the results table (``column -> α -> (R, median, 84th percentile)``), one
    panel per column; ``n_cases``: the table's rows.

    Parameters
    ----------
    percentiles : dict
        Reductions by column and α.
    n_cases : int
        Number of cases.
    path : str or os.PathLike
        The PNG file written.
    title : str, optional
        The figure's title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    red_cols = list(percentiles)
    fig, axes = plt.subplots(1, max(1, len(red_cols)), figsize=(4.2 * max(1, len(red_cols)),
                                                                3.6), squeeze=False)
    labels = {"reduction_roof_absolute_acceleration_peak_m_s2": "roof acceleration",
              "reduction_roof_displacement_peak_m": "roof displacement",
              "reduction_sri": "SRI"}
    for ax, col in zip(axes[0], red_cols, strict=False):
        for a, (rs, med, p84) in percentiles[col].items():
            line, = ax.semilogx(rs, 100 * med, "o-", label=f"α = {a:g} median")
            ax.semilogx(rs, 100 * p84, "--", color=line.get_color(),
                        label=f"α = {a:g} 84th pct")
        ax.set_xlabel("R (paper's units)")
        ax.set_ylabel(f"reduction of {labels.get(col, col[10:])} (%)")
        ax.grid(True, which="both", alpha=0.3)
    if red_cols:
        axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{title}: {n_cases} cases" if title else f"{n_cases} cases")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
